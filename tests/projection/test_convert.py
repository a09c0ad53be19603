import shutil
import subprocess

import numpy as np
import pytest

from toolkit.errors import InputError
from toolkit.projection import perspective_map
from toolkit.projection.convert import Resampler, convert_image


def _colour_of_dirs(spec, size):
    d, ok = perspective_map(spec, size)
    return ((d + 1) / 2).astype(np.float32), ok


def _decode(img):
    v = img[..., :3].astype(np.float64) * 2 - 1
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _angle(a, b):
    return np.arccos(np.clip(np.sum(a * b, axis=-1), -1, 1))


def test_identity_nearest_is_exact(rng):
    img = rng.random((32, 64, 3), dtype=np.float32)
    out, cov = convert_image(img, "equirect", "equirect", (64, 32), "nearest")
    assert np.array_equal(out, img) and cov.min() == 1


@pytest.mark.parametrize("filt", ["nearest", "bilinear", "bicubic", "aa"])
def test_equirect_to_dome_lands_on_the_right_directions(filt):
    src, _ = _colour_of_dirs("equirect", (512, 256))
    out, cov = convert_image(src, "equirect", "dome:tilt=20", (128, 128), filt)
    ref, ok = perspective_map("dome:tilt=20", (128, 128))
    inside = ok & (cov > 0.999)
    err = _angle(_decode(out)[inside], ref[inside])
    assert inside.sum() > 0.7 * ok.sum()
    assert np.median(err) < 0.01 and np.percentile(err, 99) < 0.03
    assert np.all(out[~(cov > 0)] == 0)


def test_cubemap_round_trip_smooth_picture():
    src, _ = _colour_of_dirs("equirect", (256, 128))
    cube, _ = convert_image(src, "equirect", "cubemap", (6 * 96, 96), "bicubic")
    back, cov = convert_image(cube, "cubemap", "equirect", (256, 128), "bicubic")
    assert cov.min() == 1
    assert np.abs(back - src)[8:-8].max() < 0.02


def test_aa_averages_minified_detail():
    stripes = np.zeros((512, 1024), np.float32)
    stripes[:, ::2] = 1
    a, _ = convert_image(stripes, "equirect", "rectilinear:fov=90", (64, 48), "bilinear")
    b, _ = convert_image(stripes, "equirect", "rectilinear:fov=90", (64, 48), "aa")
    assert abs(b.mean() - 0.5) < 0.01
    assert b.std() < a.std() / 4
    rs = Resampler("equirect", (1024, 512), "rectilinear:fov=90", (64, 48), "aa")
    assert rs.levels.max() >= 4 and rs.levels.min() >= 1


def test_aa_coverage_ramps_at_the_dome_rim():
    src = np.ones((64, 128), np.float32)
    _, cov = convert_image(src, "equirect", "dome", (64, 64), "aa")
    assert cov[32, 32] == 1 and cov[0, 0] == 0
    assert ((cov > 0) & (cov < 1)).sum() > 50  # partial pixels along the rim


def test_errors():
    with pytest.raises(InputError, match="allowed: nearest, bilinear, bicubic, aa"):
        Resampler("equirect", (8, 4), "dome", (8, 8), "lanczos")
    rs = Resampler("equirect", (8, 4), "dome", (8, 8))
    with pytest.raises(InputError, match="made for 8x4"):
        rs.apply(np.zeros((5, 5, 3)))


FFMPEG = shutil.which("ffmpeg")
needs_ffmpeg = pytest.mark.skipif(FFMPEG is None, reason="ffmpeg is not installed (apt-get install ffmpeg)")


def _ffmpeg(tmp_path, src_img, vf):
    from toolkit.io import read_image, write_image

    write_image(tmp_path / "in.png", src_img)
    subprocess.run([FFMPEG, "-y", "-loglevel", "error", "-i", str(tmp_path / "in.png"), "-vf", vf, "-frames:v", "1",
                    str(tmp_path / "out.png")], check=True, timeout=60)
    return read_image(tmp_path / "out.png")


@needs_ffmpeg
@pytest.mark.parametrize("vf,spec,size", [
    ("v360=input=e:output=c6x1:w=768:h=128:interp=linear", "cubemap", (768, 128)),
    ("v360=input=e:output=flat:h_fov=90:v_fov=73.7397953:w=320:h=240:interp=linear", "rectilinear:fov=90", (320, 240)),
    ("v360=input=e:output=fisheye:h_fov=180:v_fov=180:w=256:h=256:interp=linear", "fisheye:fov=180", (256, 256)),
])
def test_agrees_with_ffmpeg_v360_from_equirect(tmp_path, vf, spec, size):
    src, _ = _colour_of_dirs("equirect", (512, 256))
    got = _ffmpeg(tmp_path, src, vf)
    assert got.shape[:2] == (size[1], size[0])
    ref, ok = perspective_map(spec, size)
    err = _angle(_decode(got)[ok], ref[ok])
    assert np.mean(err) < 0.01 and np.percentile(err, 99) < 0.03  # 8-bit colour quantization
    ours, cov = convert_image(src, "equirect", spec, size, "bilinear")
    both = ok & (cov == 1)
    assert np.abs(ours - got[..., :3])[both].mean() < 2 / 255


