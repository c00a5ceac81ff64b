"""Local, deformable PRT bakes (Sloan, Luna & Snyder 2005): a diffuse bake fitted with zonal lobes per vertex.

:func:`fit_ldprt` expresses each vertex's SH transfer in its local frame
(normal + a tangent that deforms with the mesh, :mod:`prtkit.geometry.tangents`)
and fits N lobes (:func:`prtkit.sh.fit_zonal`); :func:`relight_ldprt_bake`
relights any pose of the same mesh (same vertices, same order) by rotating
the lobes with the pose's frames.  The ``.npz`` layout (``basis`` "ldprt")
is in docs/format-bake.md and docs/ldprt.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import InputError, ParameterError, PrtkitError
from ...geometry.tangents import edge_frames, frames_from_tangents, uv_tangents, vertex_frames
from ...io.atomic import atomic_path
from ...io.npz import NpzReader, deterministic_npz
from ...progress import progress
from ...relight.ldprt import ldprt_transfer, relight_ldprt
from ...sh import FIT_ITERATIONS, MAX_LOBES, MAX_ORDER, fit_zonal, order_of, rotation_matrix
from ..common.members import read_mesh, read_meta, read_numeric, require
from ..common.mesh import check_mesh_members
from ..common.meta import CONVENTION
from ..sh.model import Bake, is_matrix_bake

BASIS_LDPRT = "ldprt"
LDPRT_FORMAT = "prtkit-ldprt-bake"
LDPRT_VERSION = 1
#: Transfer modes whose vectors LDPRT fits (diffuse: a glossy bake's matrices are refused).
LDPRT_MODES = ("unshadowed", "shadowed", "interreflected", "subsurface")


@dataclass
class LdprtBake:
    """A mesh (rest pose) with N zonal lobes per vertex and colour channel.

    positions (V, 3), normals (V, 3), faces (F, 3) of the rest pose;
    ``axes`` (V, N, 3) float32 unit lobe axes in each vertex's local frame
    (x tangent, y normal, z bitangent); ``coeffs`` (V, C, N, order) float32
    per-band coefficients z_l (Sloan 2005 eq. 4); ``neighbours`` (V,) int32
    the vertex whose edge gives the tangent (-1: the fallback axis).  ``meta``
    holds the source bake's metadata and the fit's error.

    Examples
    --------
    >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.ones((3, 1, 1, 2))  # one lobe along each normal, order 2
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "unshadowed")
    >>> b.n_vertices, b.channels, b.lobes, b.basis
    (3, 1, 1, 'ldprt')
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    axes: np.ndarray
    coeffs: np.ndarray
    neighbours: np.ndarray
    order: int
    mode: str
    meta: dict = field(default_factory=dict)
    #: (V, 2) texture coordinates when the tangents follow u (``meta["frame"] == "uv"``); None: neighbour edges.
    uvs: np.ndarray | None = None

    basis = BASIS_LDPRT

    @property
    def n_vertices(self) -> int:
        """Vertices V of the rest pose.

        Examples
        --------
        >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
        >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 2)), np.full(3, -1), 2, "x")
        >>> b.n_vertices
        3
        """
        return int(self.positions.shape[0])

    @property
    def channels(self) -> int:
        """Colour channels C of the lobes' coefficients (1 or 3).

        Examples
        --------
        >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
        >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 3, 1, 2)), np.full(3, -1), 2, "x")
        >>> b.channels
        3
        """
        return int(self.coeffs.shape[1])

    @property
    def lobes(self) -> int:
        """Zonal lobes N per vertex.

        Examples
        --------
        >>> ax = np.tile([0, 1.0, 0], (3, 2, 1))
        >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 2, 2)), np.full(3, -1), 2, "x")
        >>> b.lobes
        2
        """
        return int(self.axes.shape[1])


