"""The shadow-field cache kind, described by ``prtkit info``: ``SCENE.fields.npz`` (SH occlusion fields,
:mod:`prtkit.kinds.dynamic.fields`), ``SCENE.wfields.npz`` (Haar wavelet fields, ``dynamic.wavelet_field_cache``)
and ``SCENE.sources.npz`` (the emissive meshes' source radiance fields, :mod:`prtkit.kinds.dynamic.sources`: the
SH layout, one entry per colour channel), and ``SCENE.wsources.npz`` (their wavelet twins,
:mod:`prtkit.kinds.dynamic.wavelet_sources`: the wavelet layout, one entry per channel).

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
from ..dynamic.sources import CHANNELS, sources_cache_path
from ..dynamic.wavelet_field_cache import MEMBER as WAVELET_MEMBER
from ..dynamic.wavelet_field_cache import SOURCES_SUFFIX as WAVELET_SOURCES_SUFFIX
from ..dynamic.wavelet_field_cache import SUFFIX as WAVELET_SUFFIX
from ..dynamic.wavelet_field_cache import WAVELET_FIELDS_CACHE_VERSION, load_wavelet_fields_cache

SUFFIX = ".fields.npz"
SOURCES_SUFFIX = sources_cache_path("s.glb").name[1:]  # ".sources.npz"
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
    name = p.name.lower()
    member = WAVELET_MEMBER if name.endswith((WAVELET_SUFFIX, WAVELET_SOURCES_SUFFIX)) else MEMBER
    if not name.endswith((SUFFIX, WAVELET_SUFFIX, SOURCES_SUFFIX, WAVELET_SOURCES_SUFFIX)) or not p.is_file():
        return False
    try:
        with NpzReader(p) as z:
            return bool(z.names) and all(n == "version" or member.fullmatch(n) for n in z.names)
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
    p = Path(path)
    if p.name.lower().endswith((WAVELET_SUFFIX, WAVELET_SOURCES_SUFFIX)):
        return load_wavelet_fields_cache(p)
    return load_fields_cache(p)


def describe_wavelet(path, fields: dict) -> dict:
    """What ``prtkit info`` prints for a wavelet shadow-field cache (``SCENE.wfields.npz``): the fields, their
    cube size, kept terms per sample point and grids, the bytes of each (int32 indices and float32 values) and
    in all, each field's stored look-up error (:func:`prtkit.kinds.dynamic.wavelet_field_cache.wavelet_field_error`).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.transfer.wavelet_field import WaveletOcclusionField
    >>> z = np.zeros((2, 3, 4, 5))
    >>> f = WaveletOcclusionField(np.zeros(3), 1.0, np.array([0.5, 2.0]), z.astype(np.int32), z.astype(np.float32), 8)
    >>> d = describe_wavelet("s.wfields.npz", {"ab" * 32: (f, 0.2)})
    >>> d["basis"], d["cube_size"], d["terms"], d["grids"], d["bytes"], d["errors"]
    ('wavelet', [8], [5], [[2, 3, 4]], 960, [0.2])
    """
    items = sorted(fields.items())
    return {
        "file": str(path),
        "kind": "shadow-field cache",
        "basis": "wavelet",
        "version": WAVELET_FIELDS_CACHE_VERSION,
        "fields": len(items),
        "cube_size": sorted({f.size for _, (f, _) in items}),
        "terms": sorted({f.terms for _, (f, _) in items}),
        "grids": [list(f.indices.shape[:3]) for _, (f, _) in items],
        "field_bytes": [f.nbytes for _, (f, _) in items],
        "bytes": sum(f.nbytes for _, (f, _) in items),
        "errors": [e for _, (_, e) in items],
        "bounds": [round(float(f.bound), 6) for _, (f, _) in items],
        "keys": [k[:12] for k, _ in items],
    }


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
    if Path(path).name.lower().endswith(WAVELET_SUFFIX):
        return describe_wavelet(path, fields)
    if Path(path).name.lower().endswith((SOURCES_SUFFIX, WAVELET_SOURCES_SUFFIX)):
        return describe_sources(path, fields)
    items = sorted(fields.items())
    return {
        "file": str(path),
        "kind": "shadow-field cache",
        "basis": "sh",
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


def describe_sources(path, fields: dict) -> dict:
    """What ``prtkit info`` prints for a source-field cache (``SCENE.sources.npz``): per source (its entries
    ``<key>:r``, ``:g``, ``:b``) its order, grid (shells, polar and azimuth samples, n^2), shell radii, bound, bytes
    (three float32 channel tables) and key; for ``SCENE.wsources.npz`` the cube size and kept terms instead of
    the order, the grid ending in the terms (int32 indices and float32 values per channel).  InputError naming
    the file for an entry that is no source's channel or a source without all three.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.transfer.shadow_field import OcclusionField
    >>> f = OcclusionField(np.zeros(3), 1.0, np.array([0.5, 2.0]), np.zeros((2, 3, 4, 9), np.float32))
    >>> d = describe_sources("s.sources.npz", {"ab" * 32 + ":" + c: (f, None) for c in "rgb"})
    >>> d["kind"], d["sources"], d["order"], d["grids"], d["radii"], d["bytes"], d["keys"]
    ('source-field cache', 1, [3], [[2, 3, 4, 9]], [[0.5, 2.0]], 2592, ['abababababab'])
    """
    by_key: dict[str, dict] = {}
    for entry, (f, _) in fields.items():
        key, _, channel = entry.rpartition(":")
        if not key or channel not in CHANNELS:
            raise InputError(path, f"entry {entry[:16]!r} is no source's channel (<key>:r, :g or :b)")
        by_key.setdefault(key, {})[channel] = f
    items = sorted(by_key.items())
    for key, chans in items:
        if len(chans) != len(CHANNELS):
            raise InputError(path, f"source {key[:12]} has channels {''.join(sorted(chans))}, not {CHANNELS}")
    firsts = [chans[CHANNELS[0]] for _, chans in items]
    wavelets = Path(path).name.lower().endswith(WAVELET_SOURCES_SUFFIX)
    if wavelets:
        head = {"basis": "wavelet", "version": WAVELET_FIELDS_CACHE_VERSION, "sources": len(items)}
        head.update(cube_size=sorted({f.size for f in firsts}), terms=sorted({f.terms for f in firsts}))
    else:
        head = {"basis": "sh", "version": FIELDS_CACHE_VERSION, "sources": len(items)}
        head.update(order=sorted({f.order for f in firsts}))
    return {
        "file": str(path),
        "kind": "source-field cache",
        **head,
        "channels": CHANNELS,
        "grids": [list(f.indices.shape if wavelets else f.coeffs.shape) for f in firsts],
        "radii": [[round(float(f.radii[0]), 6), round(float(f.radii[-1]), 6)] for f in firsts],
        "source_bytes": [sum(c.nbytes for c in chans.values()) for _, chans in items],
        "bytes": sum(c.nbytes for _, chans in items for c in chans.values()),
        "bounds": [round(float(f.bound), 6) for f in firsts],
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

__all__ = [
    "KIND",
    "MEMBER",
    "SOURCES_SUFFIX",
    "SUFFIX",
    "describe",
    "describe_sources",
    "describe_wavelet",
    "load",
    "sniff",
]
