"""Build the tracer's scene from a venue: analytic shapes where exact, Open3D meshes otherwise.

``geometry="exact"`` intersects dome / sphere / cylinder / plane / box surfaces and spherical mirrors
analytically (float64, exact); ``geometry="mesh"`` uses the venue's tessellation
(``toolkit.venue.geometry.surface_mesh`` / ``mirror_mesh``) for everything, which is what the GL
path renders. Mesh surfaces and mesh mirrors always go through Open3D.
"""

from __future__ import annotations

import numpy as np

from toolkit.bake.raycast import MeshMirror, MeshShape, TraceScene
from toolkit.bake.shapes import Box, Cylinder, Dome, Rect, Sphere, SphereMirror
from toolkit.errors import InputError

GEOMETRY_MODES = ("exact", "mesh")


def _vec(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).reshape(3)


def analytic_surface(surface):
    """The exact shape of a venue surface, or None for a mesh surface."""
    kind = surface.type
    if kind == "dome":
        return Dome(center=_vec(surface.center), radius_m=float(surface.radius_m), name=surface.name,
                    tilt_deg=float(getattr(surface, "tilt_deg", 0.0) or 0.0),
                    elevation_deg=tuple(float(e) for e in (getattr(surface, "elevation_deg", None) or (0.0, 90.0))))
    if kind == "sphere":
        return Sphere(center=_vec(surface.center), radius_m=float(surface.radius_m),
                      inside=bool(getattr(surface, "inside", True)), name=surface.name)
    if kind == "cylinder":
        return Cylinder(center=_vec(surface.center), radius_m=float(surface.radius_m),
                        height_m=float(surface.height_m),
                        arc_deg=tuple(float(a) for a in (getattr(surface, "arc_deg", None) or (-180.0, 180.0))),
                        inside=bool(getattr(surface, "inside", True)), name=surface.name)
    if kind == "plane":
        return Rect(center=_vec(surface.center), normal=_vec(surface.normal), up=_vec(surface.up),
                    size_m=tuple(float(s) for s in surface.size_m), name=surface.name)
    if kind == "box":
        return Box(center=_vec(surface.center), size_m=tuple(float(s) for s in surface.size_m),
                   inside=bool(getattr(surface, "inside", True)), name=surface.name)
    if kind == "mesh":
        return None
    raise InputError(f"surface {surface.name!r}: type {kind!r} is not supported by the bake "
                     "(allowed: dome, sphere, cylinder, plane, box, mesh)")


def build_trace_scene(venue, geometry: str = "exact", with_mirrors: bool | None = None) -> TraceScene:
    """A :class:`TraceScene` with the venue's surfaces (in venue order) and, if asked, its mirrors.

    ``with_mirrors`` defaults to whether the venue declares the ``mirror`` effect.
    """
    if geometry not in GEOMETRY_MODES:
        raise InputError(f"geometry {geometry!r}: allowed {', '.join(GEOMETRY_MODES)}")
    if with_mirrors is None:
        with_mirrors = "mirror" in set(venue.effects)
    surfaces = []
    for surf in venue.surfaces:
        shape = analytic_surface(surf) if geometry == "exact" else None
        if shape is None:
            from toolkit.venue.geometry import surface_mesh

            mesh = surface_mesh(surf, venue.base_dir)
            shape = MeshShape.from_trimesh(mesh, name=surf.name, smooth=False)
        surfaces.append(shape)
    mirrors = []
    if with_mirrors:
        for m in venue.mirrors:
            if m.type == "sphere" and geometry == "exact":
                cap = getattr(m, "cap", None)
                axis = _vec(cap.axis) if cap is not None else np.array([0.0, 0.0, 1.0])
                half = float(cap.half_angle_deg) if cap is not None else 180.0
                mirrors.append(SphereMirror(center=_vec(m.center), radius_m=float(m.radius_m),
                                            cap_axis=axis, cap_half_angle_deg=half, name=m.name))
            else:
                from toolkit.venue.geometry import mirror_mesh

                mesh = mirror_mesh(m, venue.base_dir)
                mirrors.append(MeshMirror(np.asarray(mesh.vertices), np.asarray(mesh.faces), name=m.name,
                                          vertex_normals=np.asarray(mesh.vertex_normals)))
    return TraceScene(surfaces=surfaces, mirrors=mirrors)
