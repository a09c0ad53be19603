"""The content classes of the benchmark's "content" section, each as the sphere rasterizer's scene and as
the plain triangles and sphere sprites the GL baselines draw.

Classes (issue 14): (a) closed meshes (the icosphere field of :func:`toolkit.bench.scenes.bench_scene`),
(b) a triangle soup (unwelded, randomly oriented, a few pixels each, two-sided, per-face colours), (c)
the demo content (``builtin:demo``), (d) a few large triangles that cover most of the view (room walls,
a backdrop), (e) line segments and particles. Every class is placed around the workload's eye and
fills every direction (a fisheye and a mirror-dome map both see it).

For the baselines, lines become camera-facing ribbons of the line's width in map pixels at the map's
local pixel angle (as a dome tool draws wide lines), particles sphere sprites (exact silhouettes, see
:class:`toolkit.bench.baselines.RectilinearView`); materials become their base colour times the vertex
colours (the baselines are unlit), and the sphere rasterizer draws the demo the same way (its own
materials in one extra row).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from toolkit.bench.scenes import ArrayScene, bench_scene

CLASS_IDS = ("closed", "soup", "demo", "large", "lines+particles")
CLASS_TITLES = {
    "closed": "(a) closed meshes: icosphere field",
    "soup": "(b) triangle soup: unwelded, random orientation, two-sided",
    "demo": "(c) demo content (builtin:demo)",
    "large": "(d) large triangles: room walls, backdrop",
    "lines+particles": "(e) lines and particles",
}
DEMO_EYE = np.array([0.0, 0.0, 1.2])  # the demo scene's viewer


@dataclasses.dataclass
class Content:
    """One content class. ``scene``: the rasterizer's; ``tris``: plain triangles for the GL baselines and
    the ray-cast ground truth; ``sprites``: ``(centers, radii, colors)`` or None; ``cull_back``: the
    sphere rasterizer's culling, the default "auto" for every class (the closed meshes' back faces; the
    baselines draw the same faces, :func:`toolkit.bench.baselines.faces_drawn`); ``gt``: ``"raycast"`` (Embree, triangles only) or
    ``"sphere"`` (the sphere rasterizer's own exact hard tests at sub-pixel samples: the only definition
    of pixel-wide lines)."""

    cid: str
    scene: object
    tris: ArrayScene
    sprites: tuple | None
    cull_back: object
    gt: str
    #: the demo with its own materials (textures, bump maps, Phong and Gouraud lighting); ``scene`` is then
    #: the same geometry unlit (base colour x vertex colours), the picture the unlit baselines draw
    scene_materials: object | None = None

    @property
    def description(self) -> str:
        sc = self.scene
        parts = [f"{sc.triangle_count} triangles"]
        nl = sum(len(ln.segments) for ln in sc.lines)
        npart = sum(len(p.centers) for p in sc.particles)
        if nl:
            parts.append(f"{nl} line segments")
        if npart:
            parts.append(f"{npart} particles")
        return ", ".join(parts)


def _random_units(rng, n):
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def soup_arrays(n: int, eye, *, edge_m: float = 0.07, r_m=(3.0, 6.0), seed: int = 5) -> ArrayScene:
    """``n`` unwelded equilateral triangles of edge ``edge_m`` (a few pixels at 1280x720), random centres
    at ``r_m`` metres from ``eye`` in every direction, random orientation, one colour per face."""
    rng = np.random.default_rng(seed)
    c = np.asarray(eye, dtype=np.float64) + _random_units(rng, n) * rng.uniform(*r_m, (n, 1))
    u = _random_units(rng, n)
    w = rng.normal(size=(n, 3))
    w -= (w * u).sum(1, keepdims=True) * u
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    ang = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
    s = edge_m / np.sqrt(3.0)
    V = c[:, None] + s * (np.cos(ang)[None, :, None] * u[:, None] + np.sin(ang)[None, :, None] * w[:, None])
    col = np.repeat(rng.uniform(0.2, 1.0, (n, 3)), 3, axis=0)
    return ArrayScene(V.reshape(-1, 3), np.arange(3 * n).reshape(n, 3), col)


def large_arrays(eye) -> ArrayScene:
    """A room of 10 x 8 x 4 m around ``eye`` (walls, floor, ceiling: two triangles each, unwelded) and
    a backdrop screen and a stage triangle inside it: 16 triangles covering every direction."""
    e = np.asarray(eye, dtype=np.float64)
    lo, hi = e + np.array([-5.0, -4.0, -1.6]), e + np.array([5.0, 4.0, 2.4])
    quads = []
    for axis in range(3):
        for side in (0, 1):
            u, v = [(1, 2), (2, 0), (0, 1)][axis]
            q = np.zeros((4, 3))
            q[:, axis] = (lo, hi)[side][axis]
            for k, (a, b) in enumerate(((0, 0), (1, 0), (1, 1), (0, 1))):
                q[k, u] = (lo, hi)[a][u]
                q[k, v] = (lo, hi)[b][v]
            quads.append(q)
    # a backdrop 3 m in front (+X), 4 m wide, and a stage triangle on the floor
    quads.append(e + np.array([[3.0, -2.0, -1.0], [3.0, 2.0, -1.0], [3.0, 2.0, 1.5], [3.0, -2.0, 1.5]]))
    V, F, C = [], [], []
    rng = np.random.default_rng(7)
    for q in quads:
        base = sum(len(x) for x in V)
        V.append(q)
        F += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
        C.append(np.clip(rng.uniform(0.2, 0.9, 3) + 0.1 * rng.uniform(-1, 1, (4, 3)), 0, 1))
    tri = e + np.array([[1.0, -3.0, -1.5], [4.0, 0.0, -1.5], [1.0, 3.0, -1.5]])
    base = sum(len(x) for x in V)
    V.append(tri)
    F.append([base, base + 1, base + 2])
    C.append(np.array([[0.9, 0.2, 0.2], [0.2, 0.9, 0.2], [0.2, 0.2, 0.9]]))
    return ArrayScene(np.concatenate(V), np.asarray(F), np.concatenate(C))


def lines_particles(eye, pixel_angle: float, *, n_lines: int = 10_000, n_particles: int = 50_000, seed: int = 9):
    """``n_lines`` segments (0.05-0.3 m, 1.5 px wide) and ``n_particles`` spheres of 1-3 px radius at
    3-6 m from ``eye``, every direction; ``pixel_angle`` (radians) sizes the particles."""
    from toolkit.raster import Lines, Particles

    rng = np.random.default_rng(seed)
    e = np.asarray(eye, dtype=np.float64)
    a = e + _random_units(rng, n_lines) * rng.uniform(3.0, 6.0, (n_lines, 1))
    b = a + _random_units(rng, n_lines) * rng.uniform(0.05, 0.3, (n_lines, 1))
    lines = Lines(np.stack([a, b], axis=1), colors=rng.uniform(0.3, 1.0, (n_lines, 3)), width_px=1.5)
    dist = rng.uniform(3.0, 6.0, n_particles)
    c = e + _random_units(rng, n_particles) * dist[:, None]
    rad = dist * pixel_angle * rng.uniform(1.0, 3.0, n_particles)
    parts = Particles(c, rad, colors=rng.uniform(0.3, 1.0, (n_particles, 3)))
    return lines, parts


def pixel_angle_lookup(dirs: np.ndarray, valid: np.ndarray, stride: int = 4):
    """``f(directions (k, 3)) -> (k,)`` radians: the map's pixel angle (mean of the x and y neighbour
    angles) at the nearest valid map pixel of every direction (a KD-tree of every ``stride``-th pixel)."""
    from scipy.spatial import cKDTree

    d = np.asarray(dirs, dtype=np.float64)
    ax = np.arccos(np.clip((d[:, 1:] * d[:, :-1]).sum(-1), -1, 1))
    ay = np.arccos(np.clip((d[1:] * d[:-1]).sum(-1), -1, 1))
    pa = np.zeros(valid.shape)
    pa[:, :-1] += 0.5 * ax
    pa[:, -1] += 0.5 * ax[:, -1]
    pa[:-1] += 0.5 * ay
    pa[-1] += 0.5 * ay[-1]
    sub = np.zeros_like(valid)
    sub[::stride, ::stride] = True
    pick = sub & valid
    tree = cKDTree(d[pick])
    vals = pa[pick]

    def look(q):
        _, i = tree.query(np.asarray(q, dtype=np.float64))
        return vals[i]

    return look


def ribbons(segments: np.ndarray, colors: np.ndarray, width_px: float, eye, pixel_angle) -> ArrayScene:
    """Line segments ``(k, 2, 3)`` as camera-facing quads (two triangles each) whose width at each end is
    ``width_px`` times ``pixel_angle(direction)`` times the distance: wide lines as a GL renderer draws them."""
    e = np.asarray(eye, dtype=np.float64)
    A, B = segments[:, 0] - e, segments[:, 1] - e
    k = len(A)
    side = np.cross(B - A, 0.5 * (A + B))
    side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-300)
    V = np.empty((k, 4, 3))
    for j, P in enumerate((A, B)):
        dist = np.linalg.norm(P, axis=1)
        half = 0.5 * width_px * pixel_angle(P / dist[:, None]) * dist
        V[:, 2 * j] = P - half[:, None] * side
        V[:, 2 * j + 1] = P + half[:, None] * side
    base = 4 * np.arange(k)[:, None]
    F = np.concatenate([base + np.array([0, 1, 3]), base + np.array([0, 3, 2])])
    return ArrayScene(V.reshape(-1, 3) + e, F, np.repeat(np.asarray(colors, dtype=np.float64), 4, axis=0))


def _scene_arrays(scene, eye, pixel_angle) -> tuple[ArrayScene, tuple | None]:
    """The triangles (base colour x vertex colours; lines as ribbons) and sprites of a raster scene."""
    V, F, C = [], [], []
    n = 0
    for m in scene.meshes:
        mat = scene.materials[m.material]
        col = (m.colors if m.colors is not None else np.ones((len(m.vertices), 3))) * np.asarray(mat.color)
        V.append(m.vertices)
        F.append(m.faces + n)
        C.append(col)
        n += len(m.vertices)
    for ln in scene.lines:
        r = ribbons(ln.segments, ln.colors, ln.width_px, eye, pixel_angle)
        V.append(r.vertices)
        F.append(r.faces + n)
        C.append(r.colors)
        n += len(r.vertices)
    tris = ArrayScene(np.concatenate(V) if V else np.zeros((0, 3)), np.concatenate(F) if F else np.zeros((0, 3), int),
                      np.concatenate(C) if C else np.zeros((0, 3)))
    sprites = None
    if scene.particles:
        sprites = (np.concatenate([p.centers for p in scene.particles]),
                   np.concatenate([p.radii for p in scene.particles]),
                   np.concatenate([p.colors * np.asarray(scene.materials[p.material].color) for p in scene.particles]))
    return tris, sprites


SIZES = {"triangles": 100_000, "lines": 10_000, "particles": 50_000}  # the counts


def make_content(cid: str, eye, dirs, valid, *, sizes: dict | None = None) -> Content:
    """Content class ``cid`` (one of :data:`CLASS_IDS`) around ``eye`` for the map ``(dirs, valid)``;
    ``sizes``: the counts of :data:`SIZES` (triangles of the closed meshes and the soup, lines, particles)."""
    sizes = {**SIZES, **(sizes or {})}
    n_triangles = sizes["triangles"]
    from toolkit.raster import Material, Mesh, Scene

    eye = np.asarray(eye, dtype=np.float64)
    if cid in ("closed", "soup", "large"):
        arr = {"closed": lambda: bench_scene(n_triangles, eye=eye),
               "soup": lambda: soup_arrays(n_triangles, eye),
               "large": lambda: large_arrays(eye)}[cid]()
        scene = Scene(meshes=[Mesh(arr.vertices, arr.faces, colors=arr.colors)], materials=[Material(shading="unlit")])
        return Content(cid, scene, arr, None, cull_back="auto", gt="raycast")
    look = pixel_angle_lookup(dirs, valid)
    full = None
    if cid == "demo":
        from toolkit.raster.demo_scene import demo_scene

        full = _translated(demo_scene(), eye - DEMO_EYE)
        scene = unlit_copy(full)
    elif cid == "lines+particles":
        med = float(np.median(look(dirs[valid][:: 97])))
        lines, parts = lines_particles(eye, med, n_lines=sizes["lines"], n_particles=sizes["particles"])
        scene = Scene(lines=[lines], particles=[parts], materials=[Material(shading="unlit")])
    else:
        raise ValueError(f"content class {cid!r} (allowed: {', '.join(CLASS_IDS)})")
    tris, sprites = _scene_arrays(scene, eye, look)
    # the demo: its triangles ray cast (lines as ribbons; the dome and the ground cover every direction, so
    # its 12 particles and 67 lines make few edges); lines and particles: the sphere's own hard tests
    return Content(cid, scene, tris, sprites, cull_back="auto", gt="raycast" if cid == "demo" else "sphere",
                   scene_materials=full)


def unlit_copy(scene):
    """``scene`` with every material unlit and untextured (its base colour x the vertex colours): what the
    cube-face and rectilinear baselines draw, so that the methods of a class do the same work."""
    from toolkit.raster import Material

    return dataclasses.replace(scene, materials=[Material(color=tuple(m.color), shading="unlit") for m in scene.materials],
                               lights=[])


def _translated(scene, offset):
    off = np.asarray(offset, dtype=np.float64)
    return dataclasses.replace(
        scene,
        meshes=[dataclasses.replace(m, vertices=m.vertices + off) for m in scene.meshes],
        lines=[dataclasses.replace(ln, segments=ln.segments + off) for ln in scene.lines],
        particles=[dataclasses.replace(p, centers=p.centers + off) for p in scene.particles],
        lights=[dataclasses.replace(li, position=tuple(np.asarray(li.position) + off)) for li in scene.lights])


def widened_lines(scene, factor: float):
    """``scene`` with every line ``factor`` times as wide in pixels (for rendering into an ``factor x``
    supersampled map, whose pixels are ``factor`` times smaller)."""
    return dataclasses.replace(scene, lines=[dataclasses.replace(ln, width_px=ln.width_px * factor) for ln in scene.lines])
