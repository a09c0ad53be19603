"""The GPU triangle setup (shaders/raster/setup_*.comp) against the float64 numpy setup it replaces."""

import numpy as np
import pytest

import raster_helpers as rh
from toolkit.errors import InputError
from toolkit.raster import Material, Mesh, Scene, load_scene
from toolkit.raster.gl_raster import PRIM_NQ, Rasterizer, pack_primitives
from toolkit.raster.gpu_setup import GpuTriangleSetup
from toolkit.raster.primitives import _setup_mesh, build_primitives


def _gpu_records(ctx, scene, eye, cull_back=False, buffer_textures=None):
    F = scene.triangle_count
    g = GpuTriangleSetup(ctx, buffer_textures=buffer_textures)
    pb, bb = ctx.buffer(reserve=256 * F), ctx.buffer(reserve=16 * F)
    try:
        n, pbin, drawn, _, _ = g.run(scene, eye, pb, bb, cull_back=cull_back)
        rec = np.frombuffer(pb.read(), np.float32).reshape(F, PRIM_NQ, 4).copy()
    finally:
        g.release()
        pb.release()
        bb.release()
    return rec, pbin, drawn


def _cpu_records(mesh, scene, eye, cull_back=False):
    """The CPU's packed records of a one-mesh scene and the face index of each (its drawing order)."""
    prims = build_primitives(scene, eye, cull_back=cull_back, by_kind=True)
    _, kept, _, _ = _setup_mesh(mesh.vertices, mesh.faces, eye=eye, cull_back=cull_back, sort=True)
    return pack_primitives(prims), kept, prims


