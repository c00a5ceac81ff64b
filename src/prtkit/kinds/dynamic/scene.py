"""Dynamic scenes: each object's own bake and sphere set, and the per-frame shading of an animated glTF scene.

:func:`prepare_scene` reads a glTF scene (:mod:`prtkit.io.gltf_scene`),
bakes every mesh in its own frame (:func:`prtkit.kinds.sh.bake_mesh`) and fits
each closed mesh's blocker spheres (:func:`prtkit.geometry.fit_spheres`); an
open mesh (a floor) receives shadows but casts none.  Both are cached beside
the scene in ``<scene>.dynamic.npz``, keyed by the scene's bytes and the
options, so a second run only shades.

:func:`animate_scene` shades frames: blockers by SH exponentiation (Ren et al.
2006) or the exact product chain, local lights (the scene's
KHR_lights_punctual lights, or given ones) by SH gradients (Annen et al.
2004), distant and local light added; :mod:`prtkit.relight.dynamic` holds the
math and docs/dynamic.md the whole story.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import InputError, OutputError, ParameterError
from ...geometry import finish_mesh
from ...geometry.mesh import Mesh
from ...geometry.spheres import MAX_SPHERES, SphereSet, fit_spheres
from ...io.atomic import atomic_write_bytes
from ...io.gltf_scene import GltfScene, read_mesh_local, read_scene
from ...io.npz import NpzReader, deterministic_npz
from ...progress import progress
from ...relight.dynamic import LocalLight, local_light_field, shade_shadowed
from ...sh import rotate, sphere_visibility, sphere_visibility_product
from ...sh.exponentiation import METHODS
from ...transfer import BakeOptions, result_fields
from ..sh.build import bake_mesh
from .clip import Frames, object_poses, scene_faces, shade_frames
from .params import DEFAULT_SPHERES

CACHE_VERSION = 3


@dataclass
class SceneObject:
    """One mesh node: its mesh in its own frame, transfer (V, C, n^2), blocker spheres (None: casts no shadow).

    >>> tri = Mesh(np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0.0]]), np.array([[0, 1, 2]]), np.tile([0, 0, 1.0], (3, 1)))
    >>> SceneObject(0, tri, np.zeros((3, 1, 4)), None).center.tolist()  # the bounding box's centre
    [1.0, 1.0, 0.0]
    """

    node: int
    mesh: Mesh
    transfer: np.ndarray
    spheres: SphereSet | None
    #: Per-vertex albedo (V, 3) applied after shading (a white bake); None when the transfer holds colour.
    albedo: np.ndarray | None = None

    @property
    def center(self) -> np.ndarray:
        """The point the local lights' SH and gradients are taken at (bounding-box centre, local frame).

        >>> tri = Mesh(np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0.0]]), np.array([[0, 1, 2]]), np.eye(3))
        >>> SceneObject(0, tri, np.zeros((3, 1, 4)), None).center.tolist()
        [1.0, 1.0, 0.0]
        """
        c: np.ndarray = 0.5 * (self.mesh.positions.min(0) + self.mesh.positions.max(0))
        return c


@dataclass
class PreparedScene:
    """A scene ready to shade: objects in node order, the SH order.

    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.tile([0, 0, 1.0], (3, 1)))
    >>> PreparedScene(None, [SceneObject(0, tri, np.zeros((3, 1, 4)), None)] * 2, 2).n_vertices
    6
    """

    scene: GltfScene
    objects: list[SceneObject]
    order: int
    stats: dict = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        return sum(o.mesh.n_vertices for o in self.objects)


def cache_path(path) -> Path:
    """``<scene>.dynamic.npz`` beside the scene: the cached bakes and sphere sets of :func:`prepare_scene`.


    >>> cache_path("/data/room.glb").as_posix()
    '/data/room.dynamic.npz'
    """
    p = Path(path)
    return p.with_name(p.stem + ".dynamic.npz")


def _cache_key(path: Path, options: BakeOptions, k: int, seed: int) -> str:
    """The scene's bytes, every option that changes a bake (``transfer.result_fields``, as a checkpoint's
    fingerprint has them) and the sphere fit's K and seed."""
    h = hashlib.sha256(path.read_bytes())
    h.update(repr((CACHE_VERSION, sorted(result_fields(options).items()), k, seed)).encode())
    return h.hexdigest()


