"""The shadow-field cache kind: ``SCENE.fields.npz`` (:mod:`prtkit.kinds.dynamic.fields`), described by ``prtkit info``.

Its capabilities are empty: it is the cache of ``prtkit animate --shadows fields``, not a bake, so
relight, render, view, compress and the rest refuse it in one line that names it.

Examples
--------
>>> KIND.label, sorted(KIND.capabilities), KIND.derived_from
('shadow-field cache', [], 'dynamic')
"""

from __future__ import annotations

import re
from pathlib import Path

from ...errors import InputError
from ...io.npz import NpzReader
from ..base import BakeKind
from ..dynamic.fields import FIELDS_CACHE_VERSION, load_fields_cache

SUFFIX = ".fields.npz"
#: The members of a field J in the cache (prtkit.kinds.dynamic.fields.fields_npz).
MEMBER = re.compile(r"(key|center|bound|radii|coeffs|error)_\d+")


def sniff(path: Path) -> bool:
    """Whether ``path`` is named ``*.fields.npz`` and holds only a cache's members (``version``, ``key_J``, ...),
    so a bake that happens to have the name is still read as what it is.

    Examples
    --------
    >>> sniff(Path("missing.fields.npz")), sniff(Path("bake.npz"))
    (False, False)
    """
    p = Path(path)
    if not p.name.lower().endswith(SUFFIX) or not p.is_file():
        return False
    try:
        with NpzReader(p) as z:
            return bool(z.names) and all(n == "version" or MEMBER.fullmatch(n) for n in z.names)
    except InputError:
        return False


def load(path) -> dict:
    """The cache's fields by key, each ``(OcclusionField, error or None)``; one-line InputError naming the file
    for a cache that is not sound or of another version (:func:`prtkit.kinds.dynamic.fields.load_fields_cache`).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     np_file = Path(d) / "s.fields.npz"
    ...     _ = np_file.write_bytes(b"PK")
    ...     try:
    ...         load(np_file)
    ...     except InputError as exc:
    ...         print(exc.problem.startswith("cannot read: not an .npz"))
    True
    """
    return load_fields_cache(Path(path))


def describe(path, fields: dict) -> dict:
    """What ``prtkit info`` prints for a shadow-field cache: the number of fields, their order and grids,
    the bytes of each (its float32 coefficients) and in all, each field's look-up error (the relative rms
    between the samples, :mod:`prtkit.kinds.dynamic.field_error`) and its key (the first 12 hex digits).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.transfer.shadow_field import OcclusionField
    >>> f = OcclusionField(np.zeros(3), 1.0, np.array([0.5, 2.0]), np.zeros((2, 3, 4, 9), np.float32))
    >>> d = describe("s.fields.npz", {"ab" * 32: (f, 0.0123)})
    >>> d["fields"], d["order"], d["grids"], d["bytes"], d["errors"], d["keys"]
    (1, [3], [[2, 3, 4, 9]], 864, [0.0123], ['abababababab'])
    """
    items = sorted(fields.items())
    return {
        "file": str(path),
        "kind": "shadow-field cache",
        "version": FIELDS_CACHE_VERSION,
        "fields": len(items),
        "order": sorted({f.order for _, (f, _) in items}),
        "grids": [list(f.coeffs.shape) for _, (f, _) in items],
        "field_bytes": [f.nbytes for _, (f, _) in items],
        "bytes": sum(f.nbytes for _, (f, _) in items),
        "errors": [e for _, (_, e) in items],
        "bounds": [round(float(f.bound), 6) for _, (f, _) in items],
        "keys": [k[:12] for k, _ in items],
    }


KIND = BakeKind(
    name="fields",
    label="shadow-field cache",
    model=None,
    sniff=sniff,
    load=load,
    describe=describe,
    capabilities=frozenset(),
    derived_from="dynamic",
    doc="docs/dynamic.md",
)

__all__ = ["KIND", "MEMBER", "SUFFIX", "describe", "load", "sniff"]
