"""Relighting a bake: the light it needs, and its exit radiance from the dense or the compressed form.

A compressed bake is relit straight from its CPCA form (Sloan, Hall, Hart &
Snyder 2003, eq. 4), without decompressing; a glossy bake toward an eye point
(prtkit.relight.glossy, or prtkit.compress.matrix when compressed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...compress.matrix import relight_compressed
from ...errors import InputError, ParameterError
from ...lights import check_light, load_environment, load_light, project_environment, rotate_light
from ...lights.wavelet import is_wavelet_light
from ...relight import relight, relight_glossy
from ...sh import order_of
from .model import Bake, material_of


def relight_bake(bake: Bake, light, set_name: str | None = None) -> np.ndarray:
    """Exit radiance (V, 3) float32 of a diffuse bake under SH light (order**2, 3).

    Examples
    --------
    Exit radiance is the dot product of transfer and light: DC 1 / (2 sqrt(pi)) under a constant light of radiance 1.

    >>> from prtkit.lights import constant
    >>> t = np.zeros((3, 1, 4), np.float32); t[:, :, 0] = 0.5 / np.sqrt(np.pi)
    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, 2, "unshadowed")
    >>> rgb = relight_bake(b, constant([1.0, 0.5, 0.0], order=2))
    >>> rgb.shape, np.round(rgb[0], 4).tolist()
    ((3, 3), [1.0, 0.5, 0.0])
    """
    if bake.compressed is not None and (set_name is None or set_name == bake.mode):
        return bake.compressed.relight(check_light(light, bake.order))
    return relight(bake.transfer_set(set_name), light)


def relight_glossy_bake(bake: Bake, light, eye, set_name: str | None = None) -> np.ndarray:
    """Exit radiance (V, 3) of a glossy bake toward ``eye`` (a point, 3,).

    Examples
    --------
    A diffuse bake has no view direction to use:

    >>> b = Bake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> relight_glossy_bake(b, np.zeros((4, 3)), eye=(0, 0, 5))
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: eye: this bake is diffuse (no glossy material); relight it without an eye point
    """
    material = material_of(bake)
    if material is None:
        raise ParameterError("eye", "this bake is diffuse (no glossy material); relight it without an eye point")
    if bake.compressed is not None and (set_name is None or set_name == bake.mode):
        return relight_compressed(bake.compressed, light, bake.normals, bake.positions, eye, material)
    return relight_glossy(bake.transfer_set(set_name), light, bake.normals, bake.positions, eye, material)


def resolve_light(path, order: int, rotate=None) -> np.ndarray:
    """An SH light (order**2, 3) from a light JSON or an environment map, optionally rotated.

    A JSON light must already have ``order``; an environment map is projected
    at ``order`` (exact solid-angle weights).  ``rotate`` is (yaw, pitch, roll)
    degrees or a 3x3 matrix.

    Examples
    --------
    A light JSON of another order is refused, naming the file:

    >>> import tempfile
    >>> from prtkit.lights import constant, save_light
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_light(Path(d) / "sky.json", constant(1.0, order=3))
    ...     L = resolve_light(Path(d) / "sky.json", 3)
    ...     try:
    ...         resolve_light(Path(d) / "sky.json", 2)
    ...     except InputError as exc:
    ...         print(exc.problem)
    light has order 3 but the bake has order 2; re-project the light at order 2
    >>> L.shape
    (9, 3)
    """
    p = Path(path)
    check_sh_light(p)
    if p.suffix.lower() == ".json":
        L = load_light(p)
        n = order_of(L.shape[0])  # load_light checked it is order**2
        if n != order:
            raise InputError(
                p, f"light has order {n} but the bake has order {order}; re-project the light at order {order}"
            )
    else:
        if not p.exists():
            raise InputError(p, "no such file")
        L = project_environment(load_environment(p), order)
    if rotate is not None:
        L = rotate_light(L, rotate)
    return L


def check_sh_light(path) -> None:
    """Refuse a wavelet light .npz where an SH bake needs an SH light (one line naming the file).

    Examples
    --------
    Anything but a wavelet light passes (the readers check the rest).

    >>> check_sh_light("sky.json") is None
    True
    """
    if is_wavelet_light(path):
        raise InputError(path, "is a wavelet light; an SH bake needs a light JSON or an environment map")
