"""The venue in 3D with pyvista: surfaces coloured by the simulated light or a quality map, mirrors,
the viewer and its view cone, each projector with its frustum, and a sample of light paths.

Off-screen by default through VTK's EGL window (Mesa; no X server): :func:`offscreen` selects it
before VTK is imported when no ``DISPLAY`` is set. Every layer is a named actor so that the
interactive window can toggle it.
"""

from __future__ import annotations

import os

import numpy as np

#: layers a surface can show: simulated light, then the quality maps
LAYERS = {
    "light": "light on the surfaces, compensation on",
    "light_raw": "light on the surfaces, compensation off",
    "px_per_deg": "pixel density seen from the viewer (px/deg; acuity 60)",
    "px_per_m": "pixel density on the surface (px/m)",
    "stretch": "pixel stretch (footprint elongation, 1 = square)",
    "overlap": "projectors lighting each point",
    "incidence_deg": "incidence angle (deg)",
    "blend": "largest blend weight",
    "illuminance": "illuminance of full white, compensation off (lux or relative)",
}
#: the quality maps' scalar bar titles (short: a bar sits at the picture's right edge)
BAR_TITLES = {"px_per_deg": "px/deg", "px_per_m": "px/m", "stretch": "stretch", "overlap": "projectors",
              "incidence_deg": "incidence deg", "blend": "blend", "illuminance": "illuminance"}
PROJECTOR_COLOURS = ["#ff7f0e", "#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"]


