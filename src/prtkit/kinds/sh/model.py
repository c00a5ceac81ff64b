"""The bake: a mesh with per-vertex transfer, its metadata, and the checks every bake file passes.

One type for every bake in prtkit (docs/format-bake.md): diffuse transfer
vectors (V, C, order**2), glossy transfer matrices (V, C, order**2, order**2)
with ``meta["material"]`` (docs/glossy.md), and optionally the CPCA-compressed
form (docs/compression.md).  :func:`prtkit.kinds.sh.bake_mesh` makes one from a
mesh; :func:`prtkit.kinds.registry.load_bake` / :func:`prtkit.kinds.registry.save_bake` read and
write the ``.npz`` and ``.glb`` forms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...compress import CompressedTransfer
from ...errors import InputError, PrtkitError
from ...sh import MAX_ORDER
from ...transfer.material import GlossyMaterial

#: Names the SH convention of every prtkit file (docs/conventions.md).
from ..common.mesh import check_mesh_members
from ..common.meta import BAKE_SUFFIXES, CONVENTION, FORMAT, VERSION  # noqa: F401  (re-exported)


@dataclass
class Bake:
    """A baked mesh.

    positions (V, 3), normals (V, 3), faces (F, 3) int, transfer (V, C, order**2)
    float32 for ``mode``; ``sets`` maps mode names to further (V, C, order**2)
    arrays (always including ``mode`` itself).  ``meta`` holds the rest
    (bounces, rays, seed, albedo source ...).  A glossy bake holds transfer
    matrices (V, C, order**2, order**2) instead and ``meta["material"]``
    (:meth:`prtkit.transfer.GlossyMaterial.to_meta`; docs/glossy.md).

    Examples
    --------
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 3, 4)), 2, "unshadowed")
    >>> b.n_vertices, b.channels, b.glossy, b.transfer_set("unshadowed") is b.transfer
    (3, 3, False, True)
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    transfer: np.ndarray
    order: int
    mode: str
    sets: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    convention: str = CONVENTION
    #: Set for a file written by ``prtkit compress``: the CPCA form, which relighting uses directly;
    #: ``transfer`` then holds its decompression (for renderers that want plain vectors).
    compressed: CompressedTransfer | None = None
    #: Statistics of the baker that made it (rays, vertices traced ...); not written to files.
    stats: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def channels(self) -> int:
        """Colour channels C of the transfer (1 or 3).

        Examples
        --------
        >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
        >>> Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 3, 4)), 2, "unshadowed").channels
        3
        """
        return int(self.transfer.shape[1])

    @property
    def n_vertices(self) -> int:
        """Vertices V of the mesh (the transfer's first axis).

        Examples
        --------
        >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
        >>> Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "x").n_vertices
        3
        """
        return int(self.positions.shape[0])

    @property
    def glossy(self) -> bool:
        """True for transfer matrices (V, C, n^2, n^2) of a glossy material (docs/glossy.md).

        Examples
        --------
        >>> tri, n, f = np.zeros((3, 3)), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]])
        >>> Bake(tri, n, f, np.ones((3, 1, 4)), 2, "x").glossy, Bake(tri, n, f, np.ones((3, 1, 4, 4)), 2, "x").glossy
        (False, True)
        """
        return is_matrix_bake(self)

    def transfer_set(self, name: str | None = None) -> np.ndarray:
        """The transfer set ``name`` (None or the bake's mode: ``transfer``); PrtkitError naming those held otherwise.

        Examples
        --------
        >>> tri, n, f = np.zeros((3, 3)), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]])
        >>> b = Bake(tri, n, f, np.ones((3, 1, 4)), 2, "shadowed", {"shadowed": np.ones((3, 1, 4))})
        >>> b.transfer_set("interreflected")
        Traceback (most recent call last):
        ...
        prtkit.errors.PrtkitError: transfer set 'interreflected' is not in this bake (it holds: shadowed)
        """
        if name is None or name == self.mode:
            return self.transfer
        if name not in self.sets:
            raise PrtkitError(f"transfer set {name!r} is not in this bake (it holds: {', '.join(self.sets)})")
        return self.sets[name]