def _read_cache(p: Path, key: str, meshes: dict[int, Mesh], options: BakeOptions, k: int) -> dict | None:
    """The cached arrays of ``meshes`` when ``p`` is a sound cache for ``key``, else None: prepare again.

    A missing cache, or one of another scene or other options (another key), is a plain miss.  Any
    other problem is a miss too, with one line of warning on stderr, never data and never an error
    (docs/limits.md, "The dynamic-scene cache"): the cache is read with the checked reader of bakes
    (a regular file; each member's header against its zip entry and the limits before it is inflated)
    and must hold exactly the members prtkit writes, shaped for these meshes, with finite values.
    """
    if not p.exists() and not p.is_symlink():
        return None
    try:
        return _read_checked_cache(p, key, meshes, options, k)
    except InputError as exc:
        line = " ".join(str(exc).splitlines())  # one line, whatever the file's name holds
        print(f"prtkit: warning: {line}; preparing the scene again", file=sys.stderr)
        return None


def _read_checked_cache(p: Path, key: str, meshes: dict[int, Mesh], options: BakeOptions, k: int) -> dict | None:
    n2 = options.order * options.order
    channels = (3,) if options.mode == "interreflected" else (1, 3)
    if p.is_symlink():  # prtkit writes the cache itself, never as a link: a link points at a file not ours
        raise InputError(p, "is a symbolic link, not a cache prtkit wrote")
    with NpzReader(p) as z:
        if "key" not in z:
            raise InputError(p, "not a prtkit scene cache: no 'key'")
        shape, dtype = z.header("key")
        if shape != () or dtype.kind != "U" or dtype.itemsize > 4 * 256:
            raise InputError(p, f"'key' has shape {shape} of type {dtype}, expected a short text (a hash)")
        if z.read("key").item() != key:
            return None  # another scene or other options: a plain miss
        wanted = ["key"] + [f"{m}_{mi}" for mi in meshes for m in ("transfer", "centers", "radii")]
        missing = [n for n in wanted if n not in z]
        extra = [n for n in z.names if n not in wanted]
        if missing or extra:
            what = f"lacks {', '.join(missing[:3])}" if missing else f"holds arrays prtkit never writes ({extra[0]!r})"
            raise InputError(p, f"{what}: not a cache of this scene")
        out: dict[str, np.ndarray] = {"key": np.array(key)}
        for mi, mesh in meshes.items():
            out[f"transfer_{mi}"] = _cache_array(z, p, f"transfer_{mi}", (mesh.n_vertices, channels, n2))
            centers = _cache_array(z, p, f"centers_{mi}", (range(k + 1), 3))  # at most the K asked for
            radii = _cache_array(z, p, f"radii_{mi}", (len(centers),))
            if np.any(radii <= 0):
                raise InputError(p, f"'radii_{mi}' holds a radius <= 0")
            out[f"centers_{mi}"], out[f"radii_{mi}"] = centers, radii
    return out


def _cache_array(z: NpzReader, p: Path, name: str, pattern: tuple) -> np.ndarray:
    """Member ``name``, read only when its header has a float dtype and a shape fitting ``pattern``
    (per axis: a size, a tuple or range of allowed sizes, or None for any); refused when it holds NaN or Inf."""
    shape, dtype = z.header(name)
    fits = len(shape) == len(pattern) and all(
        w is None or (s == w if isinstance(w, int) else s in w) for s, w in zip(shape, pattern)
    )
    if dtype.kind != "f" or not fits:
        want = ", ".join(_axis_text(w) for w in pattern)
        raise InputError(p, f"{name!r} has shape {shape} of type {dtype}, expected floats of shape ({want})")
    a = z.read(name)
    if not np.isfinite(a).all():
        raise InputError(p, f"{name!r} contains NaN or Inf")
    return a


def _axis_text(w) -> str:
    if w is None:
        return "any"
    if isinstance(w, int):
        return str(w)
    if isinstance(w, range):
        return f"{w.start}..{w.stop - 1}"
    return "|".join(map(str, w))


