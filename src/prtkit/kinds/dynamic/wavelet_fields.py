"""Dynamic scenes shadowed by wavelet shadow fields (Zhou et al. 2005 in Haar wavelets): sharp, all-frequency
shadows of moving rigid objects of any shape, under a sun-like environment light.

:func:`prepare_wavelet_fields` gives each blocker of a :class:`~prtkit.kinds.dynamic.scene.PreparedScene` its
wavelet occlusion field (:func:`prtkit.transfer.wavelet_field.bake_wavelet_field`; one per distinct mesh,
instances share it), cached beside the scene in ``<scene>.wfields.npz`` (:mod:`.wavelet_field_cache`, with
each field's look-up error), and each object its own diffuse wavelet transfer (its self-shadowed cosine,
white, :func:`prtkit.transfer.wavelet.bake_wavelet`, in its own frame; baked each run, not cached).

:func:`shade_frame_wavelet` / :func:`animate_wavelet_fields` return what
:func:`~prtkit.kinds.dynamic.fields.shade_frame_fields` / ``animate_fields`` do.  Per receiver, in its own
frame: every other blocker's field is looked up at its vertices, rotated by resampling and multiplied
(:mod:`prtkit.relight.wavelet_field`; a blocker below a vertex's horizon is skipped there); the light's cube
is turned into the receiver's frame (resampled, L_i(w) = L(R_i w)) and cut to its K best terms (area
weighting, as ``prtkit relight`` of wavelet bakes); the exit radiance is the triple product int L V T dw,
times the vertex albedo.  docs/dynamic.md, "Wavelet shadow fields".  Distant light only: local (point, spot)
lights are refused.

Example
-------
>>> import numpy as np, tempfile, trimesh, pathlib
>>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
>>> from prtkit.kinds.dynamic.scene import prepare_scene
>>> from prtkit.transfer import BakeOptions
>>> ball = trimesh.creation.icosphere(1, radius=0.5)
>>> path = pathlib.Path(tempfile.mkdtemp()) / "scene.glb"
>>> _ = path.write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
>>> ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=1), spheres=1, cache=False)
>>> ws = prepare_wavelet_fields(ps, WaveletFieldOptions(4, 96, shells=2, n_theta=3, n_phi=4), cache=False)
>>> rad, pos = shade_frame_wavelet(ps, ws, np.ones((3, 96)), 0.0, terms=96)  # alone, under radiance 1
>>> bool(np.allclose(rad, 0.8, atol=0.02))  # its albedo 0.8 (the mean texel radiance light 1)
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import sparse

from ... import wavelet
from ...errors import InputError, OutputError, ParameterError
from ...io.atomic import atomic_write_bytes
from ...lights import load_environment
from ...lights.wavelet import is_wavelet_light, load_wavelet_light, project_wavelet
from ...progress import progress
from ...relight.wavelet_field import resample_cubes, shade_visible, wavelet_visibility
from ...transfer import BakeOptions
from ...transfer.wavelet import bake_wavelet
from ...transfer.wavelet_field import WaveletFieldOptions, WaveletOcclusionField, bake_wavelet_field
from .clip import Frames, object_poses, read_cache, scene_faces, shade_frames
from .scene import PreparedScene
from .wavelet_field_cache import (
    OtherVersion,
    load_wavelet_fields_cache,
    wavelet_field_error,
    wavelet_field_key,
    wavelet_fields_cache_path,
    wavelet_fields_npz,
)
from .wavelet_params import DEFAULT_FIELD_TERMS, DEFAULT_LIGHT_TERMS, DEFAULT_WAVELET_CUBE_SIZE, WAVELET_MODES

#: Bits of the receivers' transfer (not stored: fine quantisation costs nothing here).
TRANSFER_BITS = 16


@dataclass
class WaveletScene:
    """What :func:`prepare_wavelet_fields` adds to a prepared scene: per object (node order) its field (None: casts
    no shadow) and its transfer's Haar rows (V, 6 N^2) (scipy CSR, white), the cube size, and statistics."""

    fields: list[WaveletOcclusionField | None]
    transfers: list[sparse.csr_matrix]
    size: int
    stats: dict = field(default_factory=dict)


def default_options(cube_size: int | None = None, field_terms: int | None = None) -> WaveletFieldOptions:
    """The field options of ``prtkit animate --basis wavelet``: the given cube size and terms or the defaults.

    >>> default_options().cube_size, default_options(8).terms  # at N 8 at most 6 N^2 = 384 terms
    (16, 128)
    """
    n = DEFAULT_WAVELET_CUBE_SIZE if cube_size is None else cube_size
    k = min(DEFAULT_FIELD_TERMS, 6 * n * n) if field_terms is None and isinstance(n, int) else field_terms
    return WaveletFieldOptions(n, DEFAULT_FIELD_TERMS if k is None else k).check()


