"""2D fulldome and 360 media in the live loop: a picture or a video in a perspective model, sampled
through each projector's viewer map on the GPU.

Every projector pixel has a viewing direction ``d`` (world frame) in its viewer map; the media
frame is ``media_from_world @ d``, the model (``fisheye:fov=180`` for a domemaster, ``equirect`` for
360 video, any spec of :func:`toolkit.projection.parse_model`) projects it to picture coordinates,
and the picture is sampled there with a trilinear mipmap filter whose footprint is the
difference of the neighbouring pixels' coordinates (``shaders/runtime/media_sample.frag``: one
fragment pass projects each pixel and samples with its 2x2 quad's differences: the quad's own
level of detail for the dome models, a pixel's own for the 360 models, whose pictures wrap or have seams).
8-bit media are taken as sRGB and decoded to linear light after filtering; the result then goes
through the projector's compensation like rendered content.

Two ways in: :meth:`MediaContent.render_gpu` (the live loop with a GPU-path ``VenueRenderer``): the
directions are formed on the GPU from each projector's baked world-position map and the eye, the
sampled colour stays in a texture that the projector's :class:`toolkit.runtime.gpu_frames.CompensationPass`
reads, and the frames stay on the GPU (no raster pass runs: the content is the media); and
:meth:`MediaContent.render` / :meth:`MediaContent.sample` with numpy maps (directions uploaded,
colour read back, numpy compensation): the reference, and what a renderer without the GPU path gets.

Orientation (``--media-orientation yaw,pitch,roll`` degrees): the media frame's default is the
model's natural one: dome models look at the zenith (world +Z) with the picture's top towards the
front (world +Y), so the picture's right is world -X as for a camera pointing up; 360 models
(equirect, panorama, cubemap, vr) look at the front (+Y) with the picture's down at world -Z.
Then ``world_from_media = Rz(yaw) @ Rx(pitch) @ default @ Rz(roll)``: pitch tilts the zenith
towards -Y (the venue's dome ``tilt_deg`` convention).

Video: decoded by PyAV (its own codec threads) in a background thread into a queue of a few frames
stamped with their presentation times; each output frame shows the newest decoded frame due by then.
A ``yuv420p`` video (what H.264/HEVC domemasters are) stays YUV: its planes are uploaded as they
come from the decoder (no RGB conversion on the CPU; U and V interleaved into one RG texture), with their mipmap levels made by
OpenCV (:func:`mip_chain`), and converted after filtering, in the shader (BT.709 when the stream says so,
else BT.601 as swscale assumes; limited or full range as tagged). When the frame that is due has
not been decoded yet, the previous one is shown again and counted as ``late``; the render loop
never waits. A decoded frame that an output frame never shows (the loop fell behind by more than a
video frame: the newer one due is shown instead) is dropped and counted as ``skipped``. The video loops.
"""

from __future__ import annotations

import collections
import math
import threading
from pathlib import Path

import numpy as np

from toolkit.errors import InputError
from toolkit.gl.sync import finish as gl_finish

VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv", ".webm", ".avi")
SPHERE_360 = ("equirect", "panorama", "cubemap", "vr")
QUEUE_FRAMES = 4