def offscreen() -> None:
    """Make VTK render off-screen through EGL when there is no display (call before importing pyvista)."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def _pv():
    offscreen()
    import pyvista as pv

    return pv


#: the one off-screen plotter of this process (see :func:`offscreen_plotter`)
_SHARED: dict = {}


def offscreen_plotter(window_size):
    """The process's off-screen ``pyvista.Plotter``, cleared and resized for a new scene.

    It is never closed while the process runs: destroying a VTK EGL render window terminates the
    EGL display, which kills every other EGL context of the process (moderngl's for the bake and the
    rasterizer) -- one kept window is reused instead.
    """
    pv = _pv()
    pl = _SHARED.get("plotter")
    if pl is None or getattr(pl, "_closed", False) or pl.render_window is None:
        pl = _SHARED["plotter"] = pv.Plotter(off_screen=True, window_size=list(window_size))
    else:
        pl.clear()  # actors, scalar bars and lights
        pl.clear_button_widgets()
        pl.enable_lightkit()  # the lights a new Plotter starts with
        pl.window_size = list(window_size)
    return pl


def _faces_vtk(f: np.ndarray) -> np.ndarray:
    return np.hstack([np.full((len(f), 1), 3, dtype=np.int64), f]).ravel()


def display_light(lux: np.ndarray, scale: float, gamma: float = 2.2) -> np.ndarray:
    """uint8 RGB of an illuminance ``lux (n, 3)`` mapped to content units by ``scale`` (clipped), gamma-encoded."""
    x = np.clip(np.asarray(lux) * scale, 0.0, 1.0) ** (1.0 / gamma)
    return (255.0 * x + 0.5).astype(np.uint8)


def surface_layers(prev) -> dict:
    """Per-vertex values of every layer (stacked over the surfaces)."""
    s = prev.surface
    k = prev.audience["errors"]["compensated"]["scale"] or 1.0
    wr = s["white_raw"]
    return {
        "light": display_light(s["light_comp"], k),
        "light_raw": display_light(s["light_raw"], k),
        "px_per_deg": s["px_per_deg"], "px_per_m": s["px_per_m"], "stretch": s["stretch"],
        "overlap": s["count"].astype(np.float64), "incidence_deg": s["incidence_deg"], "blend": s["blend_max"],
        "illuminance": wr,
    }


def surface_polydata(prev) -> list:
    """One ``pyvista.PolyData`` per venue surface, every layer as point data."""
    pv = _pv()
    layers = surface_layers(prev)
    out = []
    ss = prev.surfaces
    for (v, f), off in zip(ss.meshes, ss.offsets):
        poly = pv.PolyData(v, _faces_vtk(f))
        sl = slice(off, off + len(v))
        for name, vals in layers.items():
            poly.point_data[name] = vals[sl]
        out.append(poly)
    return out


def _clim(name, vals):
    lit = vals[vals > 0]
    if name == "px_per_deg":
        return (0.0, max(60.0, float(np.percentile(lit, 99)) if lit.size else 60.0))
    if name == "overlap":
        return (0.0, max(2.0, float(vals.max())))
    if name == "blend":
        return (0.0, 1.0)
    if name == "incidence_deg":
        return (0.0, 90.0)
    if name == "stretch":
        return (1.0, max(2.0, float(np.percentile(lit, 95)) if lit.size else 2.0))
    return (0.0, float(np.percentile(lit, 99)) if lit.size else 1.0)


def projector_geometry(prev, bake_index: int, n_rays=(9, 5)):
    """Frustum edges and sample light paths of one projector: ``(origin, frustum PolyData, rays PolyData)``."""
    pv = _pv()
    from toolkit.bake.rays import cached_lens_rays

    b = prev.bakes[bake_index]
    p = {q.name: q for q in prev.venue.projectors}[b.name]
    w, h = b.resolution
    m = p.world_from_projector()
    origin = m[:3, 3]
    rays = cached_lens_rays(p.lens, (w, h), set(prev.active))  # the bake's (a pose edit keeps the lens)
    # first-segment length of every pixel: to the mirror, or to the surface
    seg = np.zeros((h, w))
    if b.mirror_point is not None:
        seg = np.where(b.mirror_ok, np.linalg.norm(b.mirror_point - origin, axis=-1), 0.0)
    else:
        seg = np.where(b.hit, np.linalg.norm(b.world_position - origin, axis=-1), 0.0)
    ref = float(np.median(seg[seg > 0])) if (seg > 0).any() else 1.0
    seg = np.where(seg > 0, seg, ref)
    border = ([(0, i) for i in range(0, w, max(1, w // 16))] + [(j, w - 1) for j in range(0, h, max(1, h // 9))]
              + [(h - 1, i) for i in range(w - 1, -1, -max(1, w // 16))] + [(j, 0) for j in range(h - 1, -1, -max(1, h // 9))])
    pts = [origin]
    loop = []
    for (j, i) in border:
        if not rays.valid[j, i]:
            continue
        d = m[:3, :3] @ rays.dirs[j, i]
        pts.append(origin + seg[j, i] * d)
        loop.append(len(pts) - 1)
    lines = []
    if loop:
        lines.append(np.r_[len(loop) + 1, loop, loop[0]])
        corners = [loop[0], loop[len(loop) // 4], loop[len(loop) // 2], loop[3 * len(loop) // 4]]
        for c in corners:
            lines.append(np.array([2, 0, c]))
    frustum = pv.PolyData(np.asarray(pts, dtype=np.float64))
    if lines:
        frustum.lines = np.concatenate(lines)
    # sample light paths: projector -> (mirror) -> surface
    rpts, rlines = [], []
    for j in np.linspace(0.5, h - 0.5, n_rays[1]).astype(int):
        for i in np.linspace(0.5, w - 0.5, n_rays[0]).astype(int):
            if not b.hit[j, i]:
                continue
            path = [origin]
            if b.mirror_point is not None and b.mirror_ok[j, i]:
                path.append(b.mirror_point[j, i])
            path.append(b.world_position[j, i])
            k0 = len(rpts)
            rpts.extend(path)
            rlines.append(np.r_[len(path), np.arange(k0, k0 + len(path))])
    rays_pd = pv.PolyData(np.asarray(rpts, dtype=np.float64)) if rpts else None
    if rays_pd is not None:
        rays_pd.lines = np.concatenate(rlines)
    return origin, frustum, rays_pd


def viewer_cone(prev, half_angle_deg: float = 35.0, length: float | None = None, size: float | None = None):
    """A cone from the eye along the audience view's axis (its opening: the central 70 degrees);
    ``size``: the scene's (:func:`_scene_size`, when the caller has it)."""
    pv = _pv()
    fwd = prev.audience["world_from_view"][:, 2]
    size = _scene_size(prev) if size is None else size
    length = length or 0.15 * size
    centre = prev.eye + 0.5 * length * fwd
    return pv.Cone(center=centre, direction=-fwd, height=length,
                   radius=length * np.tan(np.radians(half_angle_deg)), resolution=32, capping=False)