def _hard_mesh(rng, offset):
    """An open random mesh with mixed winding, plus the hard cases: a vertex at the eye, a collinear
    (degenerate) face, an edge-on face (the eye in its plane), a sliver, a face behind the eye."""
    V, F = rh.random_sphere(400, rng, radius=3.0, center=(0.4, -0.2, 0.3))
    F = F[: len(F) * 2 // 3].copy()  # open: borders
    flip = rng.random(len(F)) < 0.3
    F[flip] = F[flip][:, [0, 2, 1]]
    extra = np.array([[0.0, 0.0, 0.0], [1.0, 0.2, 0.1], [0.7, -0.4, 0.5],  # a vertex at the eye
                      [1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [3.0, 3.0, 3.0],  # collinear
                      [1.0, 0.0, 0.0], [2.0, 1.0, 0.0], [3.0, -1.0, 0.0],  # the eye in its plane (z = 0)
                      [2.0, 0.0, 0.5], [2.0, 1e-7, 0.5], [2.5, 1.0, -0.5],  # a sliver
                      [-1.0, 0.2, 0.1], [-1.2, -0.3, 0.2], [-0.9, 0.1, -0.4]])  # behind
    n = len(V)
    F = np.concatenate([F, n + np.arange(len(extra)).reshape(-1, 3)])
    V = np.concatenate([V, extra]) + offset
    return V, F


@pytest.mark.parametrize("buffer_textures", [False, None])
@pytest.mark.parametrize("cull_back", [False, True])
@pytest.mark.parametrize("offset", [0.0, 1e6])
def test_gpu_records_equal_the_cpu_records_bit_for_bit(gl_ctx, rng, cull_back, offset, buffer_textures):
    """Every drawn face's 16 rows equal pack_primitives(build_primitives(...)) exactly, the same faces
    are drawn, and far from the origin nothing is lost (the eye is subtracted in float64)."""
    V, F = _hard_mesh(rng, offset)
    eye = np.full(3, offset)
    cols = rng.random((len(V), 3))
    mesh = Mesh(V, F, colors=cols)
    sc = Scene(meshes=[mesh], materials=[Material(color=(0.9, 0.5, 0.7), shading="unlit")])
    grec, pbin, drawn = _gpu_records(gl_ctx, sc, eye, cull_back, buffer_textures)
    crec, kept, prims = _cpu_records(mesh, sc, eye, cull_back)
    assert 0 < len(kept) < len(F)  # some faces culled, some drawn
    assert set(np.flatnonzero(drawn)) == set(kept)
    np.testing.assert_array_equal(grec[kept], crec)
    assert np.isfinite(grec[kept]).all() and np.isfinite(pbin).all()
    # the soft (ramped-edge) bits are not trivial: internal edges, borders and folds all occur
    soft = crec[:, 5, 0].astype(int) & 63
    assert (soft & 7 == 7).any() and (soft & 7 < 7).any()
    # the binning angle: at least the cap's float64 angle, at most 1e-5 rad more
    b = np.arccos(np.clip(prims.cap[:, 3], -1.0, 1.0))
    gb = pbin[kept, 3].astype(np.float64)
    assert np.all(gb >= b) and np.all(gb <= b + 1e-5)
    np.testing.assert_array_equal(pbin[kept, :3], crec[:, 0, :3])


def test_gpu_attributes_of_phong_meshes_and_several_meshes(gl_ctx, rng):
    """Normals, uvs and tangents (bump) are swapped with B and C where a face is flipped; a face normal
    follows the drawn winding; several meshes share the buffers (vertex and adjacency offsets)."""
    V1, F1 = rh.icosphere(2, radius=4.0)
    V2, F2 = rh.random_sphere(200, rng, radius=2.0, center=(0.5, 0.2, -0.1))
    uv1 = rng.random((len(V1), 2))
    tex = rng.random((8, 8, 3))
    bump = rng.random((8, 8))
    mats = [Material(), Material(shading="phong", texture=tex, bump=bump, color=(0.8, 0.9, 1.0)),
            Material(shading="phong", color=(0.3, 0.6, 0.9))]
    meshes = [Mesh(V1, F1, normals=V1 / np.linalg.norm(V1, axis=1, keepdims=True), uvs=uv1, material=1),
              Mesh(V2, F2, colors=rng.random((len(V2), 3)), material=2)]  # no normals: face normals
    eye = np.array([0.1, -0.3, 0.2])
    sc = Scene(meshes=meshes, materials=mats)
    grec, _, drawn = _gpu_records(gl_ctx, sc, eye)
    flipped_any = False
    for i, m in enumerate(meshes):
        one = Scene(meshes=[m], materials=mats)
        crec, kept, _ = _cpu_records(m, one, eye)
        base = 0 if i == 0 else len(F1)
        np.testing.assert_array_equal(grec[base + kept], crec)
        _, _, _, fl = _setup_mesh(m.vertices, m.faces, eye=eye, cull_back=False, sort=False)
        flipped_any |= bool(fl.any() and (~fl).any())
    assert flipped_any and drawn.sum() == len(F1) + len(F2)


def test_gpu_setup_frames_equal_cpu_setup_frames(gl_ctx):
    """The demo scene (unlit and Phong meshes on the GPU, flat and Gouraud ones, lines and particles
    on the CPU): the same coverage and depth (up to the order of a float32 sum of masks); colours
    differ only where two fragments tie in depth."""
    demo = load_scene("builtin:demo")
    d, v = rh.MapMaker(rh.fisheye_dirs, (96, 72), fov_deg=200.0).map()
    eye = np.array([0.0, 0.0, 1.2])
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        for step in ("bstep", "pstep", "gpstep"):
            c = r.render(demo, eye, step, "depth", setup="cpu")
            g = r.render(demo, eye, step, "depth")
            assert g.prims is None and c.prims is not None and g.primitives == len(c.prims)
            np.testing.assert_allclose(g.coverage, c.coverage, rtol=0, atol=1e-6)
            np.testing.assert_allclose(g.depth, c.depth, rtol=1e-6, atol=0)
            assert (np.abs(g.color - c.color).max(axis=-1) > 1e-6).sum() <= 0.001 * v.sum()
        with pytest.raises(InputError, match="setup 'gpu' with hsr 'front-to-back'"):
            r.render(demo, eye, "pstep", "front-to-back", setup="gpu")
        with pytest.raises(InputError, match="setup 'fast'"):
            r.render(demo, eye, "pstep", "depth", setup="fast")


def test_gpu_static_buffers_follow_the_meshes(gl_ctx, rng):
    """The per-mesh buffers uploaded once are refreshed when a mesh's colours change in place or its
    vertices move (new topology key), and the frame follows."""
    V, F = rh.icosphere(2, radius=4.0)
    cols = np.full((len(V), 3), 0.25)
    mesh = Mesh(V, F, colors=cols)
    sc = Scene(meshes=[mesh], materials=[Material()])
    d, v = rh.MapMaker(rh.fisheye_dirs, (64, 48), fov_deg=180.0).map()
    eye = np.zeros(3)
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        a = r.render(sc, eye, "pstep", "depth")
        cols[:] = 0.75  # in place: the same array object
        b = r.render(sc, eye, "pstep", "depth")
        mesh.vertices = V * 0.5  # a smaller sphere: nearer
        c = r.render(sc, eye, "pstep", "depth")
    inside = v & (a.coverage == 1)
    assert inside.sum() > 0.5 * v.sum()
    np.testing.assert_allclose(a.color[inside], 0.25, atol=1e-6)
    np.testing.assert_allclose(b.color[inside], 0.75, atol=1e-6)
    assert np.all(c.depth[inside] < 0.55 * b.depth[inside])


def test_gpu_static_buffers_follow_new_arrays_of_the_same_geometry(gl_ctx):
    """Another scene of the same geometry with new colour arrays (the live runtime switching content):
    its colours, not the last scene's (the uploaded rows were kept while the old arrays were unchanged)."""
    V, F = rh.icosphere(2, radius=4.0)
    d, v = rh.MapMaker(rh.fisheye_dirs, (48, 36), fov_deg=180.0).map()
    mat = [Material(shading="unlit")]
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        for c in ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]):
            g = r.render(Scene(meshes=[Mesh(V.copy(), F.copy(), colors=np.tile(c, (len(V), 1)))], materials=mat),
                         np.zeros(3), "gpstep", "depth")
            inside = v & (g.coverage == 1)
            assert inside.sum() > 0.5 * v.sum()
            assert np.abs(g.color[inside] - c).max() <= 1e-6


