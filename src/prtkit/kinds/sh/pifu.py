"""PIFu's PRT files: ``bounce/bounce0.txt`` and ``bounce/face.npy`` (PIFu, PIFuHD, ICON, the THuman tools).

PIFu's ``apps/prt_util.py`` (shunsukesaito/PIFu) bakes, for every vertex of the mesh as it is loaded
(``trimesh.load(mesh_path, process=False)``: no rotation, no axis change), the shadowed diffuse transfer

    PRT_k = 4 pi / N  sum_r  [n . w_r > 0] [ray not blocked] (n . w_r) P_k(w_r)

over N = n * n (n = 40) directions drawn uniformly on the whole sphere (back-facing ones count zero),
rays starting ``1e-3 * min(bounding box extents)`` along the normal; it writes the rows with
``np.savetxt(..., fmt='%.8f')`` and the faces of that mesh with ``np.save``.  Its renderer
(``lib/renderer/gl/data/prt.fs``) shades with ``sum_k PRT_k SHCoeffs[k]`` and multiplies by the texture:
the transfer holds no albedo and no 1/pi (it is irradiance).

PIFu's nine functions P_k, written out from its ``SphericalHarmonic`` (Condon-Shortley phase in its
``AssociatedLegendre``, polar axis z, evaluated at the angles of ``sampleSphericalDirections``, whose
direction is ``(-sin t cos p, -sin t sin p, cos t)``: the two signs cancel the phase), are the z-up
"graphics" basis of the mesh's own x, y, z:

    0.282095, 0.488603 (y, z, x), 1.092548 (xy, yz), 0.315392 (3z^2 - 1), 1.092548 xz, 0.546274 (x^2 - y^2)

prtkit's basis (docs/conventions.md) is the same family about +Y, so P = M Y band by band with the
orthogonal :data:`PIFU_FROM_PRTKIT` (bands 0 and 1 and four functions of band 2 are a permutation;
``3z^2 - 1`` and ``x^2 - y^2`` mix prtkit's ``3y^2 - 1`` and ``z^2 - x^2``).  As prtkit's diffuse transfer
is ``albedo / pi`` times the same integral in prtkit's basis, a bake with albedo 1 gives PIFu's rows as
``pi * M T`` (:func:`to_pifu`), and PIFu's light coefficients of a light are ``M L`` (:func:`light_to_pifu`):
PIFu's shading is then pi times prtkit's exit radiance (``sum_k PRT_k (M L)_k = pi T . L``).
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from ...errors import OutputError, ParameterError
from ...io.atomic import atomic_write_bytes, check_outputs, check_writable
from .model import Bake, is_matrix_bake

#: The SH order of PIFu's files (bands 0..2, nine coefficients).
PIFU_ORDER = 3
#: The transfer PIFu's ``bounce0.txt`` holds (direct light, self-shadowed; "bounce 0").
PIFU_MODE = "shadowed"
#: Rays per vertex of PIFu's ``computePRT`` (``-n 40``: 40 * 40 uniform directions on the sphere).
PIFU_RAYS = 1600
#: The folder PIFu reads beside its mesh, and its two files.
BOUNCE_DIR = "bounce"
BOUNCE0 = "bounce0.txt"
FACES = "face.npy"
#: ``np.savetxt``'s format of PIFu's ``bounce0.txt``.
BOUNCE0_FMT = "%.8f"

_H = 0.5
_R = math.sqrt(3.0) / 2.0
#: PIFu's basis from prtkit's, order 3: P_k(w) = sum_j PIFU_FROM_PRTKIT[k, j] Y_j(w) for every unit w
#: (the same x, y, z).  Orthogonal: its transpose maps PIFu's coefficients back to prtkit's.
PIFU_FROM_PRTKIT = np.array(
    [
        # Y0  Y1   Y2   Y3   Y4   Y5   Y6   Y7   Y8      prtkit: 1, x, y, z, xz, xy, 3y^2-1, yz, z^2-x^2
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # P0: 1
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # P1: y
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # P2: z
        [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # P3: x
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],  # P4: xy
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],  # P5: yz
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -_H, 0.0, _R],  # P6: 3z^2-1 = -(3y^2-1)/2 + 3/2 (z^2-x^2)
        [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],  # P7: xz
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -_R, 0.0, -_H],  # P8: x^2-y^2 = -(3y^2-1)/2 - (z^2-x^2)/2
    ]
)
PIFU_FROM_PRTKIT.setflags(write=False)


def to_pifu(transfer) -> np.ndarray:
    """PIFu's ``bounce0.txt`` rows (V, 9) float64 of prtkit diffuse transfer with albedo 1.

    transfer : (V, 9) or (V, 1, 9): order-3 transfer vectors in prtkit's basis (docs/conventions.md),
        of one channel, baked with albedo 1 (``Bake.transfer`` of ``bake_mesh(..., albedo=1.0)``).
        Anything else is a ParameterError naming ``transfer``.

    Returns ``pi * transfer @ PIFU_FROM_PRTKIT.T``: the same vertices in the same order, in PIFu's basis
    and scale (no 1/pi), so that ``to_pifu(T) @ light_to_pifu(L) == pi * T @ L`` for any prtkit light L.

    Examples
    --------
    A vertex open to the whole upper hemisphere about +Y (prtkit's unshadowed transfer, A_l Y(n) / pi)
    is, in PIFu's units, pi * 0.282095 = 0.886227 for band 0 and 2/3 pi 0.488603 = 1.023327 on
    PIFu's y function (its second), as PIFu's own ``computePRT`` would estimate it:

    >>> import numpy as np
    >>> from prtkit.sh import eval_basis
    >>> t = np.array([np.pi, 2 * np.pi / 3, 2 * np.pi / 3, 2 * np.pi / 3, *[np.pi / 4] * 5]) / np.pi
    >>> rows = to_pifu((t * eval_basis([0.0, 1.0, 0.0], 3))[None])
    >>> np.round(rows[0, :3], 6).tolist()
    [0.886227, 1.023327, 0.0]
    """
    t = np.asarray(transfer)
    if t.ndim == 3 and t.shape[1] == 1:
        t = t[:, 0]
    if t.ndim != 2 or t.shape[1] != PIFU_ORDER**2 or not np.issubdtype(t.dtype, np.number):
        raise ParameterError(
            "transfer",
            f"expected one channel of order-{PIFU_ORDER} transfer, shape (V, 9) or (V, 1, 9), got {t.shape}",
        )
    return math.pi * (t.astype(np.float64) @ PIFU_FROM_PRTKIT.T)


def light_to_pifu(light) -> np.ndarray:
    """PIFu's light coefficients (``SHCoeffs``, (9,) or (9, C)) of a prtkit SH light of order 3.

    light : (9,) or (9, C) radiance coefficients in prtkit's basis (``prtkit light``, ``project_environment``).
    Dotted with :func:`to_pifu`'s rows they give PIFu's shading, pi times prtkit's exit radiance.

    >>> import numpy as np
    >>> L = np.zeros(9); L[1] = 1.0  # prtkit's x function
    >>> light_to_pifu(L).tolist()  # PIFu's x function is its fourth
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """
    c = np.asarray(light, dtype=np.float64)
    if c.ndim not in (1, 2) or c.shape[0] != PIFU_ORDER**2:
        raise ParameterError("light", f"expected order-{PIFU_ORDER} SH coefficients (9,) or (9, C), got {c.shape}")
    return PIFU_FROM_PRTKIT @ c


def pifu_files(folder) -> tuple[Path, Path]:
    """``folder/bounce/bounce0.txt`` and ``folder/bounce/face.npy``: what PIFu reads for the mesh of ``folder``.

    Examples
    --------
    >>> [p.as_posix() for p in pifu_files("subject")]
    ['subject/bounce/bounce0.txt', 'subject/bounce/face.npy']
    """
    bounce = Path(folder) / BOUNCE_DIR
    return bounce / BOUNCE0, bounce / FACES


def pifu_written(folder) -> bool:
    """Whether both of PIFu's files of ``folder`` exist (a batch's ``skip_existing``).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     before = pifu_written(d)
    ...     for f in pifu_files(d):
    ...         f.parent.mkdir(exist_ok=True)
    ...         _ = f.write_bytes(b"")
    ...     print(before, pifu_written(d))
    False True
    """
    return all(p.is_file() for p in pifu_files(folder))


def check_pifu_outputs(folders, inputs=()) -> None:
    """Refuse, before any work, PIFu folders that cannot be written or whose files are inputs.

    Each folder may be missing (it is made, in a writable folder that exists) or a folder; its
    ``bounce/`` likewise; existing ``bounce0.txt`` / ``face.npy`` are replaced, unless one is an input
    (:func:`~prtkit.io.atomic.check_outputs`: symlinks and hard links resolved).  OutputError or
    PrtkitError naming the path.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "subject").write_text("a file, not a folder")
    ...     check_pifu_outputs([Path(d) / "new"])  # a missing folder in a writable one is fine
    ...     try:
    ...         check_pifu_outputs([Path(d) / "subject"])
    ...     except OutputError as exc:
    ...         print(exc.problem)
    cannot write PIFu's bounce/ files there: it exists and is not a folder
    """
    files: list[Path] = []
    for folder in map(Path, folders):
        bounce = folder / BOUNCE_DIR
        for d in (folder, bounce):
            if d.exists() and not d.is_dir():
                raise OutputError(d, "cannot write PIFu's bounce/ files there: it exists and is not a folder")
        if bounce.is_dir():
            files += pifu_files(folder)
        else:
            check_writable(bounce if folder.is_dir() else folder)
    check_outputs(files, inputs)


def check_pifu_bake(options, bake_args: dict | None = None, basis: str = "sh") -> dict:
    """Refuse (ParameterError naming the parameter) a bake PIFu's files cannot hold; the baker's arguments.

    options : the :class:`~prtkit.transfer.BakeOptions` (``order`` 3, ``mode`` shadowed, ``channels`` 1).
    bake_args : ``bake_mesh``'s keyword arguments: no glossy ``material``, no ``albedo`` but 1 (PIFu's renderer
        multiplies by its texture, so its transfer is baked with albedo 1, whatever the mesh's colours).
    ``options`` needs only ``order``, ``mode`` and ``channels`` (None: not checked).
    Returns ``bake_args`` with ``albedo=1.0``.

    Examples
    --------
    >>> from prtkit.transfer import BakeOptions
    >>> check_pifu_bake(BakeOptions(order=3, mode="shadowed"))
    {'albedo': 1.0}
    >>> check_pifu_bake(BakeOptions(order=4, mode="shadowed"))
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: order: PIFu's bounce0.txt holds SH order 3 (9 values), got 4
    """
    args = dict(bake_args or {})
    if basis != "sh":
        raise ParameterError("basis", f"PIFu's files hold SH transfer, not {basis}")
    if options is not None:
        if options.order != PIFU_ORDER:
            raise ParameterError(
                "order", f"PIFu's bounce0.txt holds SH order {PIFU_ORDER} (9 values), got {options.order}"
            )
        if options.mode != PIFU_MODE:
            raise ParameterError("mode", f"PIFu's bounce0.txt holds {PIFU_MODE} transfer, got {options.mode}")
        if options.channels != 1:
            raise ParameterError("channels", f"PIFu's bounce0.txt holds one channel, got {options.channels}")
    if args.get("material") is not None:
        raise ParameterError("material", "PIFu's bounce0.txt holds diffuse transfer vectors, not a glossy material")
    if args.get("albedo") is not None and not np.all(np.asarray(args["albedo"], dtype=float) == 1.0):
        raise ParameterError(
            "albedo", "PIFu's transfer holds no albedo (its renderer multiplies by the texture): leave it unset"
        )
    args["albedo"] = 1.0
    return args


def pifu_bytes(bake: Bake) -> tuple[bytes, bytes]:
    """The bytes of ``bounce0.txt`` (``np.savetxt(rows, fmt='%.8f')``) and of ``face.npy`` (int64) of ``bake``.

    ``bake``: an order-3, one-channel, diffuse ``shadowed`` bake with albedo 1 (:func:`check_pifu_bake`);
    anything else is a ParameterError naming what does not fit.

    Examples
    --------
    The text has one row of nine ``%.8f`` values per vertex; ``face.npy`` is an int64 array.

    >>> import io
    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.zeros((3, 1, 9)), 3, "shadowed")
    >>> text, faces = pifu_bytes(b)
    >>> text.splitlines()[0].split()[:2], np.load(io.BytesIO(faces)).dtype
    ([b'0.00000000', b'0.00000000'], dtype('int64'))
    """
    if is_matrix_bake(bake):
        raise ParameterError("material", "PIFu's bounce0.txt holds diffuse transfer vectors, not glossy matrices")
    if bake.order != PIFU_ORDER:
        raise ParameterError("order", f"PIFu's bounce0.txt holds SH order {PIFU_ORDER} (9 values), got {bake.order}")
    if bake.mode != PIFU_MODE:
        raise ParameterError("mode", f"PIFu's bounce0.txt holds {PIFU_MODE} transfer, got {bake.mode}")
    if bake.channels != 1:
        raise ParameterError("channels", f"PIFu's bounce0.txt holds one channel, got {bake.channels}")
    if (bake.meta or {}).get("albedo") == "mesh colours":
        raise ParameterError("albedo", "this bake holds the mesh's colours; PIFu's transfer is baked with albedo 1")
    text = io.StringIO()
    np.savetxt(text, to_pifu(bake.transfer), fmt=BOUNCE0_FMT)
    faces = io.BytesIO()
    np.save(faces, np.ascontiguousarray(bake.faces, dtype=np.int64))
    return text.getvalue().encode("ascii"), faces.getvalue()


def save_pifu(folder, bake: Bake) -> tuple[Path, Path]:
    """Write ``folder/bounce/bounce0.txt`` and ``folder/bounce/face.npy`` of ``bake``, each atomically.

    ``folder`` (one level) and its ``bounce/`` are made when missing.  Returns the two paths.
    The rows are the bake's vertices in order and ``face.npy`` its faces (crease-split vertices included:
    the faces index the rows, as PIFu's renderer reads them, ``prt[face_prt]``).

    Examples
    --------
    >>> import tempfile
    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.zeros((3, 1, 9)), 3, "shadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     rows, faces = save_pifu(Path(d) / "subject", b)
    ...     np.loadtxt(rows).shape, np.load(faces).tolist()
    ((3, 9), [[0, 1, 2]])
    """
    text, faces = pifu_bytes(bake)
    bounce0, face = pifu_files(folder)
    for d in (Path(folder), bounce0.parent):
        if not d.is_dir():
            try:
                d.mkdir()
            except OSError as exc:
                raise OutputError(d, f"cannot make the folder: {exc.strerror or exc}", exc.errno) from None
    atomic_write_bytes(bounce0, text)
    atomic_write_bytes(face, faces)
    return bounce0, face