@needs_ffmpeg
def test_agrees_with_ffmpeg_v360_from_c6x1(tmp_path):
    src, _ = _colour_of_dirs("cubemap", (6 * 128, 128))
    got = _ffmpeg(tmp_path, src, "v360=input=c6x1:output=e:w=512:h=256:interp=linear")
    ref, ok = perspective_map("equirect", (512, 256))
    err = _angle(_decode(got), ref)
    assert np.mean(err) < 0.01 and np.percentile(err, 99) < 0.03


def test_universal_to_universal_eq26():
    a = "universal:fov=250,k=0.3,l=0.6,s=0.85"
    b = "universal:fov=180,k=-0.5,l=1,s=1,fov_type=vertical"
    src, ok_a = _colour_of_dirs(a, (300, 200))
    out, cov = convert_image(src, a, b, (120, 120), "bicubic")
    ref, ok_b = perspective_map(b, (120, 120))
    inside = ok_b & (cov == 1)
    assert inside.mean() > 0.5
    err = _angle(_decode(out)[inside], ref[inside])
    assert np.median(err) < 0.01 and np.percentile(err, 99) < 0.03


def _aa_levels_whole(rs, xy, ok):
    """The footprint levels from one np.gradient over the whole map (the definition)."""
    from toolkit.projection.convert import AA_MAX

    wi = rs.in_size[0]
    grads = []
    for axis in (0, 1):
        g = np.gradient(xy, axis=axis)
        if rs.wrap:
            gx = g[..., 0]
            gx = np.where(gx > wi / 4, gx - wi / 2, np.where(gx < -wi / 4, gx + wi / 2, gx))
            g = np.stack([gx, g[..., 1]], axis=-1)
        grads.append(np.linalg.norm(g, axis=-1))
    foot = np.maximum(grads[0], grads[1])
    foot = np.where(ok & np.isfinite(foot), foot, 1.0)
    return np.clip(np.ceil(foot - 1e-9), 1, AA_MAX).astype(np.int64)


@pytest.mark.parametrize("src,dst", [("equirect", "fisheye:fov=200"), ("cubemap", "dome:tilt=20")])
def test_aa_plan_does_not_depend_on_chunks_or_threads(src, dst, monkeypatch, rng):
    import toolkit.projection.convert as conv
    import toolkit.projection.maps as maps

    in_size = (6 * 40, 40) if src == "cubemap" else (400, 200)
    img = rng.random((in_size[1], in_size[0], 3), dtype=np.float32)
    a = Resampler(src, in_size, dst, (47, 33), "aa")
    monkeypatch.setattr(conv, "CHUNK_PIXELS", 47 * 2)  # 2 rows (or 94 samples) per chunk
    monkeypatch.setattr(conv, "_REMAP_ROWS", 7)  # the blocks of apply
    monkeypatch.setattr(maps, "THREADS", 3)
    b = Resampler(src, in_size, dst, (47, 33), "aa")
    assert np.array_equal(a.levels, b.levels) and a.levels.max() > 1
    xy, ok = conv.source_coordinates(src, in_size, dst, (47, 33))
    assert np.array_equal(b.levels, _aa_levels_whole(b, b._keep_in_face(xy, 0), ok))
    for pa, pb in zip(a.plan, b.plan):
        assert all(np.array_equal(x, y) for x, y in zip(pa, pb))
    assert np.array_equal(a.coverage, b.coverage)
    assert np.array_equal(a.apply(img), b.apply(img))


def test_source_coordinates_of_points_match_the_pixel_centres(monkeypatch):
    import toolkit.projection.convert as conv
    from toolkit.projection import pixel_centres

    xy, ok = conv.source_coordinates("equirect", (256, 128), "dome", (31, 29))
    monkeypatch.setattr(conv, "CHUNK_PIXELS", 50)
    xy2, ok2 = conv.source_coordinates("equirect", (256, 128), "dome", (31, 29), pixel_centres((31, 29)), threads=2)
    assert np.array_equal(xy, xy2) and np.array_equal(ok, ok2) and not ok.all()
    assert np.all(xy[~ok] == 0)


def test_filters_mask_invalid_pixels_to_zero(rng):
    img = rng.random((64, 128, 3), dtype=np.float32) + 0.5
    for filt in ("nearest", "bilinear", "bicubic"):
        out, cov = convert_image(img, "equirect", "dome", (40, 40), filt)
        assert out.dtype == np.float32 and np.all(out[cov == 0] == 0) and np.all(out[cov == 1] > 0)