def _transfer_rows(t: wavelet.SparseTransfer) -> sparse.csr_matrix:
    """The dequantised Haar rows (V, 6 N^2) of a one-channel sparse transfer, as CSR."""
    vals = t.values.astype(np.float64) * t.step[t.rows].astype(np.float64)
    csc = sparse.csc_matrix((vals, t.rows.astype(np.int64), t.indptr), shape=(t.n_vertices, t.n_coefficients))
    return csc.tocsr()


def _load_cache(p: Path) -> dict:
    # Every option set's fields are read: each key names its options, so a look-up finds only its own and a
    # rewrite keeps the others (alternating --cube-size 8 and 16 re-bakes neither).
    return read_cache(p, load_wavelet_fields_cache, OtherVersion, "wavelet shadow fields")


def prepare_wavelet_fields(
    prepared: PreparedScene,
    options: WaveletFieldOptions | None = None,
    mode: str = "shadowed",
    cache: bool = True,
    seed: int = 0,
    threads: int | None = None,
    quiet: bool = True,
) -> WaveletScene:
    """Each object's wavelet field and wavelet transfer (cube size ``options.cube_size``).

    mode : the receivers' own transfer, ``unshadowed`` or ``shadowed`` (self-shadowing; default); with
    ``cache`` the fields are read from and written to ``<scene>.wfields.npz``; ``stats["fields"]`` says hit,
    miss or not written, ``stats["field_errors"]`` each field's look-up error by key.  ParameterError naming
    ``mode`` for another mode.
    """
    opt = (options or default_options()).check()
    if mode not in WAVELET_MODES:
        raise ParameterError("mode", f"the wavelet shadow fields take {' or '.join(WAVELET_MODES)}, got {mode!r}")
    cp = wavelet_fields_cache_path(prepared.scene.path)
    stored = _load_cache(cp) if cache else {}
    keys = [wavelet_field_key(o.mesh, opt) if o.spheres is not None else None for o in prepared.objects]
    wanted = {k: o.mesh for k, o in zip(keys, prepared.objects) if k is not None}
    have = {k: stored[k][0] for k in wanted if k in stored}
    errors = {k: e for k, (_, e) in stored.items() if e is not None}
    todo = [k for k in wanted if k not in have]
    stats: dict = {}
    with progress(len(todo), "bake wavelet shadow fields", unit="field", quiet=quiet or not todo) as bar:
        for k in todo:
            mesh = wanted[k]
            have[k] = bake_wavelet_field(mesh.positions, mesh.faces, opt, threads=threads)
            errors[k] = wavelet_field_error(mesh.positions, mesh.faces, have[k], opt, threads=threads)
            bar.update(1)
    stats["fields"] = "miss" if todo else "hit"
    stats["field_errors"] = {k: errors.get(k) for k in wanted}
    if cache and todo:
        try:
            atomic_write_bytes(cp, wavelet_fields_npz({**{k: f for k, (f, _) in stored.items()}, **have}, errors))
        except OutputError:
            stats["fields"] = "not written"
    bake_opt = BakeOptions(mode=mode, seed=seed, quiet=True, threads=threads)
    transfers: dict[int, sparse.csr_matrix] = {}
    with progress(len(prepared.objects), "bake wavelet transfer", unit="mesh", quiet=quiet) as bar:
        for o in prepared.objects:
            if id(o.mesh) not in transfers:
                t = bake_wavelet(o.mesh, opt.cube_size, bake_opt, bits=TRANSFER_BITS, albedo=1.0).transfer
                transfers[id(o.mesh)] = _transfer_rows(t)
            bar.update(1)
    fields = [have[k] if k is not None else None for k in keys]
    return WaveletScene(fields, [transfers[id(o.mesh)] for o in prepared.objects], opt.cube_size, stats)


def light_cube(path, size: int) -> np.ndarray:
    """The distant light's mean radiance per texel (3, 6 N^2) at cube size ``size``, from an environment map (or
    a folder / pattern of faces) resampled area-weighted (:func:`prtkit.lights.wavelet.project_wavelet`) or a
    wavelet light ``.npz`` of that cube size (its kept terms, inverse-transformed).  InputError naming the file
    for a light JSON (SH: no sharp light in it), another cube size, or a missing file."""
    p = Path(path)
    n = wavelet.check_cube_size(size)
    if p.suffix.lower() == ".json":
        raise InputError(p, "is an SH light; the wavelet shadow fields need an environment map or a wavelet light .npz")
    if p.suffix.lower() == ".npz":
        if not is_wavelet_light(p):
            raise InputError(p, "is not a wavelet light (project an environment map with basis wavelet to make one)")
        sl = load_wavelet_light(p)
        if sl.size != n:
            raise InputError(
                p,
                f"light has cube size {sl.size}, the fields {n}; re-project the light at cube size {n} (basis wavelet)",
            )
        coeffs = sl.dense()
    else:
        if "{face}" not in str(p) and not p.exists():
            raise InputError(p, "no such file")
        coeffs = project_wavelet(load_environment(p), n).coeffs
    cube: np.ndarray = wavelet.wavelet_to_cube(coeffs, n).reshape(3, -1)
    return cube


