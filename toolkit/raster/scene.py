"""Content scenes for the rasterizer: meshes, line segments, particles, materials and lights.

World frame (+Z up, metres). A scene is plain numpy data; :func:`load_scene` reads one from a JSON
scene file (meshes through trimesh) or a single mesh file, and ``builtin:demo`` is the procedural
demo scene of :mod:`toolkit.raster.demo_scene`.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

import numpy as np

from toolkit.errors import InputError

SHADINGS = ("unlit", "flat", "gouraud", "phong")
REFLECTIONS = ("lambert", "phong", "blinn")
LIGHT_KINDS = ("point", "directional", "spot")


@dataclasses.dataclass
class Material:
    """Surface appearance. Colours are linear RGB in [0, 1] (per channel coefficients).

    ``shading``: ``unlit`` (base colour only, no normals are interpolated), ``flat`` (lit once per face),
    ``gouraud`` (lit per vertex, intensities interpolated), ``phong`` (normals interpolated, lit per pixel).
    ``reflection``: ``lambert``, ``phong`` (R.V) or ``blinn`` (N.H). ``texture``: (h, w, 3) float RGB in
    [0, 1] multiplying the base colour, sampled bilinearly with repeat at the interpolated uv.
    ``bump``: (h, w) height map in texture units; ``bump_scale`` scales it. Both are stored as read-only
    copies: assign a new array to change one.
    """

    color: tuple = (1.0, 1.0, 1.0)
    shading: str = "unlit"
    reflection: str = "blinn"
    ka: tuple = (1.0, 1.0, 1.0)
    kd: tuple = (1.0, 1.0, 1.0)
    ks: tuple = (0.0, 0.0, 0.0)
    shininess: float = 32.0
    texture: np.ndarray | None = None
    bump: np.ndarray | None = None
    bump_scale: float = 1.0

    def __post_init__(self):
        if self.shading not in SHADINGS:
            raise InputError(f"material shading {self.shading!r} (allowed: {', '.join(SHADINGS)})")
        self._freeze_textures(copy=True)

    def _freeze_textures(self, copy: bool) -> None:
        # read-only textures: the rasterizer uploads a texture once and keeps it while the material
        # shows the same array (toolkit.raster.dispatch.TextureCache); assign a new one to change it.
        # ``copy``: always copy (a caller's array), else only one that is writeable and not its own data
        for name in ("texture", "bump"):
            t = self.__dict__.get(name)
            if t is None or (not copy and isinstance(t, np.ndarray) and not t.flags.writeable):
                continue
            if copy or not isinstance(t, np.ndarray) or not t.flags.owndata:
                t = np.array(t, copy=True)
            t.setflags(write=False)
            self.__dict__[name] = t

    def __setstate__(self, state):
        # an unpickled material (a farm worker's scene) gets its textures read-only again
        self.__dict__.update(state)
        self._freeze_textures(copy=False)
        if self.reflection not in REFLECTIONS:
            raise InputError(f"material reflection {self.reflection!r} (allowed: {', '.join(REFLECTIONS)})")


@dataclasses.dataclass
class Light:
    """A light. ``color`` is the intensity per RGB channel. Spot: ``direction`` is the cone axis,
    full intensity inside ``inner_deg``, none outside ``outer_deg`` (smooth in between)."""

    kind: str = "point"
    position: tuple = (0.0, 0.0, 3.0)
    direction: tuple = (0.0, 0.0, -1.0)
    color: tuple = (1.0, 1.0, 1.0)
    inner_deg: float = 20.0
    outer_deg: float = 30.0

    def __post_init__(self):
        if self.kind not in LIGHT_KINDS:
            raise InputError(f"light kind {self.kind!r} (allowed: {', '.join(LIGHT_KINDS)})")


@dataclasses.dataclass
class Mesh:
    """Triangles. ``vertices (n, 3) float64`` world metres, ``faces (m, 3) int`` (any winding: the
    rasterizer orients each triangle towards the eye), optional ``colors (n, 3)``, ``normals (n, 3)``,
    ``uvs (n, 2)``; ``material`` indexes :attr:`Scene.materials`; ``velocity (3,)`` m/s and
    ``keyframes`` (legacy ``[t_s, [x, y, z]]`` pairs or ``{"t", "translate", "rotate_deg", "scale",
    "pivot"}`` objects, see :mod:`toolkit.raster.animation`) for :meth:`Scene.at`."""

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray | None = None
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    material: int = 0
    velocity: tuple = (0.0, 0.0, 0.0)
    keyframes: list | None = None
    #: set by :meth:`Scene.at` on a moved copy: ``(source mesh, Pose)`` with ``vertices = pose.apply(source
    #: vertices)`` and the source's faces: what does not change under a rigid motion with a positive
    #: uniform scale (the edge topology, the closed parts) is taken from the source, computed once
    #: (:func:`toolkit.raster.topology.mesh_topology`). Derived: not part of :func:`scene_hash`.
    rigid: tuple | None = dataclasses.field(default=None, repr=False, compare=False, metadata={"derived": True})

    def __getstate__(self):
        # the topology a frame path attached (toolkit.raster.topology._held) stays behind: a pickled
        # mesh (a farm worker's scene) computes its own
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_vstk_")}

    def offset_at(self, t_s: float) -> np.ndarray:
        """Translation part ``(3,)`` of the motion at ``t_s``: ``velocity * t`` plus the interpolated
        keyframe translation (the whole motion, rotation and scale included: :meth:`pose_at`)."""
        return self.pose_at(t_s).translate

    def pose_at(self, t_s: float):
        """The :class:`toolkit.raster.animation.Pose` of this mesh at ``t_s`` seconds."""
        from toolkit.raster.animation import object_pose

        return object_pose(self, t_s)

    def __post_init__(self):
        self.vertices = np.asarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        n = len(self.vertices)
        if len(self.faces) and (self.faces.min() < 0 or self.faces.max() >= n):
            raise InputError(f"mesh faces index vertices 0..{n - 1} only")
        for name, k in (("colors", 3), ("normals", 3), ("uvs", 2)):
            arr = getattr(self, name)
            if arr is not None:
                arr = np.asarray(arr, dtype=np.float64)
                if arr.shape != (n, k):
                    raise InputError(f"mesh {name} has shape {arr.shape}, expected ({n}, {k})")
                setattr(self, name, arr)


def mesh_from_polygons(vertices, polygons, **kw) -> Mesh:
    """A :class:`Mesh` from convex n-gons (lists of vertex indices, in order), fan-triangulated.

    The fan's inner diagonals are shared edges computed from the same float64 numbers, so their edge
    values are exactly negated and the masks sum to 1 across them (the n-gon renders as one
    polygon in the ``sum`` and ``front-to-back`` modes). This replaces the direct n-edge test [F (7)].
    """
    faces = []
    for k, poly in enumerate(polygons):
        poly = [int(i) for i in poly]
        if len(poly) < 3:
            raise InputError(f"polygon {k} has {len(poly)} vertices (at least 3)")
        faces += [[poly[0], poly[i], poly[i + 1]] for i in range(1, len(poly) - 1)]
    return Mesh(vertices, np.asarray(faces, dtype=np.int64).reshape(-1, 3), **kw)


@dataclasses.dataclass
class Lines:
    """Line segments ``segments (k, 2, 3)`` world metres, ``colors (k, 3)``, ``width_px`` (pixels)."""

    segments: np.ndarray
    colors: np.ndarray | None = None
    width_px: float = 1.0
    velocity: tuple = (0.0, 0.0, 0.0)
    keyframes: list | None = None

    def __post_init__(self):
        self.segments = np.asarray(self.segments, dtype=np.float64).reshape(-1, 2, 3)
        if self.colors is None:
            self.colors = np.ones((len(self.segments), 3))
        self.colors = np.asarray(self.colors, dtype=np.float64).reshape(-1, 3)


@dataclasses.dataclass
class Particles:
    """Sphere sprites: ``centers (p, 3)`` world metres, ``radii (p,)`` metres, ``colors (p, 3)``;
    ``material`` for the texture (sprite uv) and shading."""

    centers: np.ndarray
    radii: np.ndarray
    colors: np.ndarray | None = None
    material: int = 0
    velocity: tuple = (0.0, 0.0, 0.0)
    keyframes: list | None = None

    def __post_init__(self):
        self.centers = np.asarray(self.centers, dtype=np.float64).reshape(-1, 3)
        self.radii = np.broadcast_to(np.asarray(self.radii, dtype=np.float64), (len(self.centers),)).copy()
        if self.colors is None:
            self.colors = np.ones((len(self.centers), 3))
        self.colors = np.asarray(self.colors, dtype=np.float64).reshape(-1, 3)


@dataclasses.dataclass
class Scene:
    """A content scene. ``materials[0]`` is the default material; ``duration_s`` (the scene file's
    ``duration_s``, None when not given) is where an animated scene ends (sequences stop there)."""

    meshes: list = dataclasses.field(default_factory=list)
    lines: list = dataclasses.field(default_factory=list)
    particles: list = dataclasses.field(default_factory=list)
    materials: list = dataclasses.field(default_factory=lambda: [Material()])
    lights: list = dataclasses.field(default_factory=list)
    ambient: tuple = (0.1, 0.1, 0.1)
    duration_s: float | None = None

    @property
    def triangle_count(self) -> int:
        return int(sum(len(m.faces) for m in self.meshes))

    def at(self, t_s: float) -> "Scene":
        """The scene at time ``t_s`` seconds: every object moved by its keyframes and velocity
        (:mod:`toolkit.raster.animation`: translate and scale linear, rotation slerp, about the pivot;
        held outside the keyframes' range). Objects that do not move are shared, not copied."""
        from toolkit.raster.animation import object_pose

        def moved_mesh(m):
            pose = object_pose(m, t_s)
            if pose.is_identity():
                return m
            normals = None if m.normals is None else pose.rotate(m.normals)
            # the source is the unmoved mesh (a copy moved again has no source: its pose is not composed)
            return dataclasses.replace(m, vertices=pose.apply(m.vertices), normals=normals,
                                       rigid=(m, pose) if m.rigid is None else None)

        def moved_lines(ln):
            pose = object_pose(ln, t_s)
            return ln if pose.is_identity() else dataclasses.replace(ln, segments=pose.apply(ln.segments))

        def moved_particles(p):
            pose = object_pose(p, t_s)
            if pose.is_identity():
                return p
            return dataclasses.replace(p, centers=pose.apply(p.centers), radii=p.radii * pose.scale)

        return dataclasses.replace(
            self,
            meshes=[moved_mesh(m) for m in self.meshes],
            lines=[moved_lines(ln) for ln in self.lines],
            particles=[moved_particles(p) for p in self.particles],
        )


def material_from_trimesh(tm) -> Material | None:
    """The file's material (base colour and texture image) as a Phong-shaded :class:`Material`, or None."""
    vis = getattr(tm, "visual", None)
    mat = getattr(vis, "material", None) if vis is not None else None
    if mat is None:
        return None
    color = (1.0, 1.0, 1.0)
    for attr in ("baseColorFactor", "diffuse", "main_color"):
        c = getattr(mat, attr, None)
        if c is not None:
            c = np.asarray(c, dtype=np.float64).ravel()[:3]
            color = tuple(c / 255.0 if c.max() > 1.0 else c)
            break
    tex = None
    img = getattr(mat, "baseColorTexture", None) or getattr(mat, "image", None)
    if img is not None:
        tex = np.asarray(img.convert("RGB"), dtype=np.float64) / 255.0
    return Material(color=color, shading="phong", reflection="blinn", ks=(0.2, 0.2, 0.2), texture=tex)


def mesh_from_trimesh(tm, material: int = 0) -> Mesh:
    """A :class:`Mesh` from a ``trimesh.Trimesh`` (vertex colours and uvs when present)."""
    colors = uvs = None
    vis = getattr(tm, "visual", None)
    if vis is not None and getattr(vis, "kind", None) == "vertex":
        colors = np.asarray(vis.vertex_colors, dtype=np.float64)[:, :3] / 255.0
    if vis is not None and getattr(vis, "kind", None) == "texture" and getattr(vis, "uv", None) is not None:
        uvs = np.asarray(vis.uv, dtype=np.float64)
    return Mesh(np.asarray(tm.vertices), np.asarray(tm.faces), colors=colors,
                normals=np.asarray(tm.vertex_normals), uvs=uvs, material=material)


def load_scene(spec: str) -> Scene:
    """Load a scene: ``builtin:demo``, a JSON scene file, or one mesh file (GLB/OBJ/PLY/STL/OFF).

    The JSON format (keys, units, keyframes) is documented in ``docs/scene-format.md`` and checked
    by :mod:`toolkit.raster.scene_schema`; mesh files named in it must lie inside the scene file's
    folder (the venue's mesh policy: relative, no ``..``, no symlink leading out, size and face
    budgets). Raises InputError (a VenueError ``FILE:LINE:COL: key.path: ...`` for scene files).
    """
    if spec.startswith("builtin:"):
        name = spec.split(":", 1)[1]
        if name == "demo":
            from toolkit.raster.demo_scene import demo_scene

            return demo_scene()
        raise InputError(f"scene {spec!r}: unknown built-in (allowed: builtin:demo)")
    path = Path(spec)
    if not path.is_file():
        raise InputError(f"{path}: no such scene file (give a .json scene, a mesh file, or builtin:demo)")
    if path.suffix.lower() != ".json":
        tm = _load_trimesh(path.resolve().parent, path.resolve().name, shown=str(path))
        mat = material_from_trimesh(tm)
        if mat is None:
            return Scene(meshes=[mesh_from_trimesh(tm)])
        from toolkit.raster.demo_scene import default_lights

        return Scene(meshes=[mesh_from_trimesh(tm, 1)], materials=[Material(), mat], lights=default_lights())
    return scene_from_file(path, spec)


def scene_from_file(path: Path, shown: str) -> Scene:
    """Read, validate and build a JSON scene file (see :func:`load_scene`)."""
    from toolkit.raster.scene_schema import read_scene_file, scene_wording
    from toolkit.venue.jsonpos import JsonDocument

    model, data = read_scene_file(path, shown)
    base = path.resolve().parent
    mats = [Material(**m.model_dump()) for m in model.materials] or [Material()]
    lights = [Light(**li.model_dump()) for li in model.lights]
    raw = lambda group, i: data[group][i].get("keyframes")  # noqa: E731 - keyframes as written in the file
    meshes = []
    for i, m in enumerate(model.meshes):
        try:
            mesh = mesh_from_trimesh(_load_trimesh(base, m.file, shown=m.file), material=m.material)
        except InputError as exc:  # positioned at the entry's "file" key, like a venue's mesh surface
            allowed = getattr(exc, "allowed", None)
            doc = JsonDocument(shown, data, path.read_bytes().decode("utf-8-sig", errors="replace"))
            raise doc.error(("meshes", i, "file"), scene_wording(str(exc)),
                            scene_wording(allowed) if allowed else None) from None
        mesh.vertices = mesh.vertices * m.scale + np.asarray(m.translate)
        mesh.velocity = tuple(m.velocity)
        mesh.keyframes = raw("meshes", i)
        meshes.append(mesh)
    for i, pg in enumerate(model.polygons):
        meshes.append(mesh_from_polygons(pg.vertices, pg.polygons, colors=pg.colors, normals=pg.normals, uvs=pg.uvs,
                                         material=pg.material, velocity=tuple(pg.velocity),
                                         keyframes=raw("polygons", i)))
    lines = [Lines(ln.segments, colors=ln.colors, width_px=ln.width_px, velocity=tuple(ln.velocity),
                   keyframes=raw("lines", i)) for i, ln in enumerate(model.lines)]
    parts = [Particles(p.centers, p.radii, colors=p.colors, material=p.material, velocity=tuple(p.velocity),
                       keyframes=raw("particles", i)) for i, p in enumerate(model.particles)]
    extra = {}
    if model.duration_s is not None:
        extra["duration_s"] = float(model.duration_s)
    return Scene(meshes=meshes, lines=lines, particles=parts, materials=mats, lights=lights,
                 ambient=tuple(model.ambient), **extra)


def _load_trimesh(base_dir: Path, rel: str, shown: str):
    """A mesh file under the venue's mesh policy (inside ``base_dir``, size/face budget, bytes only)."""
    from toolkit.venue.meshfiles import MeshFileError, load_checked_trimesh

    try:
        return load_checked_trimesh(base_dir, rel, process=True)
    except MeshFileError as exc:
        if shown == rel:
            raise
        raise MeshFileError(f"{shown}: {exc}", allowed=exc.allowed) from None


def scene_hash(scene) -> str:
    """SHA-256 of everything the renderer reads from a scene (arrays by dtype, shape and bytes)."""
    h = hashlib.sha256()

    def feed(x) -> None:
        if isinstance(x, np.ndarray):
            h.update(f"nd{x.dtype.str}{x.shape}".encode())
            h.update(np.ascontiguousarray(x).tobytes())
        elif dataclasses.is_dataclass(x) and not isinstance(x, type):
            h.update(type(x).__name__.encode())
            for f in dataclasses.fields(x):
                if f.metadata.get("derived"):
                    continue
                h.update(f.name.encode())
                feed(getattr(x, f.name))
        elif isinstance(x, dict):
            for k in sorted(x, key=str):
                h.update(repr(k).encode())
                feed(x[k])
        elif isinstance(x, (list, tuple)):
            h.update(f"seq{len(x)}".encode())
            for v in x:
                feed(v)
        else:
            h.update(repr(x).encode())

    feed(scene)
    return h.hexdigest()