def _scene_size(prev) -> float:
    pts = prev.surfaces.points
    return float(np.linalg.norm(pts.max(0) - pts.min(0))) if len(pts) else 1.0


class Scene3D:
    """The whole venue in one ``pyvista.Plotter``: one actor per surface and layer (only the current
    layer visible), mirrors, projectors, frustums, light paths, the viewer and its cone.

    ``groups`` maps a group name (``mirrors``, ``projectors``, ``frustums``, ``rays``, ``viewer``) to
    its actors; :meth:`show_layer` and :meth:`set_visible` toggle them (the interactive window's
    check boxes), :meth:`shot` renders one off-screen picture.
    """

    def __init__(self, prev, *, layer: str = "light", window_size=(800, 600), off_screen: bool = True,
                 layers=None, multi_samples: int | None = None):
        """``multi_samples``: the render window's MSAA samples (None: pyvista's theme, 8; ``--watch``
        passes 0: on llvmpipe a 560x420 shot takes ~30 ms without against ~80 ms with 8 samples)."""
        pv = _pv()
        from toolkit.venue.geometry import mirror_mesh

        self.prev = prev
        self.size = _scene_size(prev)
        self.shared = off_screen
        self.pl = pl = (offscreen_plotter(window_size) if off_screen
                        else pv.Plotter(off_screen=False, window_size=list(window_size)))
        pl.render_window.SetMultiSamples(pv.global_theme.multi_samples if multi_samples is None else int(multi_samples))
        pl.set_background("#1e1e1e")
        self.layers = list(layers or LAYERS)
        self.layer_actors: dict = {k: [] for k in self.layers}
        self.layer_polys: dict = {k: [] for k in self.layers}
        self.bars: dict = {}
        for poly in surface_polydata(prev):
            for name in self.layers:
                lp = poly.copy(deep=False)
                self.layer_polys[name].append(lp)
                self.layer_actors[name].append(self._add_layer(lp, name))
        self.groups: dict = {"mirrors": [], "projectors": [], "frustums": [], "rays": [], "viewer": []}
        for m in prev.venue.mirrors:
            mm = mirror_mesh(m, prev.venue.base_dir)
            poly = pv.PolyData(np.asarray(mm.vertices), _faces_vtk(np.asarray(mm.faces)))
            self.groups["mirrors"].append(pl.add_mesh(poly, color="#c8ccd0", specular=0.9, specular_power=40,
                                                      smooth_shading=True, name=f"mirror:{m.name}", render=False))
        self._add_moving(prev)
        self.show_layer(layer)
        if off_screen:
            _SHARED["owner"] = self
        # actors are added with render=False (a render per actor made the build cost ~20 renders); a
        # reused plotter needs one render here before its first screenshot
        pl.render()

    def _add_moving(self, prev) -> None:
        """Projectors, frustums, light paths, the viewer and its cone (what a pose / eye edit moves)."""
        pv = _pv()
        pl = self.pl
        size = self.size
        for k, b in enumerate(prev.bakes):
            col = PROJECTOR_COLOURS[k % len(PROJECTOR_COLOURS)]
            origin, frustum, rays = projector_geometry(prev, k)
            self.groups["projectors"].append(pl.add_mesh(
                pv.Cube(center=origin, x_length=0.012 * size, y_length=0.012 * size, z_length=0.012 * size),
                color=col, name=f"projector:{b.name}", render=False))
            self.groups["frustums"].append(pl.add_mesh(frustum, color=col, line_width=2, name=f"frustum:{b.name}", render=False))
            if rays is not None:
                self.groups["rays"].append(pl.add_mesh(rays, color="#ffe066", line_width=1, opacity=0.8,
                                                       name=f"rays:{b.name}", render=False))
        self.groups["viewer"] = [pl.add_mesh(pv.Sphere(radius=0.01 * size, center=prev.eye), color="white", name="viewer", render=False),
                                 pl.add_mesh(viewer_cone(prev, size=size), color="#80c0ff", opacity=0.25, name="viewer_cone", render=False)]

    def update(self, prev) -> bool:
        """Show ``prev`` (a new preview of the same venue geometry) in this scene without rebuilding it.

        The surfaces' layer arrays are replaced in place (their actors, mappers and scalar bars stay),
        and only the small moving parts (projectors, frustums, light paths, viewer) are re-added.
        Returns False, changing nothing, where that is not possible (other surface samples or mirrors,
        or the shared off-screen plotter now holds another scene): build a new :class:`Scene3D` then.
        """
        old, new = self.prev.surfaces, prev.surfaces
        same_geometry = (len(old.meshes) == len(new.meshes)
                         and all(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
                                 for a, b in zip(old.meshes, new.meshes))
                         and _mirror_specs(self.prev.venue) == _mirror_specs(prev.venue))
        if not same_geometry or (self.shared and _SHARED.get("owner") is not self):
            return False
        layers = surface_layers(prev)
        for name, actors in self.layer_actors.items():
            vals = layers[name]
            for actor, poly, off, (v, _f) in zip(actors, self.layer_polys[name], new.offsets, new.meshes):
                poly.point_data[name] = vals[off:off + len(v)]
                poly.Modified()
                if name not in ("light", "light_raw"):
                    actor.mapper.scalar_range = _clim(name, vals)
        for group in ("projectors", "frustums", "rays", "viewer"):
            for actor in self.groups[group]:
                self.pl.remove_actor(actor, render=False)
            self.groups[group] = []
        self.prev = prev
        self.size = _scene_size(prev)
        self._add_moving(prev)
        self.show_layer(self.layer)
        return True

    def _add_layer(self, poly, layer):
        pl = self.pl
        name = f"surface:{layer}:{len(self.layer_actors[layer])}"
        if layer in ("light", "light_raw"):
            return pl.add_mesh(poly, scalars=layer, rgb=True, culling="back", lighting=False, name=name, render=False)
        vals = np.asarray(poly.point_data[layer])
        first = layer not in self.bars
        actor = pl.add_mesh(poly, scalars=layer, cmap="viridis" if layer != "incidence_deg" else "magma",
                            clim=_clim(layer, vals), culling="back", lighting=False, show_scalar_bar=first,
                            scalar_bar_args={"title": BAR_TITLES.get(layer, layer), "color": "white", "vertical": True,
                                             "position_x": 0.83, "position_y": 0.1, "height": 0.8, "width": 0.06,
                                             "fmt": "%.4g", "title_font_size": 16, "label_font_size": 14,
                                             "render": False},
                            name=name, render=False)
        if first:
            self.bars[layer] = pl.scalar_bars[BAR_TITLES.get(layer, layer)]
        return actor

    def show_layer(self, layer: str) -> None:
        if layer not in self.layer_actors:
            from toolkit.errors import InputError

            raise InputError(f"layer {layer!r} (allowed: {', '.join(self.layers)})")
        self.layer = layer
        for name, actors in self.layer_actors.items():
            for a in actors:
                a.SetVisibility(name == layer)
        for name, bar in self.bars.items():
            bar.SetVisibility(name == layer)

    def set_visible(self, group: str, flag: bool) -> None:
        for a in self.groups[group]:
            a.SetVisibility(bool(flag))

    def set_camera(self, which: str = "overview", view_angle: float | None = None) -> None:
        """Place the camera. The vtkCamera is set directly: pyvista's ``camera_position`` setter resets
        the clipping range from every actor's bounds (~15-30 ms a shot here), which is set explicitly."""
        prev = self.prev
        if which == "viewer":
            pos, focal, up = viewer_camera(prev)
            angle = view_angle or 100.0
        else:
            # the surface points' bounds, once per preview shown (7 ms a shot at 107k points)
            if getattr(self, "_overview", (None,))[0] is not prev:
                self._overview = (prev, overview_camera(prev, self.size))
            pos, focal, up = self._overview[1]
            angle = view_angle or 30.0
        cam = self.pl.renderer.GetActiveCamera()
        cam.SetPosition(*pos)
        cam.SetFocalPoint(*focal)
        cam.SetViewUp(*up)
        cam.SetViewAngle(angle)
        cam.SetClippingRange(0.005 * self.size, 10 * self.size)
        self.pl.renderer.camera_set = True

    def shot(self, layer: str = "light", camera: str = "overview", *, rays: bool = True,
             view_angle: float | None = None) -> np.ndarray:
        """One off-screen render, ``(H, W, 3) uint8``; the viewer's own marker is hidden from its eye."""
        self.show_layer(layer)
        self.set_visible("rays", rays and camera != "viewer")
        self.set_visible("viewer", camera != "viewer")
        self.set_camera(camera, view_angle)
        # VTK's EGL window draws in the thread's one EGL context, the one moderngl's passes (the bake,
        # the rasterizer) use too (eglGetCurrentContext is the same for both): VTK's cache of the GL
        # state is stale after them, and its first frame came out wrong (black, a scalar bar's title
        # blown up). Re-read the state before drawing.
        self.pl.render_window.GetState().Reset()
        self.pl.render()  # screenshot() may hand back the last frame: draw this one first
        img = self.pl.screenshot(return_img=True)
        return np.asarray(img)[..., :3].copy()

    def close(self) -> None:
        """Close an on-screen window; the shared off-screen plotter is only cleared (see
        :func:`offscreen_plotter`)."""
        if self.shared:
            if _SHARED.get("owner") is self:
                _SHARED.pop("owner")
            self.pl.clear()
        else:
            self.pl.close()


