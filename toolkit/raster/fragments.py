"""Fragment evaluation of the float64 reference: masks, distance, barycentrics, attributes [F (1)-(18)].

Works on flat lists of (primitive, pixel) pairs so that every hidden-surface mode is a vectorised
reduction afterwards. The GLSL twin is ``shaders/raster/fragment.glsl``.

Triangles under pstep/gpstep: the edges whose ``soft`` bit is clear (internal edges of a mesh, see
:func:`toolkit.raster.primitives.internal_edges`) take the hard, watertight bstep test, the farther
face of a fold takes :func:`inner_step` (its ramp one pixel inwards); the miter cap
only clips outside the triangle (a pixel centre inside all three edges keeps its edge coverage).
The three edge values combine by :func:`overlap_coverage` (corner model ``"overlap"``, the default) or
by their minimum as (1b) prints it (``"min"``). bstep is unchanged (its steps are 0 or 1: both models
give the minimum).
"""

from __future__ import annotations

import numpy as np

from toolkit.raster.primitives import FLAG_BUMP, FLAG_NORMAL, FLAG_TEXTURE, LINE, PARTICLE, TRI
from toolkit.raster.steps import STEPS, ramp_width, tie_break
from toolkit.shading.lighting import bump_normal
from toolkit.shading.textures import sample_bilinear, texture_gradient

GUARD_PX = 3.0  # how far (pixels) outside its bounding cap a triangle without the miter test may reach
#: how a triangle's three edge ramps make its coverage: "overlap" (:func:`overlap_coverage`) or "min" (1b)
CORNER_MODELS = ("overlap", "min")
DEFAULT_CORNER_MODEL = "overlap"


def pair_overlap(u1, u2, c):
    """The part of a pixel outside both of two edges, from the parts ``u1, u2`` outside each and the
    cosine ``c = n1 . n2`` of the angle between their inward normals: nested half-planes (``c = 1``)
    overlap by ``min(u1, u2)``, perpendicular ones (``c = 0``) by ``u1 u2`` (a box pixel cut along its
    axes: exact), opposite ones (``c = -1``) by ``max(u1 + u2 - 1, 0)``; linear in ``|c|`` in between."""
    p = u1 * u2
    t = np.where(c >= 0, np.minimum(u1, u2), np.maximum(u1 + u2 - 1.0, 0.0))
    return p + np.abs(c) * (t - p)


def overlap_coverage(r1, r2, r3, c12, c23, c31):
    """A triangle's coverage from its three edge ramps ``r_k`` (each the covered part of the pixel
    inside edge k) and the cosines ``c_jk`` between the edges' unit normals.

    By inclusion-exclusion over the three regions outside the edges (no point is outside all three edges
    of a triangle): ``1 - (u1 + u2 + u3) + overlap12 + overlap23 + overlap31`` with ``u_k = 1 - r_k`` and
    :func:`pair_overlap`, kept within its bounds ``max(r1 + r2 + r3 - 2, 0)`` and ``min(r1, r2, r3)``.
    Where at most one ramp is partial it is that ramp, the minimum of (1b); at a corner it is not: a
    pixel centred on a right-angled corner is covered 1/4, which the minimum puts at 1/2. GLSL twin:
    ``vs_corners`` in ``shaders/raster/fragment.glsl``.
    """
    r1, r2, r3 = (np.asarray(r, dtype=np.float64) for r in (r1, r2, r3))
    mn = np.minimum(r1, np.minimum(r2, r3))
    u1, u2, u3 = 1.0 - r1, 1.0 - r2, 1.0 - r3
    cov = 1.0 - u1 - u2 - u3 + pair_overlap(u1, u2, c12) + pair_overlap(u2, u3, c23) + pair_overlap(u3, u1, c31)
    cov = np.clip(cov, np.maximum(r1 + r2 + r3 - 2.0, 0.0), mn)
    return np.where((mn <= 0) | (r1 + r2 + r3 - mn >= 2.0), mn, cov)