def prepare_scene(
    path,
    options: BakeOptions | None = None,
    spheres: int = DEFAULT_SPHERES,
    seed: int = 0,
    cache: bool = True,
    quiet: bool = True,
) -> PreparedScene:
    """Read, bake and fit spheres for a glTF scene (cached in :func:`cache_path` when ``cache``).

    options : how each object is baked (default ``BakeOptions()``: shadowed, order 4, 256 rays);
    spheres : K spheres per closed object (1..MAX_SPHERES).  InputError naming
    the scene for a scene without meshes, a mesh without triangles; ParameterError for K out of range.

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)  # closed: it casts shadows
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    >>> len(ps.objects), ps.n_vertices, ps.objects[0].transfer.shape, len(ps.objects[0].spheres.radii)
    (1, 12, (12, 1, 4), 1)
    """
    p = Path(path)
    opt = (options or BakeOptions()).check()
    if isinstance(spheres, bool) or not isinstance(spheres, (int, np.integer)) or not 1 <= spheres <= MAX_SPHERES:
        raise ParameterError("spheres", f"must be 1..{MAX_SPHERES}, got {spheres!r}")
    scene = read_scene(p, rigid=True)  # a sheared or mirrored object: refused before any bake
    meshes: dict[int, Mesh] = {}
    for node, mi in scene.mesh_nodes:
        if mi not in meshes:
            pos, faces, nrm, albedo = read_mesh_local(scene, mi)
            name = scene.gltf.meshes[mi].name or f"mesh {mi}"
            meshes[mi] = finish_mesh(p, pos, faces, nrm, albedo, name=str(name))
        _ = node
    key = _cache_key(p, opt, int(spheres), seed)
    cp = cache_path(p)
    stored = _read_cache(cp, key, meshes, opt, int(spheres)) if cache else None
    data: dict[str, np.ndarray] = {"key": np.array(key)}
    stats = {"cache": "hit" if stored is not None else "miss"}
    with progress(len(meshes), "bake objects", unit="mesh", quiet=quiet or stored is not None) as bar:
        for mi, mesh in meshes.items():
            if stored is not None and f"transfer_{mi}" in stored:
                data[f"transfer_{mi}"] = stored[f"transfer_{mi}"]
                data[f"centers_{mi}"], data[f"radii_{mi}"] = stored[f"centers_{mi}"], stored[f"radii_{mi}"]
                continue
            if opt.mode == "interreflected":
                # Colour bleeds between bounces: the colour must be in the transfer (3 channels).
                colour = dataclasses.replace(opt, channels=3)
                data[f"transfer_{mi}"] = bake_mesh(mesh, colour).transfer.astype(np.float32)
            else:
                # Without bounces the transfer is linear in the albedo: bake white once, multiply after.
                data[f"transfer_{mi}"] = bake_mesh(mesh, opt, albedo=1.0).transfer.astype(np.float32)
            try:
                s = fit_spheres(mesh, int(spheres), seed=seed, name=f"{p}: {mesh.name}")
                data[f"centers_{mi}"], data[f"radii_{mi}"] = s.centers, s.radii
            except InputError:
                # An open mesh (a floor, a wall) has no inside: it receives shadows, casts none.
                data[f"centers_{mi}"], data[f"radii_{mi}"] = np.zeros((0, 3)), np.zeros(0)
            bar.update(1)
    if cache and stored is None:
        try:
            atomic_write_bytes(cp, deterministic_npz(data))
        except OutputError:
            stats["cache"] = "not written"
    objects = []
    for node, mi in scene.mesh_nodes:
        radii = data[f"radii_{mi}"]
        sset = SphereSet(data[f"centers_{mi}"], radii) if len(radii) else None
        mesh = meshes[mi]
        after: np.ndarray | None = None
        if opt.mode != "interreflected":
            after = mesh.albedo if mesh.albedo is not None else np.ones((mesh.n_vertices, 3))
        objects.append(SceneObject(node, mesh, np.asarray(data[f"transfer_{mi}"], float), sset, after))
    return PreparedScene(scene, objects, opt.order, stats)


def scene_lights(scene: GltfScene, world: np.ndarray) -> list[LocalLight]:
    """The scene's point and spot lights, posed by the world matrices (N, 4, 4) of a frame."""
    out = []
    for sl in scene.lights:
        m = world[sl.node]
        axis = -m[:3, 2] / np.linalg.norm(m[:3, 2])  # KHR_lights_punctual: spots shine along the node's -Z
        out.append(LocalLight(sl.kind, m[:3, 3].copy(), sl.color, axis, sl.inner, sl.outer))
    return out


