"""Relighting a wavelet bake: the K-term wavelet light it needs, and its exit radiance (docs/wavelet.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import InputError, ParameterError
from ...lights import load_environment
from ...lights.wavelet import (
    SparseLight,
    WaveletLight,
    is_wavelet_light,
    load_wavelet_light,
    project_wavelet,
    retruncate,
)
from ...relight.wavelet import relight_wavelet
from ...wavelet import WEIGHTINGS, check_terms
from .model import WaveletBake
from .params import DEFAULT_TERMS


def default_terms(cube_size: int) -> int:
    """The light terms kept at cube size N when none are asked for: :data:`DEFAULT_TERMS`, at most 6 N^2.

    Examples
    --------
    >>> default_terms(32), default_terms(4)  # 6 * 4 * 4 = 96 coefficients in all
    (200, 96)
    """
    return min(DEFAULT_TERMS, 6 * cube_size * cube_size)


def relight_wavelet_bake(bake: WaveletBake, light: SparseLight | WaveletLight) -> np.ndarray:
    """Exit radiance (V, 3) float32 of a wavelet bake under a wavelet light of its cube size.

    Examples
    --------
    Transfer 1 on the first coefficient under a light of (1, 2, 3) there gives (1, 2, 3); the cube sizes must agree.

    >>> from prtkit.wavelet import sparse_from_dense
    >>> T = np.zeros((3, 1, 24)); T[:, 0, 0] = 1.0
    >>> b = WaveletBake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), sparse_from_dense(T, 8), "x")
    >>> np.round(relight_wavelet_bake(b, SparseLight(2, np.array([0]), np.array([[1.0, 2.0, 3.0]]))), 4)[0].tolist()
    [1.0, 2.0, 3.0]
    >>> relight_wavelet_bake(b, SparseLight(4, np.array([0]), np.ones((1, 3))))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: light: cube size 4 does not match the bake's cube size 2; re-project ...
    """
    if light.size != bake.cube_size:
        raise ParameterError(
            "light",
            f"cube size {light.size} does not match the bake's cube size {bake.cube_size}; "
            f"re-project the light at cube size {bake.cube_size} (basis wavelet)",
        )
    return relight_wavelet(bake.transfer, light)


def resolve_wavelet_light(
    path, bake: WaveletBake, terms: int | None = None, weighting: str | None = None, rotate=None
) -> SparseLight:
    """The K-term wavelet light a wavelet bake needs, from a wavelet light .npz or an environment map.

    A map is resampled to the bake's cube size (rotated first: wavelets do not rotate), transformed
    and cut to ``terms`` (default min(200, 6 N^2)) by ``weighting`` (default area; ``transport``
    ranks by this bake's mean transfer magnitudes).  A light file must have the bake's cube size;
    ``terms`` then keeps at most the terms it holds, and ``rotate`` is refused.

    Examples
    --------
    >>> from prtkit.wavelet import sparse_from_dense
    >>> b = WaveletBake(np.eye(3), np.eye(3), np.array([[0, 1, 2]]), sparse_from_dense(np.ones((3, 1, 24)), 8), "x")
    >>> resolve_wavelet_light("sky.json", b)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: sky.json: is an SH light; a wavelet bake needs an environment map or ...
    """
    p = Path(path)
    n = bake.cube_size
    w = "area" if weighting is None else weighting
    if w not in WEIGHTINGS:
        raise ParameterError("weighting", f"expected one of {', '.join(WEIGHTINGS)}, got {w!r}")
    if terms is not None:
        check_terms(terms, n)
    transport = bake.transfer.column_weights() if w == "transport" else None
    if p.suffix.lower() == ".json":
        raise InputError(p, "is an SH light; a wavelet bake needs an environment map or a wavelet light .npz")
    if p.suffix.lower() == ".npz":
        if not is_wavelet_light(p):
            raise InputError(p, "is not a wavelet light (project an environment map with basis wavelet to make one)")
        light = load_wavelet_light(p)
        if light.size != n:
            raise InputError(
                p,
                f"light has cube size {light.size} but the bake has {n}; "
                f"re-project the light at cube size {n} (basis wavelet)",
            )
        if rotate is not None:
            raise ParameterError(
                "rotate",
                "a wavelet light file cannot be rotated (wavelets do not rotate); "
                "rotate the map when projecting it, or relight from the map",
            )
        if terms is None and weighting is None:
            return light
        k = light.terms if terms is None else terms
        if k > light.terms:
            raise ParameterError("terms", f"{p} holds {light.terms} terms; {k} asks for more")
        return retruncate(light, k, w, transport)
    if not p.exists():
        raise InputError(p, "no such file")
    wl = project_wavelet(load_environment(p), n, rotate)
    k = default_terms(n) if terms is None else terms
    return wl.terms(k, w, transport)