def edge_step(g, gx, gy, delta, step: str, ramp: str, tie=None):
    """One sphere test's step: ``bstep`` (``g > 0``, ``g == 0`` decided by ``tie``), ``pstep`` (ramp
    ``w`` from ``gx, gy``) or ``gpstep`` (ramp ``1/delta``)."""
    if step == "bstep":
        out = g > 0
        if tie is not None:
            out = out | ((g == 0) & tie)
        return out.astype(np.float64)
    if step == "pstep":
        w = ramp_width(gx, gy, ramp)
        ok = w > 0
        return np.where(ok, np.clip(g / np.where(ok, w, 1.0) + 0.5, 0.0, 1.0), (g > 0).astype(np.float64))
    if step == "gpstep":
        # delta 0 (a map without derivatives: constant, or one pixel): the hard test, as pstep's zero width
        hard = g > 0 if tie is None else (g > 0) | ((g == 0) & tie)
        return np.where(delta > 0, np.clip(delta * g + 0.5, 0.0, 1.0), hard.astype(np.float64))
    raise ValueError(f"step {step!r} (allowed: {', '.join(STEPS)})")


def inner_step(g, gx, gy, delta, step: str, ramp: str):
    """The ramp of :func:`edge_step` moved one pixel inwards (0 up to half a pixel inside the edge,
    1 from one and a half): pstep ``clamp(g / w - 1/2, 0, 1)``, gpstep ``clamp(delta g - 1/2, 0, 1)``."""
    if step == "pstep":
        w = ramp_width(gx, gy, ramp)
        ok = w > 0
        return np.where(ok, np.clip(g / np.where(ok, w, 1.0) - 0.5, 0.0, 1.0), (g > 0).astype(np.float64))
    return np.where(delta > 0, np.clip(delta * g - 0.5, 0.0, 1.0), (g > 0).astype(np.float64))


