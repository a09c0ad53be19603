"""Export a bake + maps to formats that existing players read.

- ``bourke``: Paul Bourke's warp-mesh text format (``.data``), as read by SGCT and
  Stellarium-style players: line 1 the mesh type (``2`` = rectangular), line 2 ``nx ny``, then
  ``nx * ny`` lines ``x y u v i``: the node position on the projector picture with
  ``x in [-aspect, aspect]`` (right) and ``y in [-1, 1]`` (up), the content texture coordinate
  ``(u, v)`` in [0, 1] (GL convention: v up) and the intensity in [0, 1] (brightness x blend; 0 =
  black where the node lights nothing). Rows go from the picture's bottom (y = -1) to its top.
  One file per projector: ``FILE`` for one projector, ``FILE_STEM_<projector>.data`` otherwise.
- ``mpcdi``: a VESA MPCDI ``2d``-profile package (a zip): ``mpcdi.xml``, per projector region a
  geometry warp ``<projector>/warp.pfm`` (3 float channels per warp node: the normalized content
  coordinate ``(x, y)`` with (0, 0) the content's top-left corner, and 0; NaN where the node lights
  nothing; PFM rows bottom to top) and an alpha map ``<projector>/alpha.png`` (8-bit, the
  signal-space blend x brightness at the projector's resolution, gamma embedded).

The content is what a player shows: a picture in the content model (default ``fisheye:fov=180``,
a domemaster looking up the dome axis with the audience's front at the bottom, for venues with a
dome; ``equirect`` looking along world +Y otherwise), and each node's content coordinate is the
viewer's direction to the surface point it lights (eq. 34a) projected into that model.
"""

from __future__ import annotations

import io
import zipfile
from datetime import date
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from toolkit.errors import InputError
from toolkit.io import atomic_write_bytes, atomic_write_text

FORMATS = ("bourke", "mpcdi")


def _front(venue, axis) -> np.ndarray:
    """The audience's front, perpendicular to ``axis``: where a tilted dome leans, else the viewer's forward."""
    axis = np.asarray(axis, dtype=np.float64)
    lean = axis - axis[2] * np.array([0.0, 0.0, 1.0])
    cands = [lean]
    viewer = getattr(venue, "viewer", None)
    if viewer is not None and hasattr(viewer, "world_from_viewer"):
        cands.append(np.asarray(viewer.world_from_viewer(), dtype=np.float64)[:3, 2])
    cands.append(np.array([0.0, 1.0, 0.0]))
    for c in cands:
        f = c - (c @ axis) * axis
        n = np.linalg.norm(f)
        if n > 1e-6:
            return f / n
    return np.array([1.0, 0.0, 0.0])


def default_content(venue):
    """``(model spec, content_from_world (3, 3), size)`` for a venue (see the module docstring).

    Domes: a 180-degree domemaster looking up the dome axis, the front at the picture's bottom (the
    front is where a tilted dome leans, else the viewer's forward, else world +Y). Others: an
    equirectangular panorama looking along world +Y, +Z up.
    """
    dome = next((s for s in venue.surfaces if s.type == "dome"), None)
    if dome is not None:
        axis = np.asarray(dome.axis(), dtype=np.float64)  # +Z turned by the tilt about world +X
        down = _front(venue, axis)                     # picture-down (+Y of the content frame)
        right = np.cross(down, axis)                   # X = Y x Z
        return "fisheye:fov=180", np.stack([right, down, axis]), (2048, 2048)
    # camera X = world +X, Y (down) = world -Z, Z (forward) = world +Y
    return "equirect", np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]), (4096, 2048)


def _content_model(spec):
    from toolkit.projection import parse_model

    return parse_model(spec)


