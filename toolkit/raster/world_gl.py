"""The rasterizer's hooks for a world-position map (:class:`toolkit.raster.map_input.WorldMap`).

``Rasterizer(ctx, world=WorldMap(...))`` calls these: :func:`world_init` once (the packed surface
points into the map buffer, the per-bake tile bounds into small buffers), :func:`world_move` at the
start of a frame whose eye differs from the last one (``world_bounds.comp``: the tile cones of every
binning level and the finest tiles' corner bounds, O(tiles); only the top level's few hundred cones
come back for the numpy coarse binning), and :func:`world_defines` / :func:`world_bind` /
:func:`world_uniforms` when the raster and shading passes run (``#define WORLD 1``: the pass forms
``normalize(S - O)`` per pixel, ``shaders/raster/map_world.glsl``). Nothing is allocated per move.
The eye's occlusion depth cube (:class:`toolkit.maps.eye_depth.EyeDepthPass`) is used where
``rasterizer.occlusion`` holds one whose ``active`` is set.
"""

from __future__ import annotations

import time

import numpy as np

from toolkit.gl import load_shader
from toolkit.gl import buffer_texture
from toolkit.gl.shaders import set_uniform as _set
from toolkit.raster.binning import CONE_SETS, MARGIN_MITER_PX, MARGIN_PX, MARGIN_TIGHT_PX

#: the world buffer texture's unit and the occlusion cube's (raster.comp, map_world.glsl)
WORLD_UNIT = 9
OCC_UNIT = 8


def world_init(r) -> None:
    """Upload the packed map and the per-bake bounds; clear the output once."""
    ctx, w = r.ctx, r.world
    r.map_buf.write(np.ascontiguousarray(w.packed).tobytes())
    r._wprog = {c: load_shader(ctx, "raster/world_bounds.comp", {"CORNERS": c}) for c in (0, 1)}
    r._wbufs = []
    for lv in r.levels:
        b = w.bounds(lv["px"])
        lv["wbounds"] = ctx.buffer(b.astype(np.float32).tobytes())
        r._wbufs.append(lv["wbounds"])
    r._wcorner_in = ctx.buffer(w.corner_input(r.tile).astype(np.float32).tobytes())
    r._wbufs.append(r._wcorner_in)
    r._wtex = buffer_texture.BufferTexture(ctx, "rgba32ui") if r._btex is not None else None
    r.occlusion = None
    r._world_eye = None
    # tiles without a lit pixel never get a primitive (whatever the eye); the others are cleared by
    # the raster plan when a frame leaves them empty
    r.live_tiles = w.bounds(r.tile)[:, 1, 1] > 0.5
    r._dirty = np.zeros(r.n_tiles, bool)
    r.pixel_angle = 0.0
    r._clear_all_tiles()


def world_move(r, eye) -> float:
    """The tile bounds for a new eye (world metres); returns the ms it took (0.0: the same eye)."""
    e = r.world.eye_rel(eye)
    if r._world_eye is not None and np.array_equal(e, r._world_eye):
        return 0.0
    t0 = time.perf_counter()
    er = tuple(float(x) for x in e)
    cones = r._wprog[0]
    _set(cones, "eye_rel", er)
    _set(cones, "margins", (float(MARGIN_MITER_PX), float(MARGIN_PX), float(MARGIN_TIGHT_PX)))
    for lv in r.levels:
        lv["wbounds"].bind_to_storage_buffer(0)
        lv[("buf", True)].bind_to_storage_buffer(2)
        lv[("buf", False)].bind_to_storage_buffer(3)
        lv[("buf", "tight")].bind_to_storage_buffer(5)
        _set(cones, "n_tiles", lv["n"])
        cones.run(-(-lv["n"] // 64))
        for key in CONE_SETS:
            lv.pop(("cones", key), None)  # CPU copies are stale now
    corners = r._wprog[1]
    _set(corners, "eye_rel", er)
    _set(corners, "n_tiles", r.n_tiles)
    r.levels[0]["wbounds"].bind_to_storage_buffer(0)
    r._wcorner_in.bind_to_storage_buffer(1)
    r.corner_buf.bind_to_storage_buffer(2)
    corners.run(-(-r.n_tiles // 64))
    r.ctx.memory_barrier()
    top = len(r.levels) - 1
    for key in CONE_SETS:
        r._level_cones(top, key)
    c = r.levels[top][("cones", True)]
    r.pixel_angle = float(c[:, 1, 2].max()) if len(c) else 0.0
    r._world_eye = e
    return 1e3 * (time.perf_counter() - t0)


def _occ_active(r) -> bool:
    occ = getattr(r, "occlusion", None)
    return occ is not None and bool(occ.active)


def world_defines(r) -> dict:
    """The raster pass's defines of a world-position map."""
    return {"WORLD": 1, "WORLD_NORMALS": int(r.world.normals is not None), "OCCLUDE": int(_occ_active(r)),
            "DELTA_KIND": 0 if r.delta_kind == "eq3a" else 1}


def world_bind(r, texfetch: bool) -> None:
    """Bind the world buffer texture (the raster pass's ``t_world``) and the occlusion cube."""
    if texfetch and r._wtex is not None:
        r._wtex.bind(r.map_buf, WORLD_UNIT)
    if _occ_active(r):
        r.occlusion.texture.use(location=OCC_UNIT)


def world_uniforms(r, prog) -> None:
    """The eye (relative to the map's origin) and the occlusion cube's uniforms of one program."""
    _set(prog, "eye_rel", tuple(float(x) for x in r._world_eye))
    if _occ_active(r):
        occ = r.occlusion
        _set(prog, "occ_n", int(occ.n))
        if "occ_face" in prog:
            prog["occ_face"].value = [tuple(f.ravel().astype(float)) for f in occ.faces]  # columns r, u, z
        _set(prog, "occ_tol", (float(occ.tol[0]), float(occ.tol[1])))


def world_release(r) -> None:
    for b in getattr(r, "_wbufs", []):
        b.release()
    r._wbufs = []
    for p in getattr(r, "_wprog", {}).values():
        p.release()
    r._wprog = {}
    if getattr(r, "_wtex", None) is not None:
        r._wtex.release()
        r._wtex = None
