"""Per-viewer maps of a baked venue: perspective map, brightness mask, blend -- only as declared.

``compute_maps(venue, bakes, eye)`` returns, for each projector, the viewer map (eq. 34a), the
brightness mask (only if the venue declares ``inverse_square``, ``incidence`` or ``vignetting``) and
the blend (only with ``blend``, two or more projectors and an actual overlap); ``write_maps`` writes
``DIR/<projector>/perspective_map.exr`` (R, G, B = v, A = valid), ``brightness.exr`` (Y) and
``blend.exr`` (R, G, B = ``w^(1/gamma)``, W = linear weight, A = lit). Every skipped output has a
reason, which ``vstk maps`` and ``vstk plan`` print.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolkit.bake.raycast import occluded
from toolkit.counters import COUNTERS
from toolkit.io import write_exr
from toolkit.maps.blend import blend_weights
from toolkit.maps.viewer import _eye, brightness_mask, viewer_map

BRIGHTNESS_EFFECTS = ("inverse_square", "incidence", "vignetting")


@dataclass
class ProjectorMaps:
    name: str
    dirs: np.ndarray
    valid: np.ndarray
    brightness: np.ndarray | None = None
    blend: np.ndarray | None = None         # signal space, w^(1/gamma)
    blend_weight: np.ndarray | None = None  # linear
    facing_away_pct: float = 0.0


@dataclass
class MapsResult:
    eye: np.ndarray
    projectors: list
    skipped: dict = field(default_factory=dict)   # output -> reason
    warnings: list = field(default_factory=list)


def brightness_reason(venue) -> str | None:
    """None if a brightness mask is computed, else why not."""
    if not set(venue.effects) & set(BRIGHTNESS_EFFECTS):
        return "no 'inverse_square', 'incidence' or 'vignetting' in effects"
    return None


def blend_reason(venue, bakes=None) -> str | None:
    """None if the blend may be needed (overlap is decided on the baked passes), else why not."""
    if "blend" not in set(venue.effects):
        return "'blend' not in effects"
    if len(venue.projectors) < 2:
        return "only one projector"
    return None


def _bake_list(bakes):
    if hasattr(bakes, "projectors"):
        return [e.bake for e in bakes.projectors]
    return list(bakes)


def viewer_outside_messages(venue, eye) -> list[str]:
    """A line for every dome / inside-sphere surface the eye is outside of."""
    msgs = []
    for s in venue.surfaces:
        if s.type in ("dome", "sphere") and (s.type == "dome" or getattr(s, "inside", True)):
            dist = float(np.linalg.norm(eye - np.asarray(s.center, dtype=np.float64)))
            if dist >= s.radius_m:
                msgs.append(f"viewer at {tuple(round(float(x), 3) for x in eye)} is on or outside {s.type} {s.name!r} "
                            f"({dist:.3f} m from its centre, radius {s.radius_m:g} m): it sees the dome's back")
    return msgs


def brightness_options(venue, proj, bake) -> tuple[dict, float]:
    """``(brightness_mask keyword arguments, lumens)`` of one projector, with the venue's declared effects.

    ``proj`` is the venue's projector of ``bake`` (None: no vignetting, pinhole principal point at
    the centre, 1 lumen).
    """
    effects = set(venue.effects)
    vig = float(proj.brightness.vignetting) if (proj is not None and "vignetting" in effects) else 0.0
    principal = None
    if proj is not None and getattr(proj.lens, "type", "") == "pinhole":
        k = proj.lens.camera_matrix(tuple(proj.resolution))
        principal = (k[0, 2], k[1, 2])
    lumens = float(proj.brightness.lumens) if proj is not None else 1.0
    opts = dict(cos_incidence=bake.cos_incidence if "incidence" in effects else None,
                inverse_square="inverse_square" in effects, vignetting=vig, principal_point=principal)
    return opts, lumens


def brightness_normalizers(venue, bakes) -> dict[str, float]:
    """The common brightness normalizer of every projector: ``{name: q_common * lumens}``.

    ``brightness_mask(..., q_max=normalizers[name])`` gives exactly :func:`compute_maps`' mask:
    ``q / (lumens Q)`` with ``Q = max_j max(q_j) / lumens_j`` over all projectors (docs/CONTRACTS.md:
    the dimmest point of the dimmest projector, lumens-weighted, gets 1).
    """
    by_name = {p.name: p for p in venue.projectors}
    own = {}
    for b in _bake_list(bakes):
        opts, lumens = brightness_options(venue, by_name.get(b.name), b)
        own[b.name] = (brightness_mask(b.path_length, b.hit, **opts)[1], lumens)
    if not own:
        return {}
    q_common = max(q / lm for q, lm in own.values())
    return {name: q_common * lm for name, (_, lm) in own.items()}


def compute_maps(venue, bakes, eye=None, *, occlusion: bool = True, scene=None) -> MapsResult:
    """Maps of every baked projector for a viewer at ``eye`` (default: the venue's viewer position).

    Parameters
    ----------
    venue : toolkit.venue.Venue
    bakes : BakeResult or list of ProjectorBake (in venue projector order)
    eye : (3,) float, metres, optional
    occlusion : bool
        Also mask points hidden from the eye by another surface (one ray per pixel; the GL pass
        :class:`toolkit.maps.gl_pass.ViewerMapPass` does not do this). Skipped, as ``vstk plan``
        says, where no surface can hide another from this eye
        (:func:`toolkit.maps.eye_depth.occlusion_reason`: one dome or sphere, a convex room, the
        eye inside): ``skipped["occlusion"]`` says why.
    scene : TraceScene, optional
        The surfaces for the occlusion test (``build_trace_scene(venue, with_mirrors=False)``); pass
        it to reuse it across viewer moves instead of rebuilding it on every call.
    """
    effects = set(venue.effects)
    eye = _eye(venue.viewer.position if eye is None else eye)
    blist = _bake_list(bakes)
    by_name = {p.name: p for p in venue.projectors}
    result = MapsResult(eye=eye, projectors=[], warnings=viewer_outside_messages(venue, eye))
    if occlusion:
        from toolkit.maps.eye_depth import occlusion_reason

        occ_skip = occlusion_reason(venue, eye)
        if occ_skip is not None:
            result.skipped["occlusion"] = occ_skip
            occlusion = False
    if not occlusion:
        scene = None
    elif scene is None:
        from toolkit.bake.scene import build_trace_scene

        scene = build_trace_scene(venue, with_mirrors=False)
    b_reason = brightness_reason(venue)
    if b_reason:
        result.skipped["brightness"] = b_reason
    pending = []  # (maps, own mask q / q_max, lumens, own q_max): normalized together below
    for b in blist:
        dirs, valid = viewer_map(b.world_position, b.hit, eye, normals=b.surface_normal)
        if scene is not None and valid.any():
            COUNTERS["occlusion"] += 1
            hidden = np.zeros_like(valid)
            hidden[valid] = occluded(scene, eye, b.world_position[valid])
            valid &= ~hidden
            dirs = np.where(valid[..., None], dirs, 0.0)
        pm = ProjectorMaps(b.name, dirs, valid)
        lit = int(b.hit.sum())
        if lit:
            pm.facing_away_pct = 100.0 * float((b.hit & ~valid).sum()) / lit
            if pm.facing_away_pct > 50.0:
                result.warnings.append(
                    f"viewer at {tuple(round(float(x), 3) for x in eye)} sees the back of {pm.facing_away_pct:.0f}% "
                    f"of what projector {b.name!r} lights, or it is hidden (viewer outside the screen / dome?); masked")
        if b_reason is None:
            opts, lumens = brightness_options(venue, by_name.get(b.name), b)
            own, q_max = brightness_mask(b.path_length, b.hit, **opts)
            pending.append((pm, own, lumens, q_max))
        result.projectors.append(pm)
    # One normalizer for all projectors: projector i delivers lumens_i / q_i, so the gain
    # q_i / (lumens_i Q) with Q = max_j max(q_j / lumens_j) makes every lit point equally bright
    # (the dimmest point of the dimmest projector gets 1), and blend weights that sum to 1 stay
    # uniform across overlaps.
    if pending:
        q_common = max(q / lm for _, _, lm, q in pending)
        for pm, own, lumens, q_max in pending:
            pm.brightness = own * ((q_max / lumens) / q_common)  # exactly 1 for the dimmest projector
    reason = blend_reason(venue)
    if reason is None:
        gamma = venue.blend.gamma if venue.blend is not None else 2.2
        falloff = venue.blend.falloff if venue.blend is not None else 0.1
        weights, signal, overlap = blend_weights(blist, falloff=falloff, gamma=gamma)
        if not any(o.any() for o in overlap):
            reason = "no overlap between the projectors"
        else:
            for pm, w, s in zip(result.projectors, weights, signal):
                pm.blend_weight, pm.blend = w, s
    if reason is not None:
        result.skipped["blend"] = reason
    return result


def write_maps(result: MapsResult, out_dir) -> list[Path]:
    """Write every computed map; returns the written paths."""
    out_dir = Path(out_dir)
    written = []
    attrs = {"vstk.eye": ",".join(f"{x:.6g}" for x in result.eye), "vstk.frame": "world"}
    for pm in result.projectors:
        folder = out_dir / pm.name
        a = pm.valid.astype(np.float32)
        p = folder / "perspective_map.exr"
        write_exr(p, {"R": pm.dirs[..., 0], "G": pm.dirs[..., 1], "B": pm.dirs[..., 2], "A": a}, attributes=attrs)
        written.append(p)
        if pm.brightness is not None:
            p = folder / "brightness.exr"
            write_exr(p, {"Y": pm.brightness}, attributes=attrs)
            written.append(p)
        if pm.blend is not None:
            p = folder / "blend.exr"
            lit = (pm.blend_weight > 0).astype(np.float32)
            write_exr(p, {"R": pm.blend, "G": pm.blend, "B": pm.blend, "W": pm.blend_weight, "A": lit},
                      attributes=attrs)
            written.append(p)
    return written