def test_moved_copies_keep_the_source_topology_and_follow_the_motion(gl_ctx):
    """Scene.at's moved copies share their source's edge topology (computed once, not per frame) and cull
    as the moved vertices say; a Phong mesh lit by its face normals (rows made from world positions)
    follows its rotation in the GPU setup, frame after frame, as the float64 reference does."""
    from toolkit.raster import Light, rasterize_reference
    from toolkit.raster.topology import auto_cull, mesh_auto_cull, mesh_topology

    V, F = rh.icosphere(1, radius=0.8, center=(0.0, 0.0, 0.0))
    kf = [{"t": 0.0, "translate": [2.5, 0.0, 0.0]},
          {"t": 1.0, "translate": [0.0, 2.5, 0.5], "rotate_deg": [40.0, 0.0, 90.0], "scale": 1.5}]
    sc = Scene(meshes=[Mesh(V, F, keyframes=kf)], materials=[Material(shading="phong", color=(0.8, 0.6, 0.4))],
               lights=[Light(kind="point", position=(0.0, 0.0, 3.0))])
    d, v = rh.MapMaker(rh.equirect_dirs, (64, 32)).map()
    topo = mesh_topology(sc.meshes[0])
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        for t in (0.0, 0.4, 1.0):
            m = sc.at(t).meshes[0]
            assert m.rigid is not None and mesh_topology(m) is topo
            for eye in (np.zeros(3), m.vertices.mean(axis=0)):  # outside it, inside it
                want = auto_cull(m.faces, m.vertices, eye)
                got = mesh_auto_cull(m, eye)
                assert (got is want) if isinstance(want, bool) else np.array_equal(got, want)
            g = r.render(sc.at(t), np.zeros(3), "gpstep", "depth")
            ref = rasterize_reference(sc.at(t), d, v, np.zeros(3), step="gpstep")
            both = (g.coverage > 0.99) & (ref.coverage > 0.99)
            assert both.sum() > 20
            np.testing.assert_allclose(g.color[both], ref.color[both], atol=2e-3)