def shade_frame(
    prepared: PreparedScene,
    light: np.ndarray,
    t: float,
    method: str = "ol",
    exact: bool = False,
    lights: list[LocalLight] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (V, 3) and world positions (V, 3) of every vertex at time ``t``.

    light : the distant SH light (n^2, 3), world frame; lights : local lights
    in the world frame (default: the scene's own at time t).  ``exact`` uses
    the product chain of the blockers' visibilities instead of exponentiation.

    Alone under a constant light of radiance 1 (DC 2 sqrt(pi)) a ball of albedo 0.8 reflects 0.8 everywhere:

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    >>> rad, pos = shade_frame(ps, np.outer([2 * np.sqrt(np.pi), 0, 0, 0], [1, 1, 1]), 0.0)
    >>> bool(np.allclose(rad, 0.8, atol=1e-5)), bool(np.allclose(pos, ball.vertices))
    (True, True)
    """
    world = prepared.scene.world_matrices(t)
    local = scene_lights(prepared.scene, world) if lights is None else lights
    order = prepared.order
    placed = object_poses(prepared, t, world)
    world_spheres = [o.spheres.transformed(world[o.node]) if o.spheres is not None else None for o in prepared.objects]
    # Every object's spheres in one array, once per frame; object i's own are rows start[i]:start[i + 1].
    counts = np.array([0 if s is None else len(s.radii) for s in world_spheres], dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(counts)])
    all_centers = np.vstack([s.centers for s in world_spheres if s is not None] or [np.zeros((0, 3))])
    all_radii = np.concatenate([s.radii for s in world_spheres if s is not None] or [np.zeros(0)])
    rad, pos = [], []
    for i, (o, (rot, trans, scale)) in enumerate(zip(prepared.objects, placed)):
        pts = o.mesh.positions
        vis = None
        if start[-1] - counts[i] > 0:  # the other objects' spheres
            keep = np.r_[0 : start[i], start[i + 1] : start[-1]]
            centers = (all_centers[keep] - trans) @ rot / scale
            radii = all_radii[keep] / scale
            if exact:
                vis = sphere_visibility_product(pts, centers, radii, order)
            else:
                vis = sphere_visibility(pts, centers, radii, order, method)
        b, world = shade_object(o, pts, vis, light, local, (rot, trans, scale), order)
        rad.append(b)
        pos.append(world)
    return np.vstack(rad), np.vstack(pos)


def shade_object(o, pts, vis, light, local, placed, order: int):
    """One object's exit radiance (V, 3) at a frame and its vertices in the world (V, 3): its transfer times
    the blockers' visibility ``vis`` (or None) times ``light`` seen in its frame (L_local(w) = L(R w)), plus
    its ``local`` lights moved into that frame; ``placed`` = (R, t, s) of its node, ``pts`` its local
    vertices.  Shared by sphere sets (:func:`shade_frame`) and shadow fields (``fields.shade_frame_fields``).

    Without blockers or local lights it is transfer times light (times the albedo), the vertices posed:

    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.tile([0, 0, 1.0], (3, 1)))
    >>> t = np.zeros((3, 1, 4)); t[:, 0, 0] = 1.0
    >>> o = SceneObject(0, tri, t, None, albedo=np.full((3, 3), 0.5))
    >>> b, world = shade_object(o, tri.positions, None, np.full((4, 3), 2.0), [], (np.eye(3), np.ones(3), 1.0), 2)
    >>> b[0].tolist(), world[0].tolist()
    ([1.0, 1.0, 1.0], [2.0, 1.0, 1.0])
    """
    rot, trans, scale = placed
    lt = rotate(light, rot.T)
    if local:
        moved = [lt_.transformed(rot, trans, scale) for lt_ in local]
        lt = lt[None] + local_light_field(moved, o.center, pts, order)
    b = shade_shadowed(o.transfer, vis, lt)
    return (b if o.albedo is None else b * o.albedo), pts * scale @ rot.T + trans


def animate_scene(
    prepared: PreparedScene,
    light: np.ndarray,
    times,
    method: str = "ol",
    exact: bool = False,
    lights: list[LocalLight] | None = None,
    quiet: bool = True,
) -> Frames:
    """Shade every time in ``times`` (F,) seconds: :class:`Frames` (see :func:`shade_frame`).

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> keys = dict(times=[0, 1.0], translations=[[0, 0, 0], [3, 0, 0.0]])  # LINEAR: x = 1.5 at t = 0.5
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces, **keys)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    >>> fr = animate_scene(ps, np.zeros((4, 3)), [0.0, 0.5, 1.0])
    >>> fr.radiance.shape, fr.faces.shape, np.round(fr.positions.mean(1)[:, 0], 6).tolist()
    ((3, 12, 3), (20, 3), [0.0, 1.5, 3.0])
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    return shade_frames(
        times, lambda t: shade_frame(prepared, light, t, method, exact, lights), scene_faces(prepared), quiet
    )


def spheres_glb(prepared: PreparedScene, t: float = 0.0, subdivisions: int = 2) -> bytes:
    """A .glb of every object's blocker spheres posed at time ``t`` (one icosphere node per sphere), to inspect.

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    >>> spheres_glb(ps)[:4]
    b'glTF'
    """
    import trimesh

    from ...io.gltf_scene import NodeSpec, scene_glb

    ico = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    unit, faces = np.asarray(ico.vertices), np.asarray(ico.faces)
    world = prepared.scene.world_matrices(t)
    specs = []
    for o in prepared.objects:
        if o.spheres is None:
            continue
        posed = o.spheres.transformed(world[o.node])
        for k, (c, r) in enumerate(zip(posed.centers, posed.radii)):
            specs.append(NodeSpec(f"{o.mesh.name} sphere {k}", unit * r, faces, translation=tuple(c)))
    if not specs:
        raise InputError(prepared.scene.path, "no object casts shadows (every mesh is open), so there are no spheres")
    return scene_glb(specs)


__all__ = [
    "DEFAULT_SPHERES",
    "spheres_glb",
    "Frames",
    "PreparedScene",
    "SceneObject",
    "animate_scene",
    "cache_path",
    "prepare_scene",
    "scene_lights",
    "shade_frame",
]