def evaluate(prims, pi, G, dgx, dgy, delta, *, step="pstep", ramp="grad", miter=True, materials=None,
             corners=DEFAULT_CORNER_MODEL):
    """Evaluate pairs: primitive ``pi (n,)`` at pixel data ``G, dgx, dgy (n, 3)``, ``delta (n,)``.
    ``corners``: how a triangle's edge ramps combine (:data:`CORNER_MODELS`).

    Returns a dict of ``(n, ...)`` float64 arrays: ``mask`` (coverage in [0, 1]), ``inside`` (bool, the
    pixel centre passes every test), ``r`` (distance, metres), ``bary (n, 3)`` (triangles; lines and
    particles: zeros), ``color (n, 3)``, ``normal (n, 3)`` (zeros where no material asks for one).
    """
    n = len(pi)
    kind = prims.kind[pi]
    cap = prims.cap[pi]
    out = dict(mask=np.zeros(n), inside=np.zeros(n, bool), r=np.zeros(n), bary=np.zeros((n, 3)),
               color=np.zeros((n, 3)), normal=np.zeros((n, 3)))

    def dot(a, b):
        return np.einsum("ij,ij->i", a, b)

    # cap test, scaled by 1/sin(cap radius) so that it is about the angular distance to the cap's rim
    # (gpstep's delta assumes unit gradient; pstep and bstep do not change)
    inv_s = 1.0 / np.maximum(np.sqrt(np.maximum(1.0 - cap[:, 3] ** 2, 0.0)), 1e-12)
    gc = (dot(G, cap[:, :3]) - cap[:, 3]) * inv_s
    gcx, gcy = dot(dgx, cap[:, :3]) * inv_s, dot(dgy, cap[:, :3]) * inv_s

    t = kind == TRI
    if np.any(t):
        idx = np.nonzero(t)[0]
        nn = prims.n[pi[idx]]
        Gi, gxi, gyi, di = G[idx], dgx[idx], dgy[idx], delta[idx]
        soft = prims.soft[pi[idx]]
        ins = np.ones(len(idx), bool)
        gs, ramps = [], []
        for k in range(3):
            g = dot(Gi, nn[:, k])
            gs.append(g)
            tie = tie_break(nn[:, k])
            mk = edge_step(g, dot(gxi, nn[:, k]), dot(gyi, nn[:, k]), di, step, ramp, tie)
            if step != "bstep":
                # internal edge (shared with a neighbour of the same mesh seen side by side): hard and
                # watertight, each pixel centre to exactly one of the two; boundary edges keep the ramp
                hard = edge_step(g, None, None, None, "bstep", ramp, tie)
                mk = np.where((soft >> k) & 1 != 0, mk, hard)
                far = (soft >> (k + 3)) & 1 != 0
                if np.any(far):
                    # the farther face of a fold: its ramp moved one pixel inwards, so that it adds
                    # nothing where the nearer face's ramp (same edge, same side) is partial
                    mk = np.where(far, inner_step(g, dot(gxi, nn[:, k]), dot(gyi, nn[:, k]), di, step, ramp), mk)
            ramps.append(mk)
            ins &= g >= 0
        if step != "bstep" and corners == "overlap":
            # the cosines between the float64 unit normals (the GLSL twin takes them of the float32 records)
            m = overlap_coverage(*ramps, dot(nn[:, 0], nn[:, 1]), dot(nn[:, 1], nn[:, 2]), dot(nn[:, 2], nn[:, 0]))
        else:
            m = np.minimum(ramps[0], np.minimum(ramps[1], ramps[2]))
        if miter:
            mc = edge_step(gc[idx], gcx[idx], gcy[idx], di, step, ramp, np.ones(len(idx), bool))
            if step != "bstep":
                # the cap only clips the ramps' corner spikes outside the triangle; a pixel centre
                # inside keeps its edge coverage (else the pixels at an internal vertex would lose
                # coverage that no neighbour gives back)
                mc = np.where(ins, 1.0, mc)
            m = np.minimum(m, mc)
        else:
            # without the miter test the corner spikes of pstep/gpstep are clipped GUARD pixels out
            wc = np.sqrt(gcx[idx] ** 2 + gcy[idx] ** 2)
            m = np.where(gc[idx] >= -GUARD_PX * wc, m, 0.0)
        el = prims.elen[pi[idx]]
        e = np.stack(gs, axis=1) * el  # e_1 = G.(AxB), e_2 = G.(BxC), e_3 = G.(CxA)
        se = e.sum(axis=1)
        pos = se > 0
        r = np.where(pos, prims.det[pi[idx]] / np.where(pos, se, 1.0), prims.rmax[pi[idx]])
        r = np.clip(r, prims.rmin[pi[idx]], prims.rmax[pi[idx]])
        b = np.stack([e[:, 1], e[:, 2], e[:, 0]], axis=1)  # (b_A, b_B, b_C)
        b = np.clip(b, 0.0, None)
        sb = b.sum(axis=1)
        b = np.where((sb > 0)[:, None], b / np.where(sb > 0, sb, 1.0)[:, None], 1.0 / 3.0)
        out["mask"][idx], out["inside"][idx], out["r"][idx], out["bary"][idx] = m, ins, r, b
        out["color"][idx] = np.einsum("ij,ijk->ik", b, prims.color[pi[idx]])
        fl = prims.flags[pi[idx]]
        if np.any(fl & FLAG_TEXTURE) and materials is not None:
            uv = np.einsum("ij,ijk->ik", b, prims.uv[pi[idx]])
            tex_sel = (fl & FLAG_TEXTURE) != 0
            mats = prims.material[pi[idx]]
            for mi in np.unique(mats[tex_sel]):
                s = tex_sel & (mats == mi)
                out["color"][idx[s]] *= sample_bilinear(materials[mi].texture, uv[s])
        nsel = (fl & FLAG_NORMAL) != 0
        if np.any(nsel):
            nrm = np.einsum("ij,ijk->ik", b[nsel], prims.normal[pi[idx[nsel]]])
            bsel = (fl[nsel] & FLAG_BUMP) != 0
            if np.any(bsel) and materials is not None:
                uv = np.einsum("ij,ijk->ik", b[nsel][bsel], prims.uv[pi[idx[nsel][bsel]]])
                tan = prims.tangent[pi[idx[nsel][bsel]]]
                mats = prims.material[pi[idx[nsel][bsel]]]
                fu = np.zeros(len(uv))
                fv = np.zeros(len(uv))
                for mi in np.unique(mats):
                    s = mats == mi
                    fu[s], fv[s] = texture_gradient(materials[mi].bump, uv[s])
                    fu[s] *= materials[mi].bump_scale
                    fv[s] *= materials[mi].bump_scale
                nb = nrm[bsel]
                # orient N = P_u x P_v like the interpolated normal
                pn = np.cross(tan[:, 0], tan[:, 1])
                sgn = np.where(np.einsum("ij,ij->i", pn, nb) < 0, -1.0, 1.0)[:, None]
                nrm[bsel] = sgn * bump_normal(sgn * nb * np.linalg.norm(pn, axis=-1, keepdims=True)
                                              / np.maximum(np.linalg.norm(nb, axis=-1, keepdims=True), 1e-300),
                                              tan[:, 0], tan[:, 1], fu, fv)
            ln = np.linalg.norm(nrm, axis=-1, keepdims=True)
            out["normal"][idx[nsel]] = nrm / np.where(ln > 0, ln, 1.0)

    li = kind == LINE
    if np.any(li):
        idx = np.nonzero(li)[0]
        nrm = prims.n[pi[idx], 0]
        g = dot(G[idx], nrm)
        gx, gy = dot(dgx[idx], nrm), dot(dgy[idx], nrm)
        half = 0.5 * prims.width[pi[idx]]
        if step == "gpstep":
            w = np.where(delta[idx] > 0, 1.0 / np.where(delta[idx] > 0, delta[idx], 1.0), 0.0)
        else:
            w = ramp_width(gx, gy, ramp)
        okw = w > 0
        d = np.where(okw, np.abs(g) / np.where(okw, w, 1.0), np.inf)  # distance in pixels
        if step == "bstep":
            prof = (d < half).astype(np.float64)
        else:
            prof = np.clip(half + 0.5 - d, 0.0, 1.0)
        seg = edge_step(gc[idx], gcx[idx], gcy[idx], delta[idx], step, ramp, np.ones(len(idx), bool))
        out["mask"][idx] = np.minimum(prof, seg)
        out["inside"][idx] = (d <= half) & (gc[idx] >= 0)
        # distance to the point of the line seen along G projected into the line's plane
        A, Bm = prims.pos[pi[idx], 0], prims.pos[pi[idx], 1]
        Gp = G[idx] - g[:, None] * nrm
        den = dot(np.cross(Gp, Bm - A), nrm)
        num = prims.elen[pi[idx], 0]
        okd = den > 0
        r = np.where(okd, num / np.where(okd, den, 1.0), prims.rmax[pi[idx]])
        out["r"][idx] = np.clip(r, prims.rmin[pi[idx]], prims.rmax[pi[idx]])
        out["color"][idx] = prims.color[pi[idx], 0]

    pa = kind == PARTICLE
    if np.any(pa):
        idx = np.nonzero(pa)[0]
        eye_in = cap[idx, 3] <= -1.0
        m = edge_step(gc[idx], gcx[idx], gcy[idx], delta[idx], step, ramp, np.ones(len(idx), bool))
        out["mask"][idx] = np.where(eye_in, 1.0, m)
        out["inside"][idx] = eye_in | (gc[idx] >= 0)
        Pc = prims.pos[pi[idx], 0]
        rad = prims.radius[pi[idx]]
        gp = dot(G[idx], Pc)
        disc = np.maximum(gp * gp - dot(Pc, Pc) + rad * rad, 0.0)
        r = np.where(eye_in, gp + np.sqrt(disc), gp - np.sqrt(disc))
        r = np.clip(r, prims.rmin[pi[idx]], prims.rmax[pi[idx]])
        out["r"][idx] = r
        col = prims.color[pi[idx], 0].copy()
        fl = prims.flags[pi[idx]]
        if np.any(fl & FLAG_TEXTURE) and materials is not None:
            lp = np.linalg.norm(Pc, axis=-1)
            xh, yh = prims.n[pi[idx], 0], prims.n[pi[idx], 1]
            uv = np.stack([dot(G[idx], xh), dot(G[idx], yh)], 1) * (lp / (2.0 * rad))[:, None] + 0.5
            mats = prims.material[pi[idx]]
            for mi in np.unique(mats[(fl & FLAG_TEXTURE) != 0]):
                s = ((fl & FLAG_TEXTURE) != 0) & (mats == mi)
                col[s] *= sample_bilinear(materials[mi].texture, np.clip(uv[s], 0.0, 1.0), wrap=False)
        out["color"][idx] = col
        nsel = (fl & FLAG_NORMAL) != 0
        if np.any(nsel):
            nrm = r[nsel, None] * G[idx[nsel]] - Pc[nsel]
            nrm = nrm / rad[nsel, None]
            ln = np.linalg.norm(nrm, axis=-1, keepdims=True)
            out["normal"][idx[nsel]] = nrm / np.where(ln > 0, ln, 1.0)
    return out