def validate_ldprt(b: LdprtBake, path="bake") -> LdprtBake:
    """Check shapes and values; InputError naming ``path``.

    Examples
    --------
    >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.ones((3, 1, 1, 2))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "unshadowed")
    >>> validate_ldprt(b) is b
    True
    >>> b.axes = 2 * ax
    >>> validate_ldprt(b, "l.npz")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: l.npz: ldprt_axes must be unit vectors
    """
    v = check_mesh_members(b.positions, b.normals, b.faces, path)
    if not isinstance(b.order, (int, np.integer)) or not 1 <= b.order <= MAX_ORDER:
        raise InputError(path, f"order must be 1..{MAX_ORDER}, got {b.order!r}")
    n = b.axes.shape[1] if b.axes.ndim == 3 else -1
    if b.axes.shape != (v, n, 3) or not 1 <= n <= MAX_LOBES:
        raise InputError(path, f"ldprt_axes has shape {b.axes.shape}, expected ({v}, 1..{MAX_LOBES}, 3)")
    if b.coeffs.ndim != 4 or b.coeffs.shape[0] != v or b.coeffs.shape[1] not in (1, 3):
        raise InputError(path, f"ldprt_coeffs has shape {b.coeffs.shape}, expected ({v}, 1|3, {n}, {b.order})")
    if b.coeffs.shape[2:] != (n, b.order):
        raise InputError(path, f"ldprt_coeffs has shape {b.coeffs.shape}, expected ({v}, 1|3, {n}, {b.order})")
    if b.neighbours.shape != (v,) or (v and (b.neighbours.min() < -1 or b.neighbours.max() >= v)):
        raise InputError(path, f"ldprt_neighbours must be ({v},) vertex indices or -1")
    for name, a in (("axes", b.axes), ("coeffs", b.coeffs)):
        if not np.all(np.isfinite(a)):
            raise InputError(path, f"{name} contain NaN or Inf")
    if np.any(np.abs(np.linalg.norm(b.axes, axis=-1) - 1) > 1e-3):
        raise InputError(path, "ldprt_axes must be unit vectors")
    if not isinstance(b.meta, dict):
        raise InputError(path, "metadata must be a dict (a JSON object)")
    if b.uvs is not None and (b.uvs.shape != (v, 2) or not np.all(np.isfinite(b.uvs))):
        raise InputError(path, f"ldprt_uvs must be ({v}, 2) finite texture coordinates, got {b.uvs.shape}")
    # The lobes were fitted in frames from the uvs ("uv") or the neighbour edges ("edge"): relit in the other
    # frames they would be turned wrongly, so the file's frame and what it holds must agree.
    frame = b.meta.get("frame")
    if frame == "uv" and b.uvs is None:
        raise InputError(path, "its lobes follow texture coordinates (frame 'uv') but it holds none (ldprt_uvs)")
    if frame == "edge" and b.uvs is not None:
        raise InputError(path, "its lobes follow neighbour edges (frame 'edge') but it holds texture coordinates")
    if frame not in (None, "uv", "edge"):
        raise InputError(path, f"unknown frame {frame!r} (expected 'uv' or 'edge')")
    return b