def is_matrix_bake(bake: Bake) -> bool:
    """True for glossy bakes: transfer matrices (V, C, n^2, n^2) with ``meta["material"]`` (docs/glossy.md).

    Examples
    --------
    >>> tri, n, f = np.zeros((3, 3)), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]])
    >>> is_matrix_bake(Bake(tri, n, f, np.ones((3, 1, 4)), 2, "unshadowed"))
    False
    >>> is_matrix_bake(Bake(tri, n, f, np.ones((3, 1, 4, 4)), 2, "unshadowed"))
    True
    """
    mat = (bake.meta or {}).get("material")
    return np.ndim(bake.transfer) == 4 or (isinstance(mat, dict) and mat.get("type") == "glossy")


def validate(bake: Bake, path="bake") -> Bake:
    """Check shapes and values; raise InputError naming ``path``.

    Positions (V, 3) and normals (V, 3) finite, faces (F, 3) indexing them,
    ``order`` 1..32, every transfer set (V, 1|3, order**2) (matrices for a
    glossy bake) and finite, ``meta`` a dict, the SH convention prtkit's.

    Examples
    --------
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> validate(b) is b
    True
    >>> b.transfer = np.ones((3, 1, 9))
    >>> validate(b, "tri.npz")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: tri.npz: transfer set 'unshadowed' has shape (3, 1, 9), expected (3, 1|3, 4)
    """
    v = check_mesh_members(bake.positions, bake.normals, bake.faces, path)
    if not isinstance(bake.meta, dict):
        raise InputError(path, f"metadata must be a dict (a JSON object), got a {type(bake.meta).__name__}")
    if not isinstance(bake.order, (int, np.integer)) or not 1 <= bake.order <= MAX_ORDER:
        raise InputError(path, f"order must be 1..{MAX_ORDER}, got {bake.order!r}")
    glossy = is_matrix_bake(bake)
    if glossy:
        try:
            GlossyMaterial.from_meta(bake.meta.get("material"))
        except ValueError as exc:
            raise InputError(path, f"matrix transfer needs a glossy material in meta: {exc}") from None
    n2 = bake.order**2
    for name, t in {bake.mode: bake.transfer, **bake.sets}.items():
        if glossy:
            if t.ndim != 4 or t.shape[0] != v or t.shape[1] not in (1, 3) or t.shape[2:] != (n2, n2):
                raise InputError(
                    path, f"transfer set {name!r} has shape {t.shape}, expected matrices ({v}, 1|3, {n2}, {n2})"
                )
        elif t.ndim != 3 or t.shape[0] != v or t.shape[1] not in (1, 3) or t.shape[2] != n2:
            raise InputError(path, f"transfer set {name!r} has shape {t.shape}, expected ({v}, 1|3, {n2})")
        if not np.all(np.isfinite(t)):
            raise InputError(path, f"transfer set {name!r} contains NaN or Inf")
    if bake.convention != CONVENTION:
        raise InputError(path, f"unknown SH convention {bake.convention!r} (expected {CONVENTION!r})")
    return bake


def material_of(bake: Bake) -> GlossyMaterial | None:
    """The glossy material of a bake (None for a diffuse bake).

    Examples
    --------
    >>> tri, n, f = np.zeros((3, 3)), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]])
    >>> diffuse = {"material": {"type": "diffuse"}}
    >>> material_of(Bake(tri, n, f, np.ones((3, 1, 4)), 2, "unshadowed", meta=diffuse)) is None
    True
    """
    m = (bake.meta or {}).get("material")
    if m is None or (isinstance(m, dict) and m.get("type", "diffuse") == "diffuse"):
        return None
    return GlossyMaterial.from_meta(m)
