"""A material chosen at relight time for a shadowed wavelet bake: triple-product wavelet integrals (Ng,
Ramamoorthi & Hanrahan 2004; docs/wavelet.md, "Triple products"; :mod:`prtkit.relight.wavelet_triple`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError
from ...relight.wavelet_triple import relight_triple
from ...transfer.merl import MerlLobe
from ...transfer.options import DEFAULT_LOBE
from ...transfer.separable_brdf import Lobe, parse_separable_lobe
from .model import WaveletBake

#: The materials ``relight --material`` takes on a wavelet bake.
TRIPLE_MATERIALS = ("glossy",)
#: Bake modes whose transfer is visibility x cosine alone (interreflected transfer also holds bounces).
TRIPLE_MODES = ("shadowed", "unshadowed")


@dataclass(frozen=True)
class TripleMaterial:
    """D diffuse + S ``lobe`` (3 linear values each), the material of a triple-product relight.

    Examples
    --------
    >>> m = triple_material("glossy", "phong:50", specular=[0.7], diffuse=None)
    >>> m.lobe, m.specular, m.diffuse
    (Lobe(kind='phong', param=50.0), (0.7, 0.7, 0.7), (0.5, 0.5, 0.5))
    """

    lobe: Lobe | MerlLobe
    diffuse: tuple = (0.5, 0.5, 0.5)
    specular: tuple = (0.5, 0.5, 0.5)


def _colour(value, name: str) -> tuple:
    if value is None:
        return (0.5, 0.5, 0.5)
    v = [float(x) for x in np.atleast_1d(np.asarray(value, dtype=np.float64))]
    if len(v) not in (1, 3) or not all(np.isfinite(v)) or min(v) < 0:
        raise ParameterError(name, f"expected 1 or 3 values >= 0, got {value!r}")
    return tuple(v * 3) if len(v) == 1 else tuple(v)


def triple_material(material: str, lobe: str | None = None, *, specular=None, diffuse=None) -> TripleMaterial:
    """The :class:`TripleMaterial` of ``material`` (``"glossy"``) with ``lobe`` (default ``phong:16``; any lobe
    of :func:`~prtkit.transfer.separable_brdf.parse_separable_lobe`) and colours (default 0.5 each).

    Examples
    --------
    >>> triple_material("diffuse")
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: material: a wavelet bake is relit with material glossy, got 'diffuse'
    """
    if material not in TRIPLE_MATERIALS:
        raise ParameterError(
            "material", f"a wavelet bake is relit with material {', '.join(TRIPLE_MATERIALS)}, got {material!r}"
        )
    return TripleMaterial(
        parse_separable_lobe(lobe or DEFAULT_LOBE), _colour(diffuse, "diffuse"), _colour(specular, "specular")
    )


def check_triple_bake(bake: WaveletBake, eye=None, *, need_eye: bool = False) -> None:
    """ParameterError (``material``) unless ``bake`` holds visibility x cosine of albedo 1 in one channel; with
    ``need_eye``, (``eye``) unless ``eye`` is 3 finite numbers.

    Examples
    --------
    >>> from prtkit.wavelet import sparse_from_dense
    >>> t = sparse_from_dense(np.ones((3, 1, 24)), 8)
    >>> check_triple_bake(WaveletBake(np.eye(3), np.eye(3), np.array([[0, 1, 2]]), t, "interreflected"))
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: material: needs a shadowed (or unshadowed) wavelet bake, this one is interreflected
    """
    if bake.mode not in TRIPLE_MODES:
        raise ParameterError("material", f"needs a shadowed (or unshadowed) wavelet bake, this one is {bake.mode}")
    albedo = bake.meta.get("albedo", "1")
    if bake.channels != 1 or albedo != "1":
        raise ParameterError(
            "material",
            f"needs a wavelet bake of albedo 1 (its visibility is read from the transfer); this one has albedo "
            f"{albedo!r} in {bake.channels} channel(s): bake it without vertex colours or an albedo",
        )
    if not need_eye:
        return
    if eye is None:
        raise ParameterError("eye", "a glossy material needs the eye point (each vertex is seen from it)")
    e = np.asarray(eye, dtype=np.float64).reshape(-1)
    if e.shape != (3,) or not np.all(np.isfinite(e)):
        raise ParameterError("eye", f"expected 3 finite numbers, got {eye!r}")


def relight_triple_bake(
    bake: WaveletBake, light, material: TripleMaterial, eye, terms: int | None = None
) -> np.ndarray:
    """Exit radiance (V, 3) float32 toward ``eye`` of a shadowed wavelet bake under the K-term wavelet ``light``
    (a :class:`~prtkit.lights.wavelet.SparseLight` of its cube size) for ``material``; ``terms`` also cuts the
    visibility and the BRDF of each vertex (default: all their terms).

    Examples
    --------
    >>> from prtkit.wavelet import sparse_from_dense
    >>> t = sparse_from_dense(np.ones((3, 1, 24)), 8)
    >>> b = WaveletBake(np.eye(3), np.eye(3), np.array([[0, 1, 2]]), t, "shadowed")
    >>> relight_triple_bake(b, None, triple_material("glossy"), None)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: eye: a glossy material needs the eye point (each vertex is seen from it)
    """
    check_triple_bake(bake, eye, need_eye=True)
    e = np.asarray(eye, dtype=np.float64).reshape(-1)
    return relight_triple(
        bake.transfer,
        light,
        material.lobe,
        bake.normals,
        bake.positions,
        e,
        material.diffuse,
        material.specular,
        terms=terms,
    )


__all__ = [
    "TRIPLE_MATERIALS",
    "TRIPLE_MODES",
    "TripleMaterial",
    "check_triple_bake",
    "relight_triple_bake",
    "triple_material",
]
