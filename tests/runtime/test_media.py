"""Fulldome / 360 media through viewer maps: the GPU sampler against its numpy twin, a direction
round trip, orientation conventions, and a video decoded in the background (late frames counted)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from toolkit.projection import parse_model, perspective_map
from toolkit.runtime.media import MediaContent, VideoSource, sample_media_reference, world_from_media


def _dirs_view(size=(96, 64), seed=3):
    """Directions of a wide pinhole-like view (a stand-in for a viewer map), some pixels invalid."""
    d, ok = perspective_map("fisheye:fov=170", size)
    r = np.random.default_rng(seed)
    ok = ok & (r.random(ok.shape) > 0.05)
    return d, ok


def _smooth_media(w, h):
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([0.5 + 0.4 * np.sin(x / w * 2 * np.pi), 0.5 + 0.4 * np.cos(y / h * 2 * np.pi),
                     (x + y) / (w + h)], axis=-1).astype(np.float32)


def test_world_from_media_conventions():
    dome = world_from_media("fisheye")
    np.testing.assert_allclose(dome[:, 2], [0, 0, 1])    # optical axis: the zenith
    np.testing.assert_allclose(dome[:, 1], [0, -1, 0])   # picture down: the back, so the top is the front (+Y)
    eq = world_from_media("equirect")
    np.testing.assert_allclose(eq[:, 2], [0, 1, 0])      # the picture's centre: the front
    np.testing.assert_allclose(eq[:, 1], [0, 0, -1])     # picture down: world down
    tilted = world_from_media("fisheye", (0.0, 30.0, 0.0))
    assert tilted[1, 2] < 0                              # pitch leans the zenith towards -Y
    for r in (dome, eq, tilted):
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)


@pytest.mark.parametrize("spec", ["fisheye:fov=180", "equirect"])
def test_gpu_matches_numpy_twin_when_magnified(gl_ctx, tmp_path, spec):
    from toolkit.io import write_exr

    media = _smooth_media(48, 24 if spec == "equirect" else 48)  # few texels: the filter stays at level 0
    path = tmp_path / "m.exr"
    write_exr(path, {"R": media[..., 0], "G": media[..., 1], "B": media[..., 2]})
    mc = MediaContent(path, model=spec, orientation_deg=(10.0, -20.0, 5.0))
    mc.start(gl_ctx)
    try:
        dirs, ok = _dirs_view()
        dirs_w = dirs @ world_from_media("fisheye", (0.0, 0.0, 0.0)).T  # look up at the dome
        got = mc.sample(dirs_w, ok)
        want, ok_ref = sample_media_reference(media, parse_model(spec), mc.media_from_world, dirs_w, ok,
                                              wrap_s=bool(mc.wrap_s))
        # compare where the filter stays at level 0: the neighbours' footprint is under a texel
        # (near an equirect's poles the meridians converge and the mipmap rightly averages)
        st, _ = parse_model(spec).project(dirs_w.reshape(-1, 3) @ mc.media_from_world.T, mc.size)
        st = st.reshape(dirs_w.shape[:2] + (2,)) * np.array(mc.size)
        fx = np.abs(np.diff(st, axis=1, append=st[:, -1:])).max(-1)
        fy = np.abs(np.diff(st, axis=0, append=st[-1:])).max(-1)
        magnified = (fx < 0.9) & (fy < 0.9)
        both = ok & ok_ref & magnified
        assert both.mean() > 0.6
        err = np.abs(got[both] - want[both])
        assert np.quantile(err, 0.99) < 2e-3 and err.max() < 0.05, (np.quantile(err, 0.99), err.max())
        assert np.all(got[~ok] == 0) and np.all(np.isfinite(got))
    finally:
        mc.close()


def test_lit_edge_pixels_keep_their_quads_footprint(gl_ctx, tmp_path):
    """A dome model's lookup takes its 2x2 quad's implicit footprint; a pixel outside the map lends it a
    lit quad-mate's (s, t). So a lit pixel beside unlit ones samples the level of detail its interior
    neighbours get, not the near 1x1 level a jump to (0, 0) would pick. A ramp picture is linear, so every
    level of detail short of the coarsest gives about the same colour: the masked and the unmasked views
    agree on the pixels lit in both."""
    from toolkit.io import write_exr

    n = 512
    y, x = np.mgrid[0:n, 0:n]
    media = np.stack([(x + 0.5) / n, (y + 0.5) / n, np.full((n, n), 0.25)], axis=-1).astype(np.float32)
    path = tmp_path / "ramp.exr"
    write_exr(path, {"R": media[..., 0], "G": media[..., 1], "B": media[..., 2]})
    mc = MediaContent(path, model="fisheye:fov=180")
    mc.start(gl_ctx)
    try:
        assert mc.quad_footprint
        dirs, ok_all = perspective_map("fisheye:fov=170", (64, 48))  # ~7 texels a pixel: level ~3
        dirs_w = dirs @ world_from_media("fisheye").T
        full = mc.sample(dirs_w, ok_all).copy()
        r = np.random.default_rng(5)
        ok = ok_all & (r.random(ok_all.shape) > 0.15)
        ok[20:30, 25:40] = False  # a hole: a ring of lit pixels beside it
        masked = mc.sample(dirs_w, ok).copy()
        both = ok & ok_all
        edge = both & ~(np.roll(ok, 1, 0) & np.roll(ok, -1, 0) & np.roll(ok, 1, 1) & np.roll(ok, -1, 1))
        assert edge.sum() > 200
        err = np.abs(masked[both] - full[both])[..., :2]
        assert np.isfinite(masked).all() and np.all(masked[~ok] == 0)
        assert err.max() < 0.02, err.max()
    finally:
        mc.close()


def test_direction_round_trip_through_a_domemaster(gl_ctx, tmp_path):
    """A domemaster whose texels hold (d + 1) / 2 of their own direction: sampled by any view, each
    pixel gets (its direction + 1) / 2."""
    from toolkit.io import write_exr

    spec = "fisheye:fov=180"
    d_m, ok_m = perspective_map(spec, (256, 256))
    r = world_from_media("fisheye")
    media = np.where(ok_m[..., None], (d_m @ r.T + 1) / 2, 0).astype(np.float32)
    path = tmp_path / "dome.exr"
    write_exr(path, {"R": media[..., 0], "G": media[..., 1], "B": media[..., 2]})
    mc = MediaContent(path, model=spec)
    mc.start(gl_ctx)
    try:
        dirs, ok = _dirs_view((80, 60))
        dirs_w = dirs @ world_from_media("fisheye").T
        got = mc.sample(dirs_w, ok)
        inner = ok & (dirs_w[..., 2] > 0.2)  # away from the rim (where texels outside the circle are 0)
        err = np.abs(got[inner] - (dirs_w[inner] + 1) / 2)
        assert np.median(err) < 3e-3 and np.quantile(err, 0.99) < 0.02
    finally:
        mc.close()


def _write_video(path, n=30, fps=30, size=(64, 48)):
    import av

    with av.open(str(path), "w") as c:
        st = c.add_stream("libx264" if "libx264" in av.codecs_available else "mpeg4", rate=fps)
        st.width, st.height, st.pix_fmt = size[0], size[1], "yuv420p"
        for i in range(n):
            img = np.full((size[1], size[0], 3), (i * 8) % 256, np.uint8)
            for p in st.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                c.mux(p)
        for p in st.encode():
            c.mux(p)


def test_video_timed_by_pts_never_blocks(tmp_path):
    path = tmp_path / "v.mp4"
    _write_video(path)
    v = VideoSource(path, planes=False)
    try:
        t_end = time.monotonic() + 10
        while v.decoded < 4 and time.monotonic() < t_end:
            time.sleep(0.01)
        f0 = v.frame_at(0.0).copy()
        f_mid = v.frame_at(2.5 / 30).copy()  # between frames 2 and 3: frame 2
        assert abs(int(f_mid.mean()) - 16) <= 3 and abs(int(f0.mean()) - 0) <= 3
        assert v.skipped == 1  # frame 1 was due too and never shown: dropped, counted
        # asking far ahead of the decoder returns at once with the last frame, counted late
        t0 = time.perf_counter()
        v.frame_at(1000.0)
        late_before = v.late
        v.frame_at(1000.0)
        assert time.perf_counter() - t0 < 0.05
        assert v.late >= late_before
    finally:
        v.close()


def test_yuv_planes_convert_like_the_decoders_rgb(tmp_path):
    """A yuv420p video's planes (kept as decoded) through yuv_to_rgb give swscale's rgb24 frame (its
    integer arithmetic and chroma upsampling aside); full range and BT.709 change the matrix."""
    import av

    from toolkit.runtime.media import yuv_to_rgb

    path = tmp_path / "v.mp4"
    size = (64, 48)
    y, x = np.mgrid[0:size[1], 0:size[0]]
    with av.open(str(path), "w") as c:
        st = c.add_stream("libx264" if "libx264" in av.codecs_available else "mpeg4", rate=30)
        st.width, st.height, st.pix_fmt = size[0], size[1], "yuv420p"
        img = np.stack([(x * 4) % 256, (y * 5) % 256, np.full_like(x, 90)], -1).astype(np.uint8)
        for p in st.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
            c.mux(p)
        for p in st.encode():
            c.mux(p)
    with av.open(str(path)) as c:
        fr = next(c.decode(video=0))
        rgb = fr.to_ndarray(format="rgb24").astype(np.float64) / 255
        planes = fr.to_ndarray(format="yuv420p")
    v = VideoSource(path, planes=True)
    try:
        assert v.planes and v.current.shape == (72, 64)
        yp, up, vp = v.split(planes)
        assert yp.shape == (48, 64) and up.shape == vp.shape == (24, 32) and up.flags.c_contiguous
        yuv = np.stack([yp, np.repeat(np.repeat(up, 2, 0), 2, 1), np.repeat(np.repeat(vp, 2, 0), 2, 1)], -1) / 255
        m, off = yuv_to_rgb(v.colorspace, v.color_range)
        got = yuv @ m.T + off
        err = np.abs(got - rgb)
        assert np.median(err) < 1.5 / 255 and np.quantile(err, 0.95) < 0.05, (np.median(err), np.quantile(err, 0.95))
    finally:
        v.close()
    # limited-range black and white, full range, BT.709 (Kr = 0.2126): the textbook values
    m, off = yuv_to_rgb(2, 0)
    np.testing.assert_allclose(m @ [16 / 255, 128 / 255, 128 / 255] + off, 0, atol=1e-12)
    np.testing.assert_allclose(m @ [235 / 255, 128 / 255, 128 / 255] + off, 1, atol=1e-12)
    m, off = yuv_to_rgb(1, 2)
    np.testing.assert_allclose(m @ [1.0, 128 / 255, 128 / 255] + off, 1, atol=1e-12)
    np.testing.assert_allclose((m @ [0.0, 128 / 255, 1.0] + off)[0], 1.5748 * 127 / 255, atol=1e-12)


def test_video_planes_on_the_gpu_match_the_rgb_upload(gl_ctx, tmp_path):
    """The shader's YUV conversion after filtering against the decoder's RGB frame uploaded as before."""
    path = tmp_path / "v.mp4"
    _write_video(path, n=8, size=(64, 48))
    out = []
    for planes in (True, False):
        mc = MediaContent(path, model="fisheye:fov=180")
        mc.start(gl_ctx, yuv_planes=planes)
        try:
            t_end = time.monotonic() + 10
            while mc.video.decoded < 2 and time.monotonic() < t_end:
                time.sleep(0.01)
            mc.update(0.0)
            dirs, ok = _dirs_view((48, 32))
            out.append(mc.sample(dirs @ world_from_media("fisheye").T, ok).copy())
            assert mc.stats()["upload"] == ("yuv420p planes" if planes else "rgb24")
        finally:
            mc.close()
    err = np.abs(out[0] - out[1])
    assert np.isfinite(out[0]).all() and np.median(err) < 3e-3 and err.max() < 0.03, (np.median(err), err.max())


def test_media_on_the_gpu_path_gives_the_numpy_path_frames(gl_ctx, small_venue, tmp_path):
    """render_gpu (directions from the world map on the GPU, compensation on the GPU, no raster) against
    render (numpy maps, numpy compensation) on the mirror dome: the same signal."""
    from toolkit.bake.cache import bake_venue
    from toolkit.io import write_exr
    from toolkit.runtime.frames import VenueRenderer
    from toolkit.runtime.outputs import signal_of

    venue, _ = small_venue("mirror-dome", size=(96, 54))
    bakes = bake_venue(venue, tmp_path / "bake")
    media = _smooth_media(64, 64)
    path = tmp_path / "dome.exr"
    write_exr(path, {"R": media[..., 0], "G": media[..., 1], "B": media[..., 2]})
    mc = MediaContent(path, model="fisheye:fov=180")
    mc.start(gl_ctx, venue)
    eye = np.asarray(venue.viewer.position, float) + [0.05, -0.03, 0.02]
    try:
        with VenueRenderer(gl_ctx, venue, bakes, dither=False) as vr:
            gpu = [(n, signal_of(f).copy()) for n, f in mc.render_gpu(vr, eye, 0.0)]
            frames, maps = vr.render(__import__("toolkit.raster.scene", fromlist=["Scene"]).Scene(), eye)
            ref = mc.render(maps, None, 0.0)
            assert [n for n, _ in gpu] == [n for n, _ in ref] == [p.name for p in venue.projectors]
            # the merged pass (media + compensation in one) = the colour texture through comp.run, to the byte
            for name, world, comp in vr.views():
                tex = mc.sample_world(world, eye, name)
                two = comp.run(tex, name, dither_frame=5).to_numpy()
                one = mc.render_projector(world, eye, comp, name, dither_frame=5).to_numpy()
                for k in ("linear", "coverage", "codes"):
                    np.testing.assert_array_equal(one[k], two[k])
                # the viewer holds still: the second frame writes the kept (s, t) and footprint, the
                # third reads them; both the same bytes as the one-pass frame
                kept = [mc.render_projector(world, eye, comp, name, dither_frame=5).to_numpy() for _ in range(2)]
                assert mc._per[name].get("st_at") is not None
                for frame in kept:
                    for k in ("linear", "coverage", "codes"):
                        np.testing.assert_array_equal(frame[k], one[k])
                # it moves: the one-pass path again, for the new eye
                moved = mc.render_projector(world, eye + [0.02, 0.0, 0.0], comp, name, dither_frame=5).to_numpy()
                twin = comp.run(mc.sample_world(world, eye + [0.02, 0.0, 0.0], name), name, dither_frame=5).to_numpy()
                assert not np.array_equal(moved["codes"], one["codes"])
                for k in ("linear", "coverage", "codes"):
                    np.testing.assert_array_equal(moved[k], twin[k])
            for (_, g), (_, r) in zip(gpu, ref):
                sig = g
                assert sig.shape == r.shape and np.isfinite(sig).all()
                d = np.abs(sig - r).max(-1)
                lit = r.max(-1) > 0
                assert lit.mean() > 0.2 and np.median(d[lit]) < 2e-3 and (d > 0.02).mean() < 0.01, (
                    np.median(d[lit]), (d > 0.02).mean())
    finally:
        mc.close()


@pytest.mark.parametrize("spec", ["fisheye:fov=180", "equirect"])
def test_a_still_viewers_kept_coordinates_give_the_one_pass_bytes(gl_ctx, small_venue, tmp_path, spec):
    """The kept (s, t) (and, for a 360 model, its kept footprint: textureGrad's) read back on a still
    viewer's later frames give the one-pass frame's bytes; a dome model keeps no footprint texture."""
    from toolkit.bake.cache import bake_venue
    from toolkit.io import write_exr
    from toolkit.runtime.frames import VenueRenderer

    venue, _ = small_venue("mirror-dome", size=(96, 54))
    bakes = bake_venue(venue, tmp_path / "bake")
    media = _smooth_media(64, 32 if spec == "equirect" else 64)
    path = tmp_path / "m.exr"
    write_exr(path, {"R": media[..., 0], "G": media[..., 1], "B": media[..., 2]})
    mc = MediaContent(path, model=spec)
    mc.start(gl_ctx, venue)
    eye = np.asarray(venue.viewer.position, float)
    try:
        with VenueRenderer(gl_ctx, venue, bakes, dither=False) as vr:
            for name, world, comp in vr.views():
                frames = [mc.render_projector(world, eye, comp, name, dither_frame=3).to_numpy() for _ in range(3)]
                per = mc._per[name]
                assert per.get("st_at") is not None
                assert (per.get("grad") is None) == mc.quad_footprint
                assert frames[0]["coverage"].mean() > 0.2
                for f in frames[1:]:
                    for k in ("linear", "coverage", "codes"):
                        np.testing.assert_array_equal(f[k], frames[0][k])
    finally:
        mc.close()


def test_mip_chain_matches_gl_mipmaps(gl_ctx, rng):
    """The video planes' mip levels (numpy): the count and sizes GL allocates; each level the 2^k block mean of
    level 0 within the rounding of its levels (closer than llvmpipe's glGenerateMipmap); 1-wide levels average
    along the other side."""
    from toolkit.runtime.media import mip_chain

    plane = rng.integers(0, 256, (48, 64), dtype=np.uint8)
    chain = mip_chain(plane)
    tex = gl_ctx.texture((64, 48), 1, plane.tobytes(), dtype="f1")
    tex.build_mipmaps()
    try:
        assert len(chain) == 7 and chain[-1].shape == (1, 1) and chain[5].shape == (1, 2)
        for k in (1, 2, 3):
            h, w = chain[k].shape
            exact = plane.astype(float).reshape(h, 1 << k, w, 1 << k).mean(axis=(1, 3))  # the 2^k block mean
            gl = np.frombuffer(tex.read(level=k), np.uint8).reshape(h, w)
            assert np.abs(chain[k] - exact).max() <= (0.5 if k == 1 else 1.0), k  # rounded once per level
            if k == 1:  # llvmpipe's own levels round up, and drift by about half a code a level further down
                assert np.abs(gl.astype(int) - chain[k]).max() <= 1
            assert (gl - exact).mean() > (chain[k] - exact).mean() - 0.1, k
        np.testing.assert_array_equal(mip_chain(np.array([[10, 20, 31]], np.uint8))[1], [[15]])
        assert [c.shape for c in mip_chain(np.zeros((5, 3), np.uint8))] == [(5, 3), (2, 1), (1, 1)]
    finally:
        tex.release()


def test_mip_chain_of_interleaved_channels_is_each_channels_chain(rng):
    from toolkit.runtime.media import mip_chain

    u, v = rng.integers(0, 256, (2, 24, 40), dtype=np.uint8)
    uv = mip_chain(np.stack([u, v], -1))
    for k, (cu, cv) in enumerate(zip(mip_chain(u), mip_chain(v))):
        np.testing.assert_array_equal(uv[k], np.stack([cu, cv], -1))


def _mip_chain_twin(plane):
    """The levels by their definition in numpy: the rounded 2 x 2 (or 2 x 1) box mean, odd edges dropped."""
    a = plane.astype(np.uint8)
    out = [a]
    while a.shape[0] > 1 or a.shape[1] > 1:
        h, w = a.shape[:2]
        b, n = a.astype(np.uint16), 1
        if h > 1:
            b, n = b[0:2 * (h // 2):2] + b[1:2 * (h // 2):2], n * 2
        if w > 1:
            b, n = b[:, 0:2 * (w // 2):2] + b[:, 1:2 * (w // 2):2], n * 2
        a = ((b + n // 2) // n).astype(np.uint8)
        out.append(a)
    return out


@pytest.mark.parametrize("shape", [(1080, 1920), (540, 960, 2), (135, 241), (1, 7), (9, 1), (5, 3, 2), (1, 1)])
def test_mip_chain_equals_its_numpy_definition_bit_for_bit(rng, shape):
    from toolkit.runtime.media import mip_chain

    plane = rng.integers(0, 256, shape, dtype=np.uint8)
    plane.flat[:64] = np.arange(64) % 2 * 255  # halves to round: 0 / 255 neighbours
    got, ref = mip_chain(plane), _mip_chain_twin(plane)
    assert len(got) == len(ref)
    for k, (g, r) in enumerate(zip(got, ref)):
        assert g.dtype == np.uint8 and g.shape == r.shape, k
        np.testing.assert_array_equal(g, r, err_msg=f"level {k}")