def receiver_light(cube: np.ndarray, rotation: np.ndarray, size: int, terms: int) -> np.ndarray:
    """The K-term light (3, 6 N^2) Haar coefficients (zero outside its terms) seen in a receiver's frame turned by
    R from the world: L_i(w) = L(R w), resampled (the identity keeps the cube), area-weighted top K.

    >>> c = np.ones((3, 24))
    >>> receiver_light(c, np.eye(3), 2, 6).round(6)[0, ::4].tolist()  # a constant light: each face's phi, N = 2
    [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
    """
    n = wavelet.check_cube_size(size)
    r = np.asarray(rotation, dtype=np.float64)
    if np.array_equal(r, np.eye(3)):
        turned = np.asarray(cube, dtype=np.float64)
    else:  # texel w of the receiver's frame reads the world light at R w = (R^T)^T w
        turned = resample_cubes(np.asarray(cube, dtype=np.float64), np.broadcast_to(r.T, (3, 3, 3)), n)
    coeffs = wavelet.cube_to_wavelet(turned.reshape(3, 6, n, n))
    idx, val = wavelet.top_k(coeffs, terms, "area")
    out = np.zeros_like(coeffs)
    out[:, idx] = val.T
    return out


def shade_frame_wavelet(
    prepared: PreparedScene,
    ws: WaveletScene,
    cube: np.ndarray,
    t: float,
    terms: int = DEFAULT_LIGHT_TERMS,
    lights: list | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (V, 3) and world positions (V, 3) at time ``t`` under the world light ``cube`` (3, 6 N^2) (mean
    radiance per texel, :func:`light_cube`) with ``terms`` light terms (1..6 N^2) per receiver frame.

    lights : local lights, as :func:`~prtkit.kinds.dynamic.fields.shade_frame_fields` takes them: None (the
    scene's own) or [] (none); the wavelet path shades none, so ParameterError naming ``lights`` for a scene
    with point or spot lights unless ``lights=[]``, and for any given."""
    n = ws.size
    wavelet.check_terms(terms, n)
    if len(ws.fields) != len(prepared.objects):
        raise ValueError(f"ws: expected one field per object ({len(prepared.objects)}), got {len(ws.fields)}")
    count = len(prepared.scene.lights) if lights is None else len(lights)
    if count:
        raise ParameterError(
            "lights", f"the wavelet shadow fields shade a distant light only, not {count} point or spot lights"
        )
    placed = object_poses(prepared, t)
    rad, pos = [], []
    for i, (o, (rot, trans, scale)) in enumerate(zip(prepared.objects, placed)):
        pts = o.mesh.positions
        blockers = []
        for j, (f, (rj, tj, sj)) in enumerate(zip(ws.fields, placed)):
            if j != i and f is not None:  # blocker j in receiver i's frame: x_i = R_i^T (R_j s_j p + t_j - t_i) / s_i
                blockers.append((f, rot.T @ rj, (tj - trans) @ rot / scale, sj / scale))
        vis = np.ones((len(pts), 6 * n * n))
        if blockers:  # the vertex normals: a blocker below a vertex's horizon is skipped there (exact)
            vis = wavelet_visibility(pts, blockers, n, normals=o.mesh.normals)
        light = receiver_light(cube, rot, n, terms)
        b = shade_visible(light, vis, ws.transfers[i], n)
        if o.albedo is not None:
            b = b * o.albedo
        rad.append(b)
        pos.append(pts * scale @ rot.T + trans)
    return np.vstack(rad), np.vstack(pos)


def animate_wavelet_fields(
    prepared: PreparedScene,
    ws: WaveletScene,
    cube: np.ndarray,
    times,
    terms: int = DEFAULT_LIGHT_TERMS,
    lights: list | None = None,
    quiet: bool = True,
) -> Frames:
    """Shade every time in ``times`` (F,) with wavelet shadow fields: :class:`~prtkit.kinds.dynamic.clip.Frames`."""
    shade = lambda t: shade_frame_wavelet(prepared, ws, cube, t, terms, lights)  # noqa: E731
    return shade_frames(times, shade, scene_faces(prepared), quiet)


__all__ = [
    "TRANSFER_BITS",
    "WaveletScene",
    "animate_wavelet_fields",
    "default_options",
    "light_cube",
    "prepare_wavelet_fields",
    "receiver_light",
    "shade_frame_wavelet",
]