def local_transfer(transfer: np.ndarray, frames: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """Transfer (V, C, n^2) re-expressed in the local frames (V, 3, 3): T_local = M(F^T) T (Ivanic rotation).

    Examples
    --------
    A frame's columns are the tangent, the normal (local y) and the bitangent: with the normal along +X,
    transfer on prtkit's x function (band 1: x, y, z) becomes transfer on the local y function.

    >>> t = np.zeros((1, 1, 4)); t[0, 0, 1] = 1.0
    >>> frame = np.array([[0, 1.0, 0], [-1, 0, 0], [0, 0, 1]])  # columns (0, -1, 0), (1, 0, 0), (0, 0, 1)
    >>> np.round(local_transfer(t, frame[None]), 6).tolist()
    [[[0.0, 0.0, 1.0, 0.0]]]
    """
    t = np.asarray(transfer, np.float64)
    order = order_of(t.shape[2])
    out = np.empty_like(t)
    ft = np.swapaxes(frames, 1, 2)
    for s in range(0, len(t), chunk):
        m = rotation_matrix(ft[s : s + chunk], order)
        out[s : s + chunk] = np.einsum("vij,vcj->vci", m, t[s : s + chunk])
    return out


def fit_ldprt(
    bake: Bake,
    lobes: int,
    *,
    uvs: np.ndarray | None = None,
    set_name: str | None = None,
    iterations: int = FIT_ITERATIONS,
    quiet: bool = True,
) -> LdprtBake:
    """Fit a diffuse bake's transfer with ``lobes`` zonal lobes per vertex, in local frames.

    bake : a diffuse SH bake (unshadowed, shadowed, interreflected or subsurface); a glossy
        bake (transfer matrices) is refused.
    lobes : 1 .. MAX_LOBES (4).
    uvs : (V, 2) texture coordinates for the tangents (default: fixed neighbour edges).
    iterations : L-BFGS-B iterations per added lobe (:func:`prtkit.sh.fit_zonal`).

    ``meta["fit"]`` records the relative RMS error over the mesh, the largest
    per-vertex relative error and the same for the normal-aligned single lobe.

    Examples
    --------
    Unshadowed transfer is symmetric about the normal: one lobe fits it exactly (its closed-form start is exact).

    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.sh.build import BakeOptions, bake_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> lb = fit_ldprt(bake_mesh(quad, BakeOptions(mode="unshadowed", order=3)), 1, iterations=0)
    >>> lb.coeffs.shape, lb.meta["fit"]["relative_rms"] < 1e-6
    ((4, 1, 1, 3), True)
    """
    if is_matrix_bake(bake):
        raise PrtkitError(
            "a glossy bake (transfer matrices) cannot be fitted with zonal lobes; "
            f"LDPRT takes diffuse bakes: {', '.join(LDPRT_MODES)}"
        )
    if bake.mode not in LDPRT_MODES:
        raise PrtkitError(f"LDPRT takes diffuse bakes ({', '.join(LDPRT_MODES)}), not mode {bake.mode!r}")
    if isinstance(lobes, bool) or not isinstance(lobes, (int, np.integer)) or not 1 <= lobes <= MAX_LOBES:
        raise ParameterError("lobes", f"must be 1..{MAX_LOBES}, got {lobes!r}")
    transfer = bake.transfer_set(set_name)
    frames, nb = vertex_frames(bake.positions, bake.normals, bake.faces, uvs=uvs)
    loc = local_transfer(transfer, frames)  # (V, C, n2)
    f = np.moveaxis(loc, 1, -1)  # (V, n2, C)
    v = bake.n_vertices
    with progress(v * lobes, "fit lobes", unit="vertex", quiet=quiet) as bar:
        fit = fit_zonal(f, int(lobes), iterations=iterations, callback=bar.update)
    energy = fit.energy
    rel = np.sqrt(fit.error / np.where(energy > 0, energy, 1.0))
    meta = {
        "basis": BASIS_LDPRT,
        "lobes": int(lobes),
        "frame": "uv" if uvs is not None else "edge",
        "source_mode": bake.mode,
        "source_meta": bake.meta,
        "fit": {"relative_rms": round(fit.relative_rms, 8), "max_vertex_relative": round(float(rel.max()), 8)},
    }
    if "max_distance" in bake.meta:
        meta["max_distance"] = bake.meta["max_distance"]
    neighbours = np.full(v, -1, np.int32) if nb is None else nb.astype(np.int32)
    return LdprtBake(
        bake.positions.copy(),
        bake.normals.copy(),
        bake.faces.copy(),
        fit.axes.astype(np.float32),
        np.moveaxis(fit.coeffs, -1, 1).astype(np.float32),
        neighbours,
        int(bake.order),
        bake.mode,
        meta,
        None if uvs is None else np.asarray(uvs, np.float64),
    )


def pose_frames(b: LdprtBake, positions=None, normals=None, path="pose") -> np.ndarray:
    """Frames (V, 3, 3) of a pose of the bake's mesh (default: the rest pose), from its stored neighbour edges.

    A pose with another vertex count is refused (InputError naming ``path``).

    Examples
    --------
    Each frame is orthonormal, its columns the tangent, the normal and the bitangent:

    >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.ones((3, 1, 1, 2))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "unshadowed")
    >>> f = pose_frames(b)
    >>> f.shape, bool(np.allclose(f @ np.swapaxes(f, 1, 2), np.eye(3)))
    ((3, 3, 3), True)
    >>> pose_frames(b, positions=np.zeros((4, 3)), path="walk.npz")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: walk.npz: has 4 vertices, the LDPRT bake 3: a pose needs the same vertices in order
    """
    p = b.positions if positions is None else np.asarray(positions, np.float64)
    n = b.normals if normals is None else np.asarray(normals, np.float64)
    if p.shape != b.positions.shape or n.shape != b.positions.shape:
        raise InputError(
            path, f"has {len(p)} vertices, the LDPRT bake {b.n_vertices}: a pose needs the same vertices in order"
        )
    if b.uvs is not None:
        return frames_from_tangents(n, uv_tangents(p, b.faces, b.uvs))
    return edge_frames(p, n, b.neighbours)


def relight_ldprt_bake(b: LdprtBake, light, positions=None, normals=None, path="pose") -> np.ndarray:
    """Exit radiance (V, 3) float32 of a pose of an LDPRT bake under an SH light (order**2, 3).

    Examples
    --------
    In the rest pose the lobes relight as the SH bake they were fitted to:

    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.sh.build import BakeOptions, bake_mesh
    >>> from prtkit.lights import directional
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> sh = bake_mesh(quad, BakeOptions(mode="unshadowed", order=3))
    >>> L = directional([0.3, 1.0, 0.2], order=3)
    >>> bool(np.allclose(relight_ldprt_bake(fit_ldprt(sh, 1, iterations=0), L), (sh.transfer[:, 0] @ L), atol=1e-4))
    True
    """
    return relight_ldprt(pose_frames(b, positions, normals, path), b.axes, b.coeffs, light)


def ldprt_as_bake(b: LdprtBake, positions=None, normals=None, path="pose") -> Bake:
    """The posed lobes as an ordinary SH Bake (global-frame transfer vectors), e.g. to render or compare.

    Examples
    --------
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.sh.build import BakeOptions, bake_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> sh = bake_mesh(quad, BakeOptions(mode="unshadowed", order=3))
    >>> back = ldprt_as_bake(fit_ldprt(sh, 1, iterations=0))
    >>> type(back).__name__, bool(np.allclose(back.transfer, sh.transfer, atol=1e-5))
    ('Bake', True)
    """
    p = b.positions if positions is None else np.asarray(positions, np.float64)
    n = b.normals if normals is None else np.asarray(normals, np.float64)
    t = ldprt_transfer(pose_frames(b, p, n, path), b.axes, b.coeffs).astype(np.float32)
    return Bake(p, n, b.faces, t, b.order, b.mode, {b.mode: t}, dict(b.meta))


def save_ldprt_npz(path, b: LdprtBake) -> None:
    """Write an LDPRT bake as .npz, atomically and deterministically (layout: docs/format-bake.md).

    Examples
    --------
    >>> import tempfile
    >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.ones((3, 1, 1, 2))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_npz(Path(d) / "a.npz", b)
    ...     save_ldprt_npz(Path(d) / "b.npz", b)
    ...     (Path(d) / "a.npz").read_bytes() == (Path(d) / "b.npz").read_bytes(), is_ldprt_npz(Path(d) / "a.npz")
    (True, True)
    """
    validate_ldprt(b, path)
    arrays = {
        "format": np.array(LDPRT_FORMAT),
        "version": np.array(LDPRT_VERSION),
        "basis": np.array(BASIS_LDPRT),
        "convention": np.array(CONVENTION),
        "positions": b.positions.astype(np.float32),
        "normals": b.normals.astype(np.float32),
        "faces": b.faces.astype(np.uint32),
        "order": np.array(b.order),
        "mode": np.array(b.mode),
        "meta": np.array(json.dumps({**b.meta, "basis": BASIS_LDPRT}, sort_keys=True)),
        "ldprt_axes": b.axes.astype(np.float32),
        "ldprt_coeffs": b.coeffs.astype(np.float32),
        "ldprt_neighbours": b.neighbours.astype(np.int32),
    }
    if b.uvs is not None:
        arrays["ldprt_uvs"] = b.uvs.astype(np.float32)
    data = deterministic_npz(arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def is_ldprt_npz(path) -> bool:
    """True when ``path`` is an .npz whose ``basis`` is "ldprt" (False for other files, never raises on them).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     np.savez(Path(d) / "other.npz", basis=np.array("sh"))
    ...     is_ldprt_npz(Path(d) / "other.npz"), is_ldprt_npz(Path(d) / "missing.npz")
    (False, False)
    """
    p = Path(path)
    if p.suffix.lower() != ".npz" or not p.is_file():
        return False
    try:
        with NpzReader(p) as z:
            return "basis" in z and str(z.read_scalar("basis", "U", "a text")) == BASIS_LDPRT
    except InputError:
        return False


_REQUIRED = ("positions", "normals", "faces", "order", "mode", "ldprt_axes", "ldprt_coeffs", "ldprt_neighbours")


def load_ldprt_npz(path) -> LdprtBake:
    """Read an LDPRT .npz; one-line InputError naming the file when it is not a valid one.

    Examples
    --------
    >>> import tempfile
    >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.arange(6.0).reshape(3, 1, 1, 2)
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "shadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_npz(Path(d) / "l.npz", b)
    ...     back = load_ldprt_npz(Path(d) / "l.npz")
    >>> bool(np.array_equal(back.coeffs, z)), back.mode, back.meta["basis"]
    (True, 'shadowed', 'ldprt')
    """
    p = Path(path)
    with NpzReader(p) as z:
        require(z, p, _REQUIRED, "LDPRT bake")
        convention = z.read_scalar("convention", "U", "a text") if "convention" in z else "unknown"
        if convention != CONVENTION:
            raise InputError(p, f"unknown SH convention {convention!r} (expected {CONVENTION!r})")
        order = int(z.read_scalar("order", "iu", "an integer"))
        mode = str(z.read_scalar("mode", "U", "a text"))
        meta = read_meta(z, p)
        positions, normals, faces, v = read_mesh(z, p)
        axes = read_numeric(z, "ldprt_axes", "f", p, rows=v)
        coeffs = read_numeric(z, "ldprt_coeffs", "f", p, rows=v)
        nb = read_numeric(z, "ldprt_neighbours", "i", p, rows=v)
        uvs = read_numeric(z, "ldprt_uvs", "f", p, rows=v) if "ldprt_uvs" in z else None
    b = LdprtBake(
        positions.astype(np.float64),
        normals.astype(np.float64),
        faces.astype(np.int64),
        axes.astype(np.float32),
        coeffs.astype(np.float32),
        nb.astype(np.int32),
        order,
        mode,
        meta,
        None if uvs is None else uvs.astype(np.float64),
    )
    return validate_ldprt(b, p)