@pytest.mark.parametrize("step", ["bstep", "pstep", "gpstep"])
def test_buffer_texture_reads_give_the_same_frames(gl_ctx, step):
    """Binning and raster passes reading through buffer textures (toolkit/gl/buffer_texture.py) or
    the SSBOs: bit-identical frames (the same data, only the load path differs)."""
    from toolkit.gl import buffer_texture

    if not buffer_texture.available(gl_ctx):
        pytest.skip("no GL 4.5 buffer textures in this context")
    demo = load_scene("builtin:demo")
    d, v = rh.MapMaker(rh.fisheye_dirs, (96, 72), fov_deg=200.0).map()
    eye = np.array([0.0, 0.0, 1.2])
    frames = []
    for bt in (False, True):
        with Rasterizer(gl_ctx, d, v, tile=8, buffer_textures=bt) as r:
            frames.append(r.render(demo, eye, step, "depth"))
    a, b = frames
    assert a.coverage.max() > 0.5
    for name in ("color", "coverage", "depth", "prim_id", "bary"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_buffers_past_the_texture_buffer_limit_fall_back_to_ssbos(gl_ctx, monkeypatch):
    """A frame whose buffers do not fit in a buffer texture (GL_MAX_TEXTURE_BUFFER_SIZE texels, pretended
    small here) reads the SSBOs instead: the same frame, not texels read as 0."""
    from toolkit.gl import buffer_texture

    if not buffer_texture.available(gl_ctx):
        pytest.skip("no GL 4.5 buffer textures in this context")
    demo = load_scene("builtin:demo")
    d, v = rh.MapMaker(rh.fisheye_dirs, (96, 72), fov_deg=200.0).map()
    eye = np.array([0.0, 0.0, 1.2])
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        want = r.render(demo, eye, "gpstep", "depth")
        assert not any(dict(k[1]).get("TEXFETCH") == 0 for k in r.programs_used if k[0] == "raster/raster.comp")
        fitted = []
        monkeypatch.setattr(buffer_texture, "fits", lambda ctx, buf, fmt: fitted.append(buf.size <= 4096) or fitted[-1])
        got = r.render(demo, eye, "gpstep", "depth")
        ssbo = [k for k in r.programs_used if k[0] in ("raster/raster.comp", "raster/bin_refine.comp")
                and dict(k[1]).get("TEXFETCH") == 0]
    assert False in fitted and ssbo  # a buffer did not fit: the SSBO programs ran
    for name in ("color", "coverage", "depth", "prim_id"):
        np.testing.assert_array_equal(getattr(want, name), getattr(got, name), err_msg=name)


def test_textures_are_uploaded_once_and_follow_new_arrays(gl_ctx, monkeypatch):
    """A material's texture goes to the GPU once while the material shows the same array (it is stored
    read-only: a write in place raises), again when a new array is assigned, and a writeable array
    assigned after the material was made is compared by content (a change in place is seen)."""
    from toolkit.gl.buffers import BufferPool

    V, F = rh.icosphere(2, radius=4.0)
    uv = np.stack([np.arctan2(V[:, 1], V[:, 0]) / (2 * np.pi) + 0.5, (V[:, 2] + 4.0) / 8.0], 1)
    mat = Material(shading="unlit", texture=np.full((8, 8, 3), 0.25))
    sc = Scene(meshes=[Mesh(V, F, uvs=uv)], materials=[mat])
    d, v = rh.MapMaker(rh.fisheye_dirs, (48, 36), fov_deg=180.0).map()
    writes = []
    put = BufferPool.put
    monkeypatch.setattr(BufferPool, "put", lambda self, name, data: (writes.append(name), put(self, name, data))[1])
    with pytest.raises(ValueError, match="read-only"):
        mat.texture[0, 0, 0] = 1.0
    import pickle

    assert not pickle.loads(pickle.dumps(mat)).texture.flags.writeable  # a farm worker's copy too
    with Rasterizer(gl_ctx, d, v, tile=8) as r:
        def frame():
            g = r.render(sc, np.zeros(3), "gpstep", "depth")
            inside = v & (g.coverage == 1)
            assert inside.sum() > 0.5 * v.sum()
            return float(np.median(g.color[inside]))
        assert abs(frame() - 0.25) < 1e-6 and abs(frame() - 0.25) < 1e-6
        assert writes.count("tex") == 1
        mat.texture = np.full((8, 8, 3), 0.5)  # a new, writeable array
        assert abs(frame() - 0.5) < 1e-6 and writes.count("tex") == 2
        mat.texture[:] = 0.75  # changed in place
        assert abs(frame() - 0.75) < 1e-6 and writes.count("tex") == 3
        assert abs(frame() - 0.75) < 1e-6 and writes.count("tex") == 3
