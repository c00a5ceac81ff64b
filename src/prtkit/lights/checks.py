"""Checks of SH light arrays, shared by every consumer of a light (relighting, rendering, compression)."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..sh import order_of
from .params import MAX_LIGHT_ORDER


def check_light_order(order) -> int:
    """``order`` as an int in 1..MAX_LIGHT_ORDER; ValueError otherwise.

    Examples
    --------
    >>> from prtkit.lights import check_light_order
    >>> check_light_order(4)
    4
    >>> check_light_order(17)
    Traceback (most recent call last):
    ...
    ValueError: order: must be an integer 1..16, got 17
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= MAX_LIGHT_ORDER:
        raise ValueError(f"order: must be an integer 1..{MAX_LIGHT_ORDER}, got {order!r}")
    return int(order)


def check_light(light, order: int) -> np.ndarray:
    """An SH light as float32 (order**2, 3), or ValueError (a ParameterError on ``light``).

    The orders must match exactly: a light of another order is an error
    (re-project the light at order N), because silently
    truncating or zero-padding hides a mistake in the pipeline.

    Examples
    --------
    >>> check_light(np.zeros((9, 3)), 3).shape
    (9, 3)
    """
    L = np.asarray(light, dtype=np.float32)
    if L.ndim != 2 or L.shape[1] != 3:
        raise ParameterError("light", f"expected shape (order**2, 3), got {L.shape}")
    if L.shape[0] != order * order:
        try:
            got = order_of(L.shape[0])
        except ValueError:
            got = L.shape[0]
        raise ParameterError(
            "light",
            f"order {got} does not match the transfer's order {order}; re-project the light at order {order}",
        )
    return L