def _rot_x(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def world_from_media(model_name: str, orientation_deg=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(3, 3) float64 rotation from the media's (OpenCV-like) frame to the world (see the module doc)."""
    if model_name in SPHERE_360:
        base = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # x=+X, y=-Z, z=+Y
    else:
        base = np.array([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])  # x=-X, y=-Y, z=+Z
    yaw, pitch, roll = (float(a) for a in orientation_deg)
    return _rot_z(yaw) @ _rot_x(pitch) @ base @ _rot_z(roll)


def sample_media_reference(media: np.ndarray, model, media_from_world: np.ndarray, dirs: np.ndarray,
                           valid: np.ndarray, wrap_s: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """float64 numpy twin of the shader at mip level 0: bilinear samples ``(H, W, 3)`` and validity
    (columns wrap around when ``wrap_s``, as the 360 models' textures repeat in s)."""
    h, w = media.shape[:2]
    d = dirs.reshape(-1, 3) @ media_from_world.T
    st, ok = model.project(np.where(valid.reshape(-1, 1), d, [0.0, 0.0, 1.0]), (w, h))
    ok &= valid.reshape(-1)
    x = st[:, 0] * w - 0.5
    y = st[:, 1] * h - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    img = media.astype(np.float64)

    def px(yy, xx):
        return img[np.clip(yy, 0, h - 1), (xx % w) if wrap_s else np.clip(xx, 0, w - 1)]

    col = ((px(y0, x0) * (1 - fx) + px(y0, x0 + 1) * fx) * (1 - fy)
           + (px(y0 + 1, x0) * (1 - fx) + px(y0 + 1, x0 + 1) * fx) * fy)
    col[~ok] = 0.0
    return col.reshape(dirs.shape[:2] + (3,)), ok.reshape(valid.shape)


def yuv_to_rgb(colorspace: int, color_range: int) -> tuple[np.ndarray, np.ndarray]:
    """``(matrix (3, 3), offset (3,))`` with ``rgb = matrix @ yuv + offset`` for 8-bit YUV planes read as
    [0, 1] (``code / 255``): BT.709 where ``colorspace`` is 1 (AVCOL_SPC_BT709), else BT.601 (what
    swscale assumes for an untagged stream); full range where ``color_range`` is 2 (JPEG), else limited
    (luma 16..235, chroma 16..240)."""
    kr, kb = (0.2126, 0.0722) if colorspace == 1 else (0.299, 0.114)
    kg = 1.0 - kr - kb
    if color_range == 2:
        ys, cs, y0 = 1.0, 1.0, 0.0
    else:
        ys, cs, y0 = 255.0 / 219.0, 255.0 / 224.0, 16.0 / 255.0
    # R = Y' + 2(1 - kr) Cr; B = Y' + 2(1 - kb) Cb; G = (Y' - kr R - kb B) / kg
    m = np.array([[ys, 0.0, 2 * (1 - kr) * cs],
                  [ys, -2 * (1 - kb) * kb / kg * cs, -2 * (1 - kr) * kr / kg * cs],
                  [ys, 2 * (1 - kb) * cs, 0.0]])
    return m, -m @ np.array([y0, 128.0 / 255.0, 128.0 / 255.0])


def mip_chain(plane: np.ndarray) -> list[np.ndarray]:
    """The mipmap levels of one 8-bit plane ``(H, W) uint8`` (or ``(H, W, C)``: each channel), level 0
    first, down to 1 x 1 (the count GL expects): each level the rounded 2 x 2 box mean of the one above
    (a 2 x 1 mean once one side is 1; an odd side's last row / column is dropped, as the level sizes
    ``floor(n / 2)`` do). Made and uploaded on the render loop, this costs it about a third of
    llvmpipe's ``glGenerateMipmap`` (whose blits sample every level). Each level is one OpenCV
    ``INTER_AREA`` resize of one channel (an exact 2:1 decimation there is the rounded box mean, equal
    to the numpy twin in the tests bit for bit): 1.2 ms for a 1920x1080 frame's planes against 4-12 ms
    for the ~100 numpy calls it replaced. Not in the decoder's thread: that thread gets the GIL only
    between the render loop's GL calls (moderngl keeps it)."""
    import cv2

    a = np.ascontiguousarray(plane, dtype=np.uint8)
    if a.ndim == 3:  # each channel on its own (OpenCV rounds interleaved channels otherwise)
        chains = [mip_chain(a[..., c]) for c in range(a.shape[2])]
        return [a] + [np.stack(levels, axis=-1) for levels in list(zip(*chains))[1:]]
    out = [a]
    while a.shape[0] > 1 or a.shape[1] > 1:
        h, w = a.shape
        nh, nw = max(h // 2, 1), max(w // 2, 1)
        src = np.ascontiguousarray(a[:2 * nh if h > 1 else 1, :2 * nw if w > 1 else 1])
        a = cv2.resize(src, (nw, nh), interpolation=cv2.INTER_AREA).reshape(nh, nw)
        out.append(a)
    return out


class VideoSource:
    """A video decoded in a background thread (PyAV); :meth:`frame_at` never waits.

    ``planes``: a ``yuv420p`` stream of even size is kept as YUV: ``frame_at`` gives ``(3 H / 2, W)
    uint8`` as PyAV's ``to_ndarray(format="yuv420p")`` (:meth:`split` gives the planes); otherwise
    frames are ``(H, W, 3) uint8`` RGB."""

    def __init__(self, path, *, planes: bool = True):
        import av

        self.path = str(path)
        try:
            with av.open(self.path) as c:
                st = c.streams.video[0]
                cc = st.codec_context
                self.width, self.height = cc.width, cc.height
                self.rate = float(st.average_rate or 30)
                self.duration_s = float(c.duration / 1e6) if c.duration else None
                fmt = cc.pix_fmt
                self.colorspace, self.color_range = int(cc.colorspace or 2), int(cc.color_range or 0)
        except (av.error.FFmpegError, IndexError) as exc:
            raise InputError(f"{path}: not a readable video ({exc})") from None
        self.planes = bool(planes) and fmt == "yuv420p" and self.width % 2 == 0 and self.height % 2 == 0
        self._q: collections.deque = collections.deque()
        self._cv = threading.Condition()
        self._stop = threading.Event()
        if self.planes:
            self.current = np.empty((self.height * 3 // 2, self.width), np.uint8)
            self.current[:self.height] = 0 if self.color_range == 2 else 16  # black
            self.current[self.height:] = 128
        else:
            self.current = np.zeros((self.height, self.width, 3), np.uint8)
        self.current_pts = -math.inf
        self.shown = 0
        self.late = 0
        self.skipped = 0
        self.decoded = 0
        self.error: str | None = None
        self._thread = threading.Thread(target=self._run, name="vstk-video", daemon=True)
        self._thread.start()

    def split(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The Y, U and V planes (views, contiguous) of a ``(3 H / 2, W) uint8`` frame as PyAV's
        ``to_ndarray(format="yuv420p")`` gives it (Y, then U and V, each ``(H / 2, W / 2)`` row by row)."""
        h, w = self.height, self.width
        q = h // 4
        return frame[:h], frame[h:h + q].reshape(h // 2, w // 2), frame[h + q:h + 2 * q].reshape(h // 2, w // 2)

    def _run(self) -> None:
        import av

        offset = 0.0
        try:
            while not self._stop.is_set():
                last = 0.0
                with av.open(self.path) as c:
                    st = c.streams.video[0]
                    st.thread_type = "AUTO"  # frame and slice threads in the codec
                    for fr in c.decode(st):
                        if self._stop.is_set():
                            return
                        pts = offset + (float(fr.time) if fr.time is not None else last + 1.0 / self.rate)
                        last = pts - offset
                        # one call a frame here: this thread gets the GIL only between the render
                        # loop's GL calls (moderngl keeps it), so per-frame numpy work would starve it
                        img = fr.to_ndarray(format="yuv420p" if self.planes else "rgb24")
                        with self._cv:
                            while len(self._q) >= QUEUE_FRAMES and not self._stop.is_set():
                                self._cv.wait(0.05)
                            self._q.append((pts, img))
                            self.decoded += 1
                offset += max(last + 1.0 / self.rate, self.duration_s or 0.0)
        except Exception as exc:  # noqa: BLE001 - reported in the stats; the last frame stays up
            self.error = f"{type(exc).__name__}: {exc}"

    def frame_at(self, t_s: float) -> np.ndarray:
        """The newest frame due at ``t_s`` (the previous one again, counted late, if it is not decoded yet;
        older frames due by then are dropped, never shown, and counted in ``skipped``)."""
        with self._cv:
            newest = None
            while self._q and self._q[0][0] <= t_s + 1e-6:
                if newest is not None:
                    self.skipped += 1  # superseded before any output frame showed it
                newest = self._q.popleft()
            next_pts = self._q[0][0] if self._q else None
            self._cv.notify()
        if newest is not None:
            self.current_pts, self.current = newest
        if next_pts is None and self.current_pts + 1.0 / self.rate <= t_s - 1e-6 and self.decoded:
            self.late += 1  # a frame is due and the decoder has not delivered it
        self.shown += 1
        return self.current

    def close(self) -> None:
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        self._thread.join(5)


class MediaContent:
    """A picture or a video shown through the viewer maps (see the module doc)."""

    kind = "media"

    def __init__(self, path, *, model: str = "fisheye:fov=180", orientation_deg=(0.0, 0.0, 0.0)):
        from toolkit.projection import parse_model

        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(f"--content {path}: no such picture or video")
        self.model_spec = model
        self.model = parse_model(model)
        name = model.split(":", 1)[0]
        self.media_from_world = world_from_media(name, orientation_deg).T
        self.wrap_s = 1 if name in ("equirect", "panorama") else 0
        # the quad's implicit footprint where the picture has no seam inside (media_sample.frag)
        self.quad_footprint = name not in SPHERE_360
        self.video = None
        self.picture = None
        self.tex = None
        self._planes: list = []
        self._ctx = None
        self._per: dict = {}
        self._uploaded = None

    def start(self, ctx, venue=None, *, yuv_planes: bool = True) -> None:
        """Open the media and the GPU objects (called once, with the render context current).

        ``yuv_planes``: keep a yuv420p video in YUV up to the shader (default); False converts every
        frame to RGB on the CPU (the reference for the planes' parity test)."""
        import moderngl

        from toolkit.projection.gl import _specialized_defines, gl_params

        self._ctx = ctx
        self._gamma = {p.name: float(p.brightness.gamma) for p in venue.projectors} if venue is not None else {}
        defines = {"QUAD_FOOTPRINT": 1} if self.quad_footprint else {}
        if self.path.suffix.lower() in VIDEO_SUFFIXES:
            self.video = VideoSource(self.path, planes=yuv_planes)
            size, srgb = (self.video.width, self.video.height), 1
            if self.video.planes:
                w, h = size
                # Y, and U / V interleaved in one RG texture: two trilinear lookups a pixel, two mip chains
                self._planes = [ctx.texture((w, h), 1, dtype="f1"), ctx.texture((w // 2, h // 2), 2, dtype="f1")]
                for t in self._planes:
                    t.build_mipmaps()  # allocates every level once; frames then write them
                defines["YUV_PLANES"] = 1
            else:
                self.tex = ctx.texture(size, 3, dtype="f1")
        else:
            from toolkit.io import read_image

            img = read_image(self.path)[..., :3]
            srgb = 0 if self.path.suffix.lower() == ".exr" else 1
            self.picture = np.ascontiguousarray(img, dtype=np.float32)
            size = (img.shape[1], img.shape[0])
            self.tex = ctx.texture(size, 3, self.picture.tobytes(), dtype="f4")
            self.tex.build_mipmaps()
        self.size = size
        for t in self._textures():
            t.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            t.repeat_x = bool(self.wrap_s)
            t.repeat_y = False
            # trilinear, no anisotropic filter: llvmpipe's anisotropic path returned far-off texels in
            # magnification (tests/runtime/test_media.py caught it), and trilinear is what every driver does alike
            t.anisotropy = 1.0
        model_id, params = gl_params(self.model, size, op="project")
        spec = _specialized_defines(model_id, params)
        self._program_defines = {**spec, **defines}
        self._srgb = srgb
        self._comp_progs: dict = {}
        self.prog_dirs = self._program({})
        self.prog_world = self._program({"WORLD_INPUT": 1})

    def _program(self, extra: dict):
        from toolkit.gl.shaders import shader_source

        prog = self._ctx.program(vertex_shader=shader_source("maps/viewer_spans.vert"),
                                 fragment_shader=shader_source("runtime/media_sample.frag",
                                                               {**self._program_defines, **extra}))
        if "u_media_from_world" in prog:  # not in an ST_INPUT program
            prog["u_media_from_world"].write(self.media_from_world.T.astype(np.float32).tobytes())
        for key, value in (("u_wrap_s", self.wrap_s), ("u_srgb", self._srgb)):
            if key in prog:  # a uniform the compiler found unused is absent
                prog[key].value = value
        if self.video is not None and self.video.planes and "u_yuv_matrix" in prog:  # not in an ST_OUTPUT one
            mat, off = yuv_to_rgb(self.video.colorspace, self.video.color_range)
            prog["u_yuv_matrix"].write(mat.T.astype(np.float32).tobytes())  # column-major
            prog["u_yuv_offset"].value = tuple(float(x) for x in off)
        return prog

    def _textures(self) -> list:
        return [self.tex] if self.tex is not None else list(self._planes)

    def _gpu(self, name: str, shape, world=None):
        """A projector's GPU objects: the colour texture and its framebuffer, the pixel spans (the world
        map's lit tiles, else the whole picture) with their vertex array, the inputs."""
        import moderngl

        from toolkit.runtime.gpu_frames import PixelSpans

        per = self._per.get(name)
        if per is None or per["shape"] != shape or per["world_of"] is not world:
            if per is not None:
                self._release_per(per)
            h, w = shape
            ctx = self._ctx
            res = ctx.texture((w, h), 4, dtype="f4")
            res.filter = (moderngl.NEAREST, moderngl.NEAREST)
            fbo = ctx.framebuffer([res])
            fbo.clear(0.0, 0.0, 0.0, 0.0)  # outside the spans: 0, never drawn
            spans = PixelSpans(ctx, (w, h), None if world is None else world.valid)
            per = self._per[name] = {"shape": shape, "res": res, "fbo": fbo, "spans": spans, "world_of": world,
                                     "vao": spans.vertex_array(self.prog_dirs if world is None else self.prog_world),
                                     "out": None, "buf": None, "dirs": None, "world": None}
            if world is not None:  # the packed map: uploaded once a projector
                per["world"] = ctx.texture((w, h), 4, np.ascontiguousarray(world.packed, np.uint32).tobytes(),
                                           dtype="u4")
                per["world"].filter = (moderngl.NEAREST, moderngl.NEAREST)
        return per

    def _bind_media(self) -> None:
        """The picture at unit 3, or a video's planes at units 3 and 4 (as media_sample.frag reads them)."""
        if self.tex is not None:
            self.tex.use(3)
        else:
            for k, t in enumerate(self._planes):
                t.use(3 + k)

    def _draw(self, per) -> None:
        self._bind_media()
        per["spans"].draw(per["vao"], per["fbo"])

    def sample(self, dirs: np.ndarray, valid: np.ndarray, name: str = "_") -> np.ndarray:
        """Media colour ``(H, W, 3)`` float32 (linear light) along ``dirs (H, W, 3)`` where ``valid``
        (numpy in, numpy out: the directions are uploaded, the colour read back)."""
        import moderngl

        per = self._gpu(name, valid.shape)
        h, w = valid.shape
        if per["dirs"] is None:
            per["buf"], per["out"] = np.zeros((h, w, 4), np.float32), np.zeros((h, w, 4), np.float32)
            per["dirs"] = self._ctx.texture((w, h), 4, dtype="f4")
            per["dirs"].filter = (moderngl.NEAREST, moderngl.NEAREST)
        buf = per["buf"]
        buf[..., :3] = dirs
        buf[..., 3] = valid
        per["dirs"].write(buf)
        per["dirs"].use(2)
        self._draw(per)
        per["res"].read_into(per["out"])
        return per["out"][..., :3]

    def sample_world(self, world, eye, name: str = "_"):
        """The media colour texture (RGBA32F: rgb linear light, a = validity; texel row 0 = picture row
        0) of a projector whose baked world-position map is ``world``
        (:class:`toolkit.raster.map_input.WorldMap`) for a viewer at ``eye (3,)`` world metres: the
        directions are formed on the GPU, only the map's lit tiles are drawn (no numpy map, nothing
        read back). Valid until the next call for ``name``."""
        per = self._gpu(name, world.shape, world)
        self._set_eye(self.prog_world, world, eye)
        per["world"].use(2)
        self._draw(per)
        return per["res"]

    @staticmethod
    def _set_eye(prog, world, eye) -> None:
        prog["u_eye"].value = tuple(float(x) for x in world.eye_rel(eye))
        prog["u_use_normal"].value = world.normals is not None

    def _compensating_program(self, comp, st_input: bool = False):
        """The world-input pass compiled with ``comp``'s compensation (COMPENSATE and comp.defines()),
        or with ``st_input`` the pass that reads the kept (s, t) and footprint instead (ST_INPUT)."""
        base = tuple(sorted(comp.defines().items()))
        if (base, st_input) not in self._comp_progs:
            # both variants (and the ST_OUTPUT pass) at once, on the first frame: a still viewer's
            # second frame must not stall the show on a shader compile
            for st in (False, True):
                extra = {"ST_INPUT": 1} if st else {"WORLD_INPUT": 1}
                self._comp_progs[(base, st)] = self._program({**extra, "COMPENSATE": 1, **comp.defines()})
            if getattr(self, "prog_st", None) is None:
                self.prog_st = self._program({"WORLD_INPUT": 1, "ST_OUTPUT": 1})
        return self._comp_progs[(base, st_input)]

    def _spans_vao(self, per, comp, prog):
        """``comp``'s spans (its validity) as a vertex array of ``prog``, kept per projector."""
        vaos = per.setdefault("comp_vaos", {})
        if per.get("comp_of") != id(comp):
            for vao in vaos.values():
                vao.release()
            vaos.clear()
            per["comp_of"] = id(comp)
        if id(prog) not in vaos:
            vaos[id(prog)] = comp.spans.vertex_array(prog)
        return vaos[id(prog)]

    def _st_pass(self, per, world, eye, comp) -> None:
        """Write the projector's (s, t, valid) and footprint for the viewer at ``eye`` (ST_OUTPUT) over
        ``comp``'s spans, the pixels its compensating pass draws."""
        import moderngl

        if per.get("st_fbo") is None:
            h, w = world.shape
            # the footprint texture only where the lookup takes it (not with the quad's own footprint)
            kept = ("st",) if self.quad_footprint else ("st", "grad")
            for k in kept:
                per[k] = self._ctx.texture((w, h), 4, dtype="f4")
                per[k].filter = (moderngl.NEAREST, moderngl.NEAREST)
            per["st_fbo"] = self._ctx.framebuffer([per[k] for k in kept])
        self._compensating_program(comp)  # compiles prog_st with it
        self._set_eye(self.prog_st, world, eye)
        per["world"].use(2)
        comp.spans.draw(self._spans_vao(per, comp, self.prog_st), per["st_fbo"])

    def render_projector(self, world, eye, comp, name: str = "_", dither_frame: int | None = None):
        """One projector's media frame for a viewer at ``eye``, compensated in the same fragment pass by
        ``comp`` (its :class:`toolkit.runtime.gpu_frames.CompensationPass`: gain, gamma, dither, slot):
        a :class:`~toolkit.runtime.gpu_frames.GPUFrame`. The same bytes as
        ``comp.run(self.sample_world(world, eye, name))`` (tested), without the colour texture between.

        When the viewer holds still (this frame's eye is the last frame's), the pixels' media coordinates
        and footprints are written once (:meth:`_st_pass`) and every later frame for that eye reads them
        instead of forming them again from the world map (the same bytes; a tracked, moving viewer
        keeps the one-pass path)."""
        per = self._gpu(name, world.shape, world)
        at = (id(comp), tuple(float(x) for x in world.eye_rel(eye)))
        still = per.get("st_at") == at
        if not still and per.get("last_at") == at:
            self._st_pass(per, world, eye, comp)
            per["st_at"] = at
            still = True
        per["last_at"] = at
        prog = self._compensating_program(comp, st_input=still)
        if still:
            per["st"].use(5)
            if per.get("grad") is not None:
                per["grad"].use(6)
        else:
            self._set_eye(prog, world, eye)
            per["world"].use(2)
        vao = self._spans_vao(per, comp, prog)
        self._bind_media()
        return comp.run_program(prog, vao, name, dither_frame=dither_frame)

    def update(self, t_s: float) -> None:
        if self.video is not None:
            frame = self.video.frame_at(t_s)
            if frame is not self._uploaded:
                if self.video.planes:  # every level, made on the CPU (cheaper than glGenerateMipmap here)
                    y, u, v = self.video.split(frame)
                    for tex, plane in zip(self._planes, (y, np.stack([u, v], axis=-1))):
                        for level, data in enumerate(mip_chain(plane)):
                            tex.write(data, level=level)
                else:
                    self.tex.write(frame)
                    self.tex.build_mipmaps()
                self._uploaded = frame

    def render_gpu(self, renderer, eye, t_s: float) -> list:
        """``[(projector name, GPUFrame)]``: the media through each projector of a GPU-path
        ``VenueRenderer`` (:meth:`~toolkit.runtime.frames.VenueRenderer.views`) for a viewer at ``eye``,
        compensated on the GPU by the projector's pass; nothing is read back."""
        self.update(t_s)
        frames = [(name, self.render_projector(world, eye, comp, name)) for name, world, comp in renderer.views()]
        # the frame's GPU work done on return, as VenueRenderer.render's (honest frame times); without
        # the GIL, so the decoder thread runs meanwhile
        gl_finish(self._ctx)
        return frames

    def render(self, maps, signals, t_s: float):
        """Replace the (empty) rendered frames by the media through each projector's numpy map, compensated
        in numpy (the reference path; the live loop uses :meth:`render_gpu` where it can)."""
        from toolkit.runtime.frames import compensate

        self.update(t_s)
        out = []
        for pm in maps.projectors:
            col = self.sample(pm.dirs, pm.valid, pm.name)
            _, sig = compensate(col, pm.valid, pm.brightness, pm.blend_weight, self._gamma.get(pm.name, 2.2))
            out.append((pm.name, sig))
        return out

    def stats(self) -> dict:
        s = {"path": str(self.path), "model": self.model_spec,
             "size": list(self.size) if hasattr(self, "size") else None}
        if self.video is not None:
            s.update({"video_fps": self.video.rate, "decoded": self.video.decoded, "shown": self.video.shown,
                      "late_repeats": self.video.late, "skipped": self.video.skipped,
                      "decoder_error": self.video.error,
                      "upload": "yuv420p planes" if self.video.planes else "rgb24"})
        return s

    @staticmethod
    def _release_per(per) -> None:
        for vao in per.get("comp_vaos", {}).values():
            vao.release()
        for k in ("vao", "fbo", "res", "dirs", "world", "spans", "st_fbo", "st", "grad"):
            if per.get(k) is not None:
                per[k].release()

    def close(self) -> None:
        if self.video is not None:
            self.video.close()
        for per in self._per.values():
            self._release_per(per)
        self._per.clear()
        for t in self._textures():
            t.release()
        self.tex, self._planes = None, []
        progs = [getattr(self, "prog_dirs", None), getattr(self, "prog_world", None), getattr(self, "prog_st", None)]
        for prog in progs + list(getattr(self, "_comp_progs", {}).values()):
            if prog is not None:
                prog.release()
        self.prog_dirs = self.prog_world = self.prog_st = None
        self._comp_progs = {}
