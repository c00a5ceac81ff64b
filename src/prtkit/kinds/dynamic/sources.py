"""Dynamic scenes lit by shaped local lights: source radiance fields (Zhou et al. 2005, sections 3.2 and 4).

Which objects are sources: every mesh node of a :class:`~prtkit.kinds.dynamic.scene.PreparedScene` with
at least one emissive triangle (a material's ``emissiveFactor`` x ``KHR_materials_emissive_strength``,
times its ``emissiveTexture`` at the vertices, :mod:`prtkit.io.gltf_emissive`), open or closed; the rest of
its triangles (a lampshade, a bulb's socket) block its own light inside its field.  :func:`prepare_sources`
bakes each source's radiance field (:func:`prtkit.transfer.source_field.bake_source_field`) in its own
frame, one per distinct mesh and emission, and caches them beside the scene in ``<scene>.sources.npz``:
the layout of the shadow-field cache (:func:`~prtkit.kinds.dynamic.fields.fields_npz`, read back by the
same checked reader), one entry per colour channel under ``<key>:<c>``, the key a hash of the mesh, its
emission and the field options.

:func:`shade_frame_sources` is the radiance the sources add to a frame: for each receiver and each
source other than itself, the source's field looked up at the receiver's vertices in the source's frame
and rotated into the receiver's (:func:`prtkit.relight.source_field.posed_radiance`), times the
visibility of every *other* object (their occlusion fields, or their sphere sets when no fields are
given), dotted with the receiver's own shadowed transfer: B = T . (S * V_1 * ... * V_m), times the
albedo as the distant light's.  Not included: a source lighting itself (the inside of its own shade)
and the glow of its own emissive surface.  docs/dynamic.md, "Source radiance fields".
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ...errors import InputError, OutputError, ParameterError
from ...geometry.mesh import Mesh
from ...io.atomic import atomic_write_bytes
from ...io.gltf_emissive import mesh_emission
from ...progress import progress
from ...relight.source_field import shade_source
from ...sh import sphere_visibility_product
from ...transfer.shadow_field import FieldOptions, OcclusionField
from ...transfer.source_field import SourceField, bake_source_field
from .clip import added_radiance, object_poses, read_cache
from .fields import FIELDS_CACHE_VERSION, OtherVersion, fields_npz, load_fields_cache
from .scene import PreparedScene

CHANNELS = "rgb"


def sources_cache_path(path) -> Path:
    """``<scene>.sources.npz`` beside the scene.

    >>> sources_cache_path("/data/room.glb").as_posix()
    '/data/room.sources.npz'
    """
    p = Path(path)
    return p.with_name(p.stem + ".sources.npz")


def source_key(mesh: Mesh, emission: np.ndarray, double_sided: np.ndarray, options: FieldOptions) -> str:
    """The field's cache key: SHA-256 of the mesh's vertices and faces, its emission and sides, the options.

    >>> tri = Mesh(np.eye(3), np.array([[0, 1, 2]]), np.eye(3))
    >>> a = source_key(tri, np.ones((1, 3)), np.zeros(1, bool), FieldOptions())
    >>> a == source_key(tri, 2 * np.ones((1, 3)), np.zeros(1, bool), FieldOptions()), len(a)
    (False, 64)
    """
    h = hashlib.sha256(repr(("source", FIELDS_CACHE_VERSION, sorted(options.fields().items()))).encode())
    h.update(np.ascontiguousarray(mesh.positions, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype="<i8").tobytes())
    h.update(np.ascontiguousarray(emission, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(double_sided, dtype="u1").tobytes())
    return h.hexdigest()


def scene_emission(prepared: PreparedScene) -> list[tuple[np.ndarray, np.ndarray] | None]:
    """Per object in node order, (emission, double_sided (F,)) of its triangles, or None when none emits: the
    emission (F, 3) per triangle, or (F, 3, 3) per corner for a material with an ``emissiveTexture``
    (:func:`prtkit.io.gltf_emissive.mesh_emission`).

    InputError naming the scene for a bad emissive material (:func:`prtkit.io.gltf_emissive.material_emission`).
    Each call reads the materials and decodes their emissive textures again: a run reads it once and hands it to
    :func:`prepare_sources`, :func:`cached_sources` and
    :func:`~prtkit.kinds.dynamic.self_light.scene_self_light` (their ``emission``).
    """
    out: list[tuple[np.ndarray, np.ndarray] | None] = []
    for (_, mi), o in zip(prepared.scene.mesh_nodes, prepared.objects):
        emission, two = mesh_emission(prepared.scene, mi)
        if len(emission) != len(o.mesh.faces):
            raise InputError(prepared.scene.path, f"mesh {mi}: {len(emission)} emissive rows for {len(o.mesh.faces)}")
        out.append((emission, two) if (emission > 0).any() else None)
    return out


def given_emission(prepared: PreparedScene, emission) -> list[tuple[np.ndarray, np.ndarray] | None]:
    """``emission`` (:func:`scene_emission`'s list, read once by the caller) checked to be one per object, or read
    now when it is None.  ParameterError naming ``emission`` for a list of another length (also a ValueError)."""
    if emission is None:
        return scene_emission(prepared)
    if len(emission) != len(prepared.objects):
        raise ParameterError("emission", f"expected one per object ({len(prepared.objects)}), got {len(emission)}")
    return list(emission)


def _load(p: Path) -> dict[str, OcclusionField]:
    """The cached channel fields by entry, or none (one line of warning when the file is there but not sound).

    Every grid's entries are read, not only those of the options asked for: each key names its options, so a
    look-up by key finds only its own, and a rewrite keeps the other options' fields."""
    return {k: f for k, (f, _) in read_cache(p, load_fields_cache, OtherVersion, "source fields").items()}


def prepare_sources(
    prepared: PreparedScene,
    options: FieldOptions | None = None,
    cache: bool = True,
    threads: int | None = None,
    quiet: bool = True,
    emission: list | None = None,
) -> list[SourceField | None]:
    """Each object's source radiance field in node order (None for an object that emits nothing).

    options : the field's sampling (default ``FieldOptions(order=prepared.order)``; its order must be the
    scene's, else ParameterError naming ``order``).  With ``cache`` the fields are read from and written to
    :func:`sources_cache_path`; ``prepared.stats["sources"]`` says "hit", "miss", "not written" or "none"
    (no source in the scene).  emission : :func:`scene_emission`'s list when the caller has read it (None: read
    here).  InputError naming the scene for a bad emissive material.
    """
    opt = (options or FieldOptions(order=prepared.order)).check()
    if opt.order != prepared.order:
        raise ParameterError("order", f"the source fields' order {opt.order} differs from the scene's {prepared.order}")
    return cached_sources(
        prepared,
        key_of=lambda mesh, emission, sides: source_key(mesh, emission, sides, opt),
        bake=lambda mesh, emission, sides: bake_source_field(
            mesh.positions, mesh.faces, emission, opt, sides, threads=threads
        ),
        layout=(sources_cache_path(prepared.scene.path), _load, fields_npz),
        channels=(lambda f: f.channel_fields(), SourceField.from_channels),
        cache=cache,
        label="bake source fields",
        quiet=quiet,
        emission=emission,
    )


def cached_sources(
    prepared: PreparedScene,
    key_of,
    bake,
    layout,
    channels,
    cache: bool,
    label: str,
    quiet: bool,
    emission: list | None = None,
):
    """Each object's source field in node order (None where nothing emits), one per distinct key: read from the
    cache or baked and written back (the SH and wavelet sources' shared logic).

    key_of(mesh, emission, sides) -> str and bake(mesh, emission, sides) -> field; layout = (cache path,
    read(path) -> {entry: channel field}, npz(entries) -> bytes); channels = (field -> [r, g, b] channel fields,
    [r, g, b] -> field): a field is stored as entries ``<key>:r``, ``:g``, ``:b``.  ``prepared.stats["sources"]``
    says "hit", "miss", "not written" or "none".  emission : :func:`scene_emission`'s list, or None to read it.
    """
    keys: list[str | None] = []
    wanted: dict[str, tuple[Mesh, np.ndarray, np.ndarray]] = {}
    for o, e in zip(prepared.objects, given_emission(prepared, emission)):
        key = None
        if e is not None:
            key = key_of(o.mesh, e[0], e[1])
            wanted[key] = (o.mesh, e[0], e[1])
        keys.append(key)
    if not wanted:
        prepared.stats["sources"] = "none"
        return [None] * len(prepared.objects)
    cp, read, npz = layout
    split, join = channels
    stored = read(cp) if cache else {}
    have: dict = {}
    for k in wanted:
        names = [f"{k}:{c}" for c in CHANNELS]
        if all(e in stored for e in names):
            have[k] = join([stored[e] for e in names])
    todo = [k for k in wanted if k not in have]
    with progress(len(todo), label, unit="field", quiet=quiet or not todo) as bar:
        for k in todo:
            have[k] = bake(*wanted[k])
            bar.update(1)
    prepared.stats["sources"] = "miss" if todo else "hit"
    if cache and todo:
        entries = dict(stored)
        for k, f in have.items():
            entries.update({f"{k}:{c}": ch for c, ch in zip(CHANNELS, split(f))})
        try:
            atomic_write_bytes(cp, npz(entries))
        except OutputError:
            prepared.stats["sources"] = "not written"
    return [have[k] if k is not None else None for k in keys]


def shade_frame_sources(
    prepared: PreparedScene,
    fields: list[OcclusionField | None] | None,
    sources: list[SourceField | None],
    t: float,
) -> np.ndarray:
    """The radiance (V, 3) the scene's sources add at time ``t``, every vertex in node order.

    fields : the objects' occlusion fields (:func:`~prtkit.kinds.dynamic.fields.prepare_fields`), or None to
    shadow with their sphere sets (the exact product chain); sources : :func:`prepare_sources`' list.
    """
    n = len(prepared.objects)
    if len(sources) != n or (fields is not None and len(fields) != n):
        raise ValueError(f"sources, fields: expected one per object ({n})")
    order = prepared.order
    world = prepared.scene.world_matrices(t)
    placed = object_poses(prepared, t, world)
    spheres = [
        o.spheres.transformed(world[o.node]) if o.spheres is not None and fields is None else None
        for o in prepared.objects
    ]
    out = []
    for i, (o, (rot, trans, scale)) in enumerate(zip(prepared.objects, placed)):
        pts = o.mesh.positions
        b = np.zeros((len(pts), 3))
        # Object k in receiver i's frame: x_i = R_i^T (R_k s_k p + t_k - t_i) / s_i.
        pose = [(rot.T @ r, (tk - trans) @ rot / scale, sk / scale) for r, tk, sk in placed]
        for j, src in enumerate(sources):
            if src is None or j == i:
                continue
            others = [k for k in range(n) if k not in (i, j)]
            vis = None
            if fields is not None:
                blockers = [(fields[k], *pose[k]) for k in others if fields[k] is not None]
                b += shade_source(o.transfer, pts, src, pose[j], blockers)
                continue
            posed = [sp for k in others if (sp := spheres[k]) is not None]
            if posed:
                centers = (np.vstack([sp.centers for sp in posed]) - trans) @ rot / scale
                radii = np.concatenate([sp.radii for sp in posed]) / scale
                vis = sphere_visibility_product(pts, centers, radii, order)
            b += shade_source(o.transfer, pts, src, pose[j], visibility=vis)
        out.append(b if o.albedo is None else b * o.albedo)
    return np.vstack(out)


def animate_sources(
    prepared: PreparedScene,
    fields: list[OcclusionField | None] | None,
    sources: list[SourceField | None],
    times,
    quiet: bool = True,
) -> np.ndarray:
    """The radiance (F, V, 3) the sources add at every time of ``times`` (F,), to add to the frames of
    :func:`~prtkit.kinds.dynamic.scene.animate_scene` or :func:`~prtkit.kinds.dynamic.fields.animate_fields`
    (``fields`` as :func:`shade_frame_sources` takes them).  Zeros, at no cost, in a scene without sources.
    """
    if all(s is None for s in sources):
        return np.zeros((np.size(times), prepared.n_vertices, 3))
    shade = lambda t: shade_frame_sources(prepared, fields, sources, t)  # noqa: E731
    return added_radiance(times, prepared.n_vertices, shade, "shade source fields", quiet)


__all__ = [
    "animate_sources",
    "cached_sources",
    "given_emission",
    "prepare_sources",
    "scene_emission",
    "shade_frame_sources",
    "source_key",
    "sources_cache_path",
]
