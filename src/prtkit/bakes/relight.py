"""Relighting a bake: the light it needs, and its exit radiance from the dense or the compressed form.

A compressed bake is relit straight from its CPCA form (Sloan, Hall, Hart &
Snyder 2003, eq. 4), without decompressing; a glossy bake toward an eye point
(prtkit.relight.glossy, or prtkit.compress.matrix when compressed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..compress.matrix import relight_compressed
from ..errors import InputError, PrtkitError
from ..lights import check_light, load_environment, load_light, project_environment, rotate_light
from ..lights.wavelet import (
    SparseLight,
    WaveletLight,
    is_wavelet_light,
    load_wavelet_light,
    project_wavelet,
    retruncate,
)
from ..relight import relight, relight_glossy
from ..relight.wavelet import relight_wavelet
from ..wavelet import WEIGHTINGS, check_terms
from .model import Bake, material_of
from .wavelet_model import WaveletBake


def relight_bake(bake: Bake, light, set_name: str | None = None) -> np.ndarray:
    """Exit radiance (V, 3) float32 of a diffuse bake under SH light (order**2, 3)."""
    if bake.compressed is not None and (set_name is None or set_name == bake.mode):
        return bake.compressed.relight(check_light(light, bake.order))
    return relight(bake.transfer_set(set_name), light)


def relight_glossy_bake(bake: Bake, light, eye, set_name: str | None = None) -> np.ndarray:
    """Exit radiance (V, 3) of a glossy bake toward ``eye`` (a point, 3,)."""
    material = material_of(bake)
    if material is None:
        raise PrtkitError("this bake is diffuse (no glossy material); relight it without --view")
    if bake.compressed is not None and (set_name is None or set_name == bake.mode):
        return relight_compressed(bake.compressed, light, bake.normals, bake.positions, eye, material)
    return relight_glossy(bake.transfer_set(set_name), light, bake.normals, bake.positions, eye, material)


def resolve_light(path, order: int, rotate=None) -> np.ndarray:
    """An SH light (order**2, 3) from a light JSON or an environment map, optionally rotated.

    A JSON light must already have ``order``; an environment map is projected
    at ``order`` (exact solid-angle weights).  ``rotate`` is (yaw, pitch, roll)
    degrees or a 3x3 matrix.
    """
    p = Path(path)
    check_sh_light(p)
    if p.suffix.lower() == ".json":
        L = load_light(p)
        n = int(round(L.shape[0] ** 0.5))
        if n != order:
            raise InputError(
                p,
                f"light has order {n} but the bake has order {order}; "
                f"re-project it with 'prtkit light SOURCE --order {order}'",
            )
    else:
        if not p.exists():
            raise InputError(p, "no such file")
        L = project_environment(load_environment(p), order)
    if rotate is not None:
        L = rotate_light(L, rotate)
    return L


#: Light terms kept when relighting a wavelet bake from an environment map (at most 6 N^2).
DEFAULT_TERMS = 200


def relight_wavelet_bake(bake: WaveletBake, light: SparseLight | WaveletLight) -> np.ndarray:
    """Exit radiance (V, 3) float32 of a wavelet bake under a wavelet light of its cube size."""
    if light.size != bake.cube_size:
        raise PrtkitError(
            f"the light has cube size {light.size} but the bake {bake.cube_size}; "
            f"re-project it with 'prtkit light MAP --basis wavelet --cube-size {bake.cube_size}'"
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
    """
    p = Path(path)
    n = bake.cube_size
    w = "area" if weighting is None else weighting
    if w not in WEIGHTINGS:
        raise PrtkitError(f"--weighting: expected one of {', '.join(WEIGHTINGS)}, got {w!r}")
    if terms is not None:
        _check_terms(terms, n)
    transport = bake.transfer.column_weights() if w == "transport" else None
    if p.suffix.lower() == ".json":
        raise InputError(p, "is an SH light; a wavelet bake needs an environment map or a wavelet light .npz")
    if p.suffix.lower() == ".npz":
        if not is_wavelet_light(p):
            raise InputError(p, "is not a wavelet light (write one with 'prtkit light MAP --basis wavelet')")
        light = load_wavelet_light(p)
        if light.size != n:
            raise InputError(
                p,
                f"light has cube size {light.size} but the bake has {n}; "
                f"re-project it with 'prtkit light MAP --basis wavelet --cube-size {n}'",
            )
        if rotate is not None:
            raise PrtkitError(
                "--rotate: a wavelet light file cannot be rotated (wavelets do not rotate); "
                "rotate the map when projecting it ('prtkit light --rotate') or relight from the map"
            )
        if terms is None and weighting is None:
            return light
        k = light.terms if terms is None else terms
        if k > light.terms:
            raise InputError(p, f"light holds {light.terms} terms; --terms {k} asks for more")
        return retruncate(light, k, w, transport)
    if not p.exists():
        raise InputError(p, "no such file")
    wl = project_wavelet(load_environment(p), n, rotate)
    k = min(DEFAULT_TERMS, 6 * n * n) if terms is None else terms
    return wl.terms(k, w, transport)


def _check_terms(terms: int, n: int) -> None:
    try:
        check_terms(terms, n)
    except ValueError as exc:
        raise PrtkitError(f"--{exc}") from None


def check_sh_light(path) -> None:
    """Refuse a wavelet light .npz where an SH bake needs an SH light (one line naming the file)."""
    if is_wavelet_light(path):
        raise InputError(path, "is a wavelet light; an SH bake needs a light JSON or an environment map")