def warp_nodes(pmaps, intensity, content_spec, content_from_world, content_size, grid):
    """Content coordinates of a ``grid = (nx, ny)`` of nodes over one projector's picture.

    Each node samples the viewer map of the pixel it lies in (nodes span the picture's edges).

    Returns
    -------
    s, t : (ny, nx) float64 picture coordinates of the nodes (t down, row 0 = picture top)
    st_content : (ny, nx, 2) float64 content coordinates (0 where invalid)
    valid : (ny, nx) bool
    node_intensity : (ny, nx) float64
    """
    nx, ny = (int(g) for g in grid)
    if nx < 2 or ny < 2:
        raise InputError(f"--grid {nx}x{ny}: at least 2x2 nodes")
    h, w = pmaps.valid.shape
    s = np.linspace(0.0, 1.0, nx)
    t = np.linspace(0.0, 1.0, ny)
    ss, tt = np.meshgrid(s, t)
    # a node on a pixel boundary takes the pixel right / below it (the 1e-6 makes that deterministic)
    col = np.clip(np.floor(ss * w + 1e-6).astype(int), 0, w - 1)
    row = np.clip(np.floor(tt * h + 1e-6).astype(int), 0, h - 1)
    dirs = pmaps.dirs[row, col]
    ok = pmaps.valid[row, col]
    cam = dirs @ np.asarray(content_from_world, dtype=np.float64).T
    model = _content_model(content_spec)
    st, vok = model.project(np.where(ok[..., None], cam, np.array([0.0, 0.0, 1.0])), tuple(content_size))
    st = np.asarray(st, dtype=np.float64)
    valid = ok & np.asarray(vok, dtype=bool) & np.isfinite(st).all(axis=-1)
    st = np.where(valid[..., None], st, 0.0)
    inten = np.where(valid, intensity[row, col], 0.0)
    return ss, tt, st, valid, inten


def _intensity(pm):
    out = pm.valid.astype(np.float64)
    if pm.brightness is not None:
        out = out * pm.brightness
    if pm.blend is not None:
        out = out * pm.blend
    return out


def bourke_text(ss, tt, st, valid, inten, aspect: float) -> str:
    """The ``.data`` text of one projector (see the module docstring)."""
    ny, nx = ss.shape
    lines = ["2", f"{nx} {ny}"]
    for r in range(ny - 1, -1, -1):  # bottom row first
        for c in range(nx):
            x = (2.0 * ss[r, c] - 1.0) * aspect
            y = 1.0 - 2.0 * tt[r, c]
            if valid[r, c]:
                u, v = st[r, c, 0], 1.0 - st[r, c, 1]
                i = float(np.clip(inten[r, c], 0.0, 1.0))
            else:
                u = v = i = 0.0
            lines.append(f"{x:.6f} {y:.6f} {u:.6f} {v:.6f} {i:.6f}")
    return "\n".join(lines) + "\n"


def read_bourke(path):
    """Parse a ``.data`` file: ``(mesh_type, (nx, ny), (n, 5) float64)``; for tests and round trips."""
    text = Path(path).read_text().split("\n")
    mesh_type = int(text[0].strip())
    nx, ny = (int(x) for x in text[1].split())
    rows = np.array([[float(x) for x in line.split()] for line in text[2:] if line.strip()])
    if rows.shape != (nx * ny, 5):
        raise InputError(f"{path}: expected {nx * ny} nodes of 5 numbers, got {rows.shape}")
    return mesh_type, (nx, ny), rows


def pfm_bytes(data: np.ndarray) -> bytes:
    """Colour PFM (``PF``) of ``(rows, cols, 3)`` float32, rows given top to bottom, written bottom up."""
    a = np.asarray(data, dtype="<f4")
    h, w, _ = a.shape
    return f"PF\n{w} {h}\n-1.0\n".encode("ascii") + np.ascontiguousarray(a[::-1]).tobytes()


def read_pfm(data: bytes) -> np.ndarray:
    """Inverse of :func:`pfm_bytes` (little-endian colour PFM) -> ``(rows, cols, 3)`` top to bottom."""
    parts = data.split(b"\n", 3)
    if parts[0].strip() != b"PF":
        raise InputError("not a colour PFM file (header 'PF' expected)")
    w, h = (int(x) for x in parts[1].split())
    scale = float(parts[2])
    arr = np.frombuffer(parts[3], dtype="<f4" if scale < 0 else ">f4").reshape(h, w, 3)
    return arr[::-1].astype(np.float32)


