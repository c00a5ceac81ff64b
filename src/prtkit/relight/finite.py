"""The one check every relight shares: exit radiance must be finite in float32 (docs/limits.md).

Transfer, lights and lobe coefficients are each finite when read, but their products need not be:
1e38 times 1e38 is beyond float32 (largest finite 3.4e38), and numpy then writes inf, with only a
RuntimeWarning on stderr.  :func:`finite_radiance` computes a relight with those warnings silenced
and refuses a result that is not finite, in one line naming the bake.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import InputError

#: What the refusal says.
OVERFLOW = "overflows (values beyond float32)"


def check_finite_radiance(radiance, bake, light=None) -> None:
    """InputError naming ``bake`` (and the ``light`` file, if given) unless every value of ``radiance`` is
    finite.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.relight.finite import check_finite_radiance
    >>> check_finite_radiance(np.ones((2, 3)), "bake.npz")  # finite: nothing happens
    >>> check_finite_radiance(np.array([np.inf]), "bake.npz", light="sky.json")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: bake.npz: radiance under sky.json overflows (values beyond float32)
    """
    if not np.all(np.isfinite(radiance)):
        under = f" under {Path(light).name}" if light is not None else ""
        raise InputError(bake, f"radiance{under} {OVERFLOW}")


def finite_radiance(compute: Callable[[], np.ndarray], bake, light=None) -> np.ndarray:
    """``compute()`` as float32, computed with numpy's overflow and invalid-value warnings silenced, then
    checked by :func:`check_finite_radiance` (``bake``, ``light``: the files it came from).

    >>> finite_radiance(lambda: np.ones((2, 3)), "b.npz").dtype
    dtype('float32')
    """
    with np.errstate(over="ignore", invalid="ignore"):
        radiance = np.asarray(compute(), dtype=np.float32)
    check_finite_radiance(radiance, bake, light)
    return radiance


def check_unit_light(transfer, bake) -> None:
    """InputError naming ``bake`` when ``transfer`` (..., n^2) could relight beyond float32 under a light of
    unit coefficients: the sum of |T| over a row's coefficients bounds that radiance (a real bake's is below
    100, a hostile one's 1e39).  The check of the commands that relight no real light (``view``, quiet
    ``compress``).

    >>> check_unit_light(np.ones((2, 3, 4)), "b.npz")
    >>> check_unit_light(np.full((1, 1, 4), 1e38), "b.npz")
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: b.npz: radiance under a unit light overflows (values beyond float32)
    """
    if transfer is None or not np.size(transfer):
        return
    t = np.asarray(transfer, dtype=np.float64)
    if not np.abs(t.reshape(-1, t.shape[-1])).sum(axis=1).max() <= np.finfo(np.float32).max:
        raise InputError(bake, f"radiance under a unit light {OVERFLOW}")