def _mirror_specs(venue) -> list:
    return [m.model_dump(mode="json") if hasattr(m, "model_dump") else repr(m) for m in venue.mirrors]


def overview_camera(prev, size: float | None = None):
    """``(position, focal point, view up)`` looking at the venue from outside, behind the viewer and above."""
    pts = prev.surfaces.points
    c = 0.5 * (pts.min(0) + pts.max(0))
    size = _scene_size(prev) if size is None else size
    fwd = prev.audience["world_from_view"][:, 2]
    horiz = np.array([fwd[0], fwd[1], 0.0])
    horiz = horiz / np.linalg.norm(horiz) if np.linalg.norm(horiz) > 1e-6 else np.array([0.0, 1.0, 0.0])
    side = np.cross(horiz, [0.0, 0.0, 1.0])
    d = -horiz * 1.0 + side * 0.55 + np.array([0.0, 0.0, 0.75])
    d /= np.linalg.norm(d)
    return (tuple(c + 1.25 * size * d), tuple(c), (0.0, 0.0, 1.0))


def viewer_camera(prev):
    """``(position, focal point, view up)`` from the eye along the audience view's axis."""
    r = prev.audience["world_from_view"]
    return (tuple(prev.eye), tuple(prev.eye + r[:, 2]), tuple(-r[:, 1]))


def screenshot(prev, *, layer="light", camera="overview", window_size=(640, 480), view_angle=None,
               show_rays=True) -> np.ndarray:
    """One off-screen render of a fresh :class:`Scene3D`, ``(H, W, 3) uint8``."""
    sc = Scene3D(prev, layer=layer, window_size=window_size, layers=[layer])
    try:
        return sc.shot(layer, camera, rays=show_rays, view_angle=view_angle)
    finally:
        sc.close()
