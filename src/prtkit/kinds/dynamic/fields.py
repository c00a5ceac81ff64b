"""Dynamic scenes shadowed by precomputed shadow fields (Zhou et al. 2005) instead of sphere sets.

:func:`prepare_fields` gives each blocker of a :class:`~prtkit.kinds.dynamic.scene.PreparedScene`
its object occlusion field (:func:`prtkit.transfer.shadow_field.bake_occlusion_field`), one field
per distinct mesh (instances, and meshes of identical geometry, share it), cached beside the scene
in ``<scene>.fields.npz`` under a key of the mesh's vertices and faces and the field options only
(not of the scene), so moving or re-animating the objects keeps the cache; beside each field its look-up
error between the samples (:mod:`.field_error`), which ``prtkit info SCENE.fields.npz`` prints.  Which objects cast
shadows is the sphere-set path's rule: a closed mesh casts, an open one (a floor) only receives.

:func:`shade_frame_fields` / :func:`animate_fields` take and return what
:func:`~prtkit.kinds.dynamic.scene.shade_frame` / :func:`~prtkit.kinds.dynamic.scene.animate_scene`
do: per receiver, every other blocker's field is looked up at the receiver's vertices in the
blocker's frame, rotated into the receiver's frame and combined by SH products
(:mod:`prtkit.relight.shadow_field`), then T . (V * L) with the distant and local lights
(:func:`prtkit.relight.dynamic.shade_shadowed`).  docs/dynamic.md, "Shadow fields".

Example
-------
>>> import numpy as np, tempfile, trimesh, pathlib
>>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
>>> from prtkit.kinds.dynamic.scene import prepare_scene
>>> from prtkit.lights import constant
>>> from prtkit.transfer import BakeOptions
>>> from prtkit.transfer.shadow_field import FieldOptions
>>> floor = trimesh.creation.box(extents=(4.0, 0.02, 4.0))  # closed, so it casts too
>>> ball = trimesh.creation.icosphere(2, radius=0.5)
>>> path = pathlib.Path(tempfile.mkdtemp()) / "scene.glb"
>>> _ = path.write_bytes(scene_glb([NodeSpec("floor", floor.vertices, floor.faces),
...     NodeSpec("ball", ball.vertices, ball.faces, translation=(0, 1, 0))]))
>>> ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=4, rays=64), spheres=1)
>>> fields = prepare_fields(ps, FieldOptions(shells=6, n_theta=9, n_phi=16, rays=128))
>>> fields[1] is not None and fields_cache_path(path).exists()
True
>>> rad, pos = shade_frame_fields(ps, fields, constant(1.0, 4), 0.0)
>>> rad.shape == pos.shape == (ps.n_vertices, 3)
True
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ...errors import InputError, OutputError, ParameterError
from ...geometry.mesh import Mesh
from ...io.atomic import atomic_write_bytes
from ...io.npz import NpzReader, deterministic_npz
from ...progress import progress
from ...relight.dynamic import LocalLight
from ...relight.shadow_field import field_visibility
from ...transfer.shadow_field import FieldOptions, OcclusionField, bake_occlusion_field
from .clip import Frames, object_poses, read_cache, scene_faces, shade_frames
from .field_error import field_error
from .scene import PreparedScene, scene_lights, shade_object

FIELDS_CACHE_VERSION = 2
#: The members of field J that every field cache holds (:func:`cache_members`), besides the optional ``error_J``.
COMMON_MEMBERS = ("key", "center", "bound", "radii")


def member_pattern(tables) -> re.Pattern:
    """The names of field J's members in a cache whose own tables are ``tables``: ``<member>_<J>``.

    >>> bool(member_pattern(["coeffs"]).fullmatch("coeffs_12")), member_pattern(["coeffs"]).fullmatch("size_0")
    (True, None)
    """
    return re.compile(rf"({'|'.join((*COMMON_MEMBERS, *tables, 'error'))})_(\d+)")


#: This cache's own table per field: ``coeffs_J`` (shells, theta, phi, n^2) float32.
TABLES = ("coeffs",)
_MEMBER = member_pattern(TABLES)


def fields_cache_path(path) -> Path:
    """``<scene>.fields.npz`` beside the scene.

    Examples
    --------
    >>> fields_cache_path("/data/room.glb").as_posix()
    '/data/room.fields.npz'
    """
    p = Path(path)
    return p.with_name(p.stem + ".fields.npz")


def field_key(mesh: Mesh, options: FieldOptions) -> str:
    """The field's cache key: SHA-256 of the mesh's vertices (float64) and faces (int64) and the options.

    Examples
    --------
    The key follows the geometry and the options, not the scene:

    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.eye(3))
    >>> field_key(tri, FieldOptions()) == field_key(Mesh(np.eye(3), np.array([[0, 1, 2]]), -np.eye(3)), FieldOptions())
    True
    >>> field_key(tri, FieldOptions()) == field_key(tri, FieldOptions(rays=64)), len(field_key(tri, FieldOptions()))
    (False, 64)
    """
    h = hashlib.sha256(repr((FIELDS_CACHE_VERSION, sorted(options.fields().items()))).encode())
    h.update(np.ascontiguousarray(mesh.positions, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype="<i8").tobytes())
    return h.hexdigest()


def float_member(z: NpzReader, p: Path, name: str, shape: tuple) -> np.ndarray:
    """Member ``name`` of the open .npz ``z``: floats of ``shape``, all finite (InputError naming ``p``)."""
    got, dtype = z.header(name)
    if dtype.kind != "f" or got != shape:
        raise InputError(p, f"{name!r} has shape {got} of type {dtype}, expected floats of shape {shape}")
    a = z.read(name)
    if not np.isfinite(a).all():
        raise InputError(p, f"{name!r} contains NaN or Inf")
    return a


class OtherVersion(InputError):
    """A cache another prtkit wrote (no ``version`` member, or another one)."""


@contextmanager
def field_cache(
    p: Path, version: int, other: type[InputError], what: str, member: re.Pattern, tables
) -> Iterator[tuple[NpzReader, dict[int, tuple[str, set[str]]]]]:
    """The field cache ``p`` open, with {J: (key, names of its members)} in order of J, after the checks of what
    every field cache holds (the SH and wavelet ones, :func:`cache_members`): not a link; its ``version``
    (``other``, naming ``what``, for another or none); no member but ``version`` and per field J those ``member``
    matches; each field with its :data:`COMMON_MEMBERS` and ``tables``; its key a short text.  The caller then
    checks its tables and reads the rest of the common members with :func:`common_members`."""
    if p.is_symlink():
        raise InputError(p, "is a symbolic link, not a cache prtkit wrote")
    with NpzReader(p) as z:
        got = z.read_scalar("version", "iu", "an integer") if "version" in z else None
        if got != version:
            raise other(p, f"{what} version {got}, this prtkit reads {version}")
        groups: dict[int, set[str]] = {}
        for name in z.names:
            m = member.fullmatch(name)
            if m is None and name != "version":
                raise InputError(p, f"holds arrays prtkit never writes ({name!r}): not a {what}")
            if m is not None:
                groups.setdefault(int(m.group(2)), set()).add(m.group(1))
        needed = {*COMMON_MEMBERS, *tables}
        fields: dict[int, tuple[str, set[str]]] = {}
        for j, have in sorted(groups.items()):
            if not needed <= have:
                raise InputError(p, f"field {j} lacks {', '.join(sorted(needed - have))}")
            shape, dtype = z.header(f"key_{j}")
            if shape != () or dtype.kind != "U" or dtype.itemsize > 4 * 256:
                raise InputError(p, f"'key_{j}' has shape {shape} of type {dtype}, expected a short text (a hash)")
            fields[j] = (str(z.read(f"key_{j}").item()), have)
        yield z, fields


def common_members(
    z: NpzReader, p: Path, j: int, shells: int, have: set[str]
) -> tuple[np.ndarray, float, np.ndarray, float | None]:
    """Field J's radii (``shells``,) float64, positive and increasing, bound, centre (3,) float64, and error (None
    where ``have`` has none), each checked (InputError naming ``p``)."""
    radii = float_member(z, p, f"radii_{j}", (shells,))
    if not (radii[0] > 0 and np.all(np.diff(radii) > 0)):
        raise InputError(p, f"'radii_{j}' must be positive and increasing")
    bound = float(float_member(z, p, f"bound_{j}", ()))
    center = float_member(z, p, f"center_{j}", (3,)).astype(float)
    error = float(float_member(z, p, f"error_{j}", ())) if "error" in have else None
    return radii.astype(float), bound, center, error


def load_fields_cache(p: Path, options: FieldOptions | None = None) -> dict[str, tuple[OcclusionField, float | None]]:
    """(field, error) by key of cache ``p``: every field, or with ``options`` those of its grid only; ``error``
    is the look-up's relative rms between the samples (:func:`~prtkit.kinds.dynamic.field_error.field_error`),
    None where none was stored.  Each member checked (docs/limits.md, "The dynamic-scene cache"): InputError
    naming ``p`` for anything prtkit does not write (a link, other members, bad shapes, NaN) and for a cache
    of another version than :data:`FIELDS_CACHE_VERSION`.

    Examples
    --------
    >>> import tempfile, trimesh
    >>> ball, opt = trimesh.creation.icosphere(0, radius=0.5), FieldOptions(2, shells=2, n_theta=3, n_phi=4, rays=16)
    >>> field = bake_occlusion_field(ball.vertices, ball.faces, opt)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "c.npz").write_bytes(fields_npz({"k": field}, {"k": 0.25}))
    ...     back = load_fields_cache(Path(d) / "c.npz")
    >>> list(back), bool(np.array_equal(back["k"][0].coeffs, field.coeffs)), back["k"][1]
    (['k'], True, 0.25)
    """
    out: dict[str, tuple[OcclusionField, float | None]] = {}
    with field_cache(p, FIELDS_CACHE_VERSION, OtherVersion, "shadow-field cache", _MEMBER, TABLES) as (z, fields):
        for j, (key, have) in fields.items():
            grid = z.header(f"coeffs_{j}")[0]
            if len(grid) != 4 or math.isqrt(grid[3]) ** 2 != grid[3] or min(grid) < 1:
                raise InputError(p, f"'coeffs_{j}' has shape {grid}, expected (shells, theta, phi, n^2)")
            if options is not None and grid != (options.shells, options.n_theta, options.n_phi, options.order**2):
                continue  # a field of other options (its key differs too): not ours to read
            radii, bound, center, error = common_members(z, p, j, grid[0], have)
            coeffs = float_member(z, p, f"coeffs_{j}", grid).astype(np.float32, copy=False)
            out[key] = (OcclusionField(center, bound, radii, coeffs), error)
    return out


def read_fields_cache(p: Path, options: FieldOptions) -> dict[str, OcclusionField]:
    """The fields of ``options``' grid in cache ``p`` by key, checked as :func:`load_fields_cache` says.

    Examples
    --------
    >>> import tempfile, trimesh
    >>> ball, opt = trimesh.creation.icosphere(0, radius=0.5), FieldOptions(2, shells=2, n_theta=3, n_phi=4, rays=16)
    >>> field = bake_occlusion_field(ball.vertices, ball.faces, opt)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "c.npz").write_bytes(fields_npz({"k": field}))
    ...     back = read_fields_cache(Path(d) / "c.npz", opt)
    >>> list(back), bool(np.array_equal(back["k"].coeffs, field.coeffs)), back["k"].coeffs.shape
    (['k'], True, (2, 3, 4, 4))
    """
    return {k: f for k, (f, _) in load_fields_cache(p, options).items()}


def _load_cache(p: Path, options: FieldOptions) -> dict[str, tuple[OcclusionField, float | None]]:
    """The cached fields, or none: silently for another version's cache (its keys differ anyway), with one
    line of warning when the file is there but not sound."""
    return read_cache(p, lambda q: load_fields_cache(q, options), OtherVersion, "shadow fields")


def fields_npz(fields: dict[str, OcclusionField], errors: dict[str, float] | None = None) -> bytes:
    """The deterministic .npz bytes of ``fields`` by key (the cache's layout), with each field's look-up error
    where ``errors`` has it, and the cache's ``version``.

    Examples
    --------
    The same fields give the same bytes, whatever order the dict lists them in:

    >>> import trimesh
    >>> ball, opt = trimesh.creation.icosphere(0, radius=0.5), FieldOptions(2, shells=2, n_theta=3, n_phi=4, rays=16)
    >>> f = bake_occlusion_field(ball.vertices, ball.faces, opt)
    >>> fields_npz({"a": f, "b": f}) == fields_npz({"b": f, "a": f})
    True
    """
    data = cache_members(FIELDS_CACHE_VERSION, fields, errors)
    for j, (_, f) in enumerate(sorted(fields.items())):
        data[f"coeffs_{j}"] = np.asarray(f.coeffs, dtype=np.float32)
    return deterministic_npz(data)


def cache_members(version: int, fields: dict, errors: dict | None = None) -> dict[str, np.ndarray]:
    """The members every field cache holds (the SH and wavelet ones): ``version``, then per field J by sorted key
    ``key_J``, ``center_J``, ``bound_J``, ``radii_J`` and, where ``errors`` has it, ``error_J``; each cache adds
    its own tables under the same J.

    >>> sorted(cache_members(1, {}))
    ['version']
    """
    data: dict[str, np.ndarray] = {"version": np.array(version, dtype=np.int64)}
    for j, (key, f) in enumerate(sorted(fields.items())):
        data[f"key_{j}"] = np.array(key)
        data[f"center_{j}"] = np.asarray(f.center, dtype=np.float64)
        data[f"bound_{j}"] = np.array(f.bound, dtype=np.float64)
        data[f"radii_{j}"] = np.asarray(f.radii, dtype=np.float64)
        if errors is not None and key in errors:
            data[f"error_{j}"] = np.array(errors[key], dtype=np.float64)
    return data


def prepare_fields(
    prepared: PreparedScene,
    options: FieldOptions | None = None,
    cache: bool = True,
    threads: int | None = None,
    quiet: bool = True,
) -> list[OcclusionField | None]:
    """Each object's occlusion field in node order (None for an object that casts no shadow).

    options : the field's sampling (default ``FieldOptions(order=prepared.order)``; its order must be the
    scene's, else ParameterError naming ``order``).  With ``cache`` the fields are read from and written to
    :func:`fields_cache_path`; ``prepared.stats["fields"]`` says "hit", "miss" or "not written", and
    ``prepared.stats["field_errors"]`` gives each field's look-up error by key (:mod:`.field_error`).

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> from prtkit.kinds.dynamic.scene import BakeOptions, prepare_scene
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    ...     fields = prepare_fields(ps, FieldOptions(2, shells=2, n_theta=3, n_phi=4, rays=16))
    ...     written = fields_cache_path(Path(d) / "s.glb").exists()
    >>> len(fields), fields[0].coeffs.shape, ps.stats["fields"], written
    (1, (2, 3, 4, 4), 'miss', True)
    >>> prepare_fields(ps, FieldOptions(order=3))
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: order: the shadow fields' order 3 differs from the scene's 2
    """
    opt = (options or FieldOptions(order=prepared.order)).check()
    if opt.order != prepared.order:
        raise ParameterError("order", f"the shadow fields' order {opt.order} differs from the scene's {prepared.order}")
    cp = fields_cache_path(prepared.scene.path)
    stored = _load_cache(cp, opt) if cache else {}
    keys = [field_key(o.mesh, opt) if o.spheres is not None else None for o in prepared.objects]
    wanted = {k: o.mesh for k, o in zip(keys, prepared.objects) if k is not None}
    have = {k: stored[k][0] for k in wanted if k in stored}
    errors = {k: e for k, (_, e) in stored.items() if e is not None}
    todo = [k for k in wanted if k not in have]
    with progress(len(todo), "bake shadow fields", unit="field", quiet=quiet or not todo) as bar:
        for k in todo:
            mesh = wanted[k]
            have[k] = bake_occlusion_field(mesh.positions, mesh.faces, opt, threads=threads)
            errors[k] = field_error(mesh.positions, mesh.faces, have[k], opt, threads=threads)
            bar.update(1)
    prepared.stats["fields"] = "miss" if todo else "hit"
    prepared.stats["field_errors"] = {k: errors.get(k) for k in wanted}
    if cache and todo:
        try:
            atomic_write_bytes(cp, fields_npz({**{k: f for k, (f, _) in stored.items()}, **have}, errors))
        except OutputError:
            prepared.stats["fields"] = "not written"
    return [have[k] if k is not None else None for k in keys]


def shade_frame_fields(
    prepared: PreparedScene,
    fields: list[OcclusionField | None],
    light: np.ndarray,
    t: float,
    lights: list[LocalLight] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (V, 3) and world positions (V, 3) at time ``t``, as :func:`~prtkit.kinds.dynamic.scene.shade_frame`
    with the blockers' shadow fields (``fields``, from :func:`prepare_fields`) in place of their spheres.

    Alone, a ball has no other blocker: under a constant light of radiance 1 its albedo 0.8 comes back.

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> from prtkit.kinds.dynamic.scene import BakeOptions, prepare_scene
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    >>> fields = prepare_fields(ps, FieldOptions(2, shells=2, n_theta=3, n_phi=4, rays=16), cache=False)
    >>> rad, pos = shade_frame_fields(ps, fields, np.outer([2 * np.sqrt(np.pi), 0, 0, 0], [1, 1, 1]), 0.0)
    >>> bool(np.allclose(rad, 0.8, atol=1e-5)), pos.shape
    (True, (12, 3))
    """
    if len(fields) != len(prepared.objects):
        raise ValueError(f"fields: expected one per object ({len(prepared.objects)}), got {len(fields)}")
    world = prepared.scene.world_matrices(t)
    local = scene_lights(prepared.scene, world) if lights is None else lights
    order = prepared.order
    placed = object_poses(prepared, t, world)
    rad, pos = [], []
    for i, (o, (rot, trans, scale)) in enumerate(zip(prepared.objects, placed)):
        pts = o.mesh.positions
        blockers = []
        for j, (f, (rj, tj, sj)) in enumerate(zip(fields, placed)):
            if j == i or f is None:
                continue
            # Blocker j in receiver i's frame: x_i = R_i^T (R_j s_j p + t_j - t_i) / s_i.
            blockers.append((f, rot.T @ rj, (tj - trans) @ rot / scale, sj / scale))
        vis = field_visibility(pts, blockers, order) if blockers else None
        b, world = shade_object(o, pts, vis, light, local, (rot, trans, scale), order)
        rad.append(b)
        pos.append(world)
    return np.vstack(rad), np.vstack(pos)


def animate_fields(
    prepared: PreparedScene,
    fields: list[OcclusionField | None],
    light: np.ndarray,
    times,
    lights: list[LocalLight] | None = None,
    quiet: bool = True,
) -> Frames:
    """Shade every time in ``times`` (F,) with shadow fields: :class:`~prtkit.kinds.dynamic.clip.Frames`.

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> from prtkit.kinds.dynamic.scene import BakeOptions, prepare_scene
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    >>> fields = prepare_fields(ps, FieldOptions(2, shells=2, n_theta=3, n_phi=4, rays=16), cache=False)
    >>> fr = animate_fields(ps, fields, np.zeros((4, 3)), [0.0, 1.0])
    >>> fr.radiance.shape, fr.times.tolist()
    ((2, 12, 3), [0.0, 1.0])
    """
    shade = lambda t: shade_frame_fields(prepared, fields, light, t, lights)  # noqa: E731
    return shade_frames(times, shade, scene_faces(prepared), quiet)


def describe_fields(fields: list[OcclusionField | None]) -> dict:
    """What ``prtkit info`` could print of a scene's fields: distinct fields, their grid and bytes.

    Examples
    --------
    Two instances of one mesh share a field; an open mesh has none:

    >>> import trimesh
    >>> ball, opt = trimesh.creation.icosphere(0, radius=0.5), FieldOptions(2, shells=2, n_theta=3, n_phi=4, rays=16)
    >>> f = bake_occlusion_field(ball.vertices, ball.faces, opt)
    >>> d = describe_fields([f, f, None])
    >>> d["fields"], d["instances"], d["grid (shells, theta, phi, n^2)"], d["bytes"] == f.nbytes
    (1, 2, [(2, 3, 4, 4)], True)
    """
    distinct = {id(f): f for f in fields if f is not None}
    grids = sorted({tuple(f.coeffs.shape) for f in distinct.values()})
    return {
        "fields": len(distinct),
        "instances": sum(f is not None for f in fields),
        "grid (shells, theta, phi, n^2)": grids,
        "bytes": sum(f.nbytes for f in distinct.values()),
    }


__all__ = [
    "COMMON_MEMBERS",
    "FIELDS_CACHE_VERSION",
    "OtherVersion",
    "TABLES",
    "cache_members",
    "common_members",
    "field_cache",
    "float_member",
    "member_pattern",
    "animate_fields",
    "describe_fields",
    "field_key",
    "fields_cache_path",
    "fields_npz",
    "prepare_fields",
    "read_fields_cache",
    "shade_frame_fields",
]