def _png_bytes(gray: np.ndarray) -> bytes:
    import cv2

    q = np.clip(np.rint(np.clip(gray, 0.0, 1.0) * 255.0), 0, 255).astype(np.uint8)
    ok, buf = cv2.imencode(".png", q)
    if not ok:  # pragma: no cover
        raise InputError("cannot encode the alpha map as PNG")
    return buf.tobytes()


def export_venue(venue, maps_result, path, fmt: str, *, content: str | None = None,
                 content_size=None, grid=(64, 36)) -> list[Path]:
    """Write the export; returns the written files.

    Parameters
    ----------
    venue : Venue
    maps_result : toolkit.maps.compute.MapsResult
    path : output file (``.data`` for bourke, ``.zip`` / ``.mpcdi`` for mpcdi)
    fmt : "bourke" | "mpcdi"
    content : str, optional -- content model spec (default: see :func:`default_content`); its frame
        is the default one for the venue
    grid : (nx, ny) warp nodes per projector
    """
    if fmt not in FORMATS:
        raise InputError(f"--format {fmt!r}: allowed {', '.join(FORMATS)}")
    spec, c_from_w, size = default_content(venue)
    if content is not None:
        spec = content
    if content_size is not None:
        size = tuple(int(x) for x in content_size)
    path = Path(path)
    projs = {p.name: p for p in venue.projectors}
    nodes = []
    for pm in maps_result.projectors:
        nodes.append((pm, warp_nodes(pm, _intensity(pm), spec, c_from_w, size, grid)))
    written = []
    if fmt == "bourke":
        for pm, (ss, tt, st, valid, inten) in nodes:
            w, h = projs[pm.name].resolution
            out = path if len(nodes) == 1 else path.with_name(f"{path.stem}_{pm.name}{path.suffix or '.data'}")
            atomic_write_text(out, bourke_text(ss, tt, st, valid, inten, w / h))
            written.append(out)
        return written
    # mpcdi 2d profile
    gamma = venue.blend.gamma if venue.blend is not None else 2.2
    regions, filesets = [], []
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for pm, (ss, tt, st, valid, inten) in nodes:
            w, h = projs[pm.name].resolution
            warp = np.zeros(valid.shape + (3,), dtype=np.float32)
            warp[..., :2] = st
            warp[~valid] = np.nan
            z.writestr(f"{pm.name}/warp.pfm", pfm_bytes(warp))
            z.writestr(f"{pm.name}/alpha.png", _png_bytes(_intensity(pm)))
            rid = quoteattr(pm.name)
            regions.append(f'      <region id={rid} xResolution="{w}" yResolution="{h}" x="0" y="0" xSize="1" ySize="1"/>')
            filesets.append(
                f"    <fileset region={rid}>\n"
                f"      <geometryWarpFile>\n"
                f"        <path>{pm.name}/warp.pfm</path>\n"
                f"        <interpolation>linear</interpolation>\n"
                f"        <componentDepth>2</componentDepth>\n"
                f"        <bitDepth>32</bitDepth>\n"
                f"        <xSamples>{valid.shape[1]}</xSamples>\n"
                f"        <ySamples>{valid.shape[0]}</ySamples>\n"
                f"      </geometryWarpFile>\n"
                f"      <alphaMap>\n"
                f"        <path>{pm.name}/alpha.png</path>\n"
                f"        <componentDepth>1</componentDepth>\n"
                f"        <bitDepth>8</bitDepth>\n"
                f"        <gammaEmbedded>{gamma:g}</gammaEmbedded>\n"
                f"      </alphaMap>\n"
                f"    </fileset>")
        xml = (
            '<?xml version="1.0" encoding="utf-8"?>\n'
            f'<MPCDI profile="2d" geometry="1" color="1" version="2.0" date="{date.today().isoformat()}">\n'
            "  <display>\n"
            f'    <buffer id="content" xResolution="{size[0]}" yResolution="{size[1]}">\n'
            + "\n".join(regions) + "\n"
            "    </buffer>\n"
            "  </display>\n"
            "  <files>\n" + "\n".join(filesets) + "\n  </files>\n"
            f"  <!-- vstk: content model {spec}, venue {venue.name} -->\n"
            "</MPCDI>\n")
        z.writestr("mpcdi.xml", xml)
    atomic_write_bytes(path, buf.getvalue())
    return [path]
