"""Operations on SH light arrays (order**2, 3): rotation, windowing, exposure, irradiance.

Rotation follows docs/conventions.md: rotating a light by R gives
L'(w) = L(R^T w), so a feature at direction d moves to R d; angles are
yaw/pitch/roll degrees through :func:`prtkit.sh.euler_yxz`
(R = Ry(yaw) Rx(pitch) Rz(roll)).

Windowing scales band l by w_l (:func:`prtkit.sh.window`) to tame ringing
of a truncated expansion (Sloan, "Stupid SH Tricks", section 4).

Irradiance is E = sum A_l L_lm Y_lm(n) (Ramamoorthi & Hanrahan 2001): the
light convolved with the clamped cosine; a white diffuse surface's exit
radiance is E / pi.
"""

from __future__ import annotations

import math
import re

import numpy as np

from .. import sh
from ..errors import ParameterError
from ..sh import check_rotation


def rotation_from(rotate) -> np.ndarray:
    """A 3x3 rotation from ``(yaw, pitch, roll)`` degrees or a matrix (returned as is, checked).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.lights import rotation_from
    >>> from prtkit.sh import euler_yxz
    >>> bool(np.allclose(rotation_from([90, 0, 0]), euler_yxz(90)))
    True
    >>> bool(np.allclose(rotation_from([30]), euler_yxz(30)))  # pitch and roll default to 0
    True
    >>> rotation_from(np.eye(3)).tolist() == np.eye(3).tolist()
    True
    """
    r = np.asarray(rotate, dtype=float)
    if r.shape == (3, 3):
        return check_rotation(r, "rotate")
    if r.shape in ((1,), (2,), (3,)):
        return sh.euler_yxz(*[float(v) for v in r])
    raise ValueError(f"rotate: expected yaw[,pitch[,roll]] degrees or a 3x3 matrix, got shape {r.shape}")


def rotate_light(coeffs, rotate) -> np.ndarray:
    """Rotate light coefficients (order**2, C) by ``rotate`` (degrees triple or 3x3 matrix).

    Examples
    --------
    Yaw 90 degrees carries a light from +Z to +X; the DC term (total power) stays.

    >>> import numpy as np
    >>> from prtkit.lights import directional, rotate_light
    >>> L = directional([0.0, 0.0, 1.0], order=3)
    >>> R = rotate_light(L, (90, 0, 0))
    >>> bool(np.allclose(R, directional([1.0, 0.0, 0.0], order=3))), bool(np.allclose(R[0], L[0]))
    (True, True)
    """
    return sh.rotate(coeffs, rotation_from(rotate))


def _order(c: np.ndarray) -> int:
    """The SH order of coefficients (order**2, C); ParameterError naming ``coeffs`` for another row count."""
    try:
        return sh.order_of(c.shape[0] if c.ndim else 0)
    except ValueError:
        raise ParameterError("coeffs", f"expected (order**2, C) coefficients, got shape {c.shape}") from None


def window_light(coeffs, kind: str = "hanning", width: float | None = None) -> np.ndarray:
    """Scale each band by :func:`prtkit.sh.window` factors (kind hanning/lanczos/none, width in bands).

    Examples
    --------
    A Hanning window of width 2 keeps band 0, halves band 1, zeroes band 2.

    >>> import numpy as np
    >>> from prtkit.lights import window_light
    >>> W = window_light(np.ones((9, 3)), "hanning", 2)
    >>> np.round(W[[0, 1, 4], 0], 12).tolist()
    [1.0, 0.5, 0.0]
    """
    c = np.asarray(coeffs, dtype=float)
    return sh.convolve(c, sh.window(_order(c), kind, width))


def parse_window(text: str) -> tuple[str, float | None]:
    """Parse ``KIND[:WIDTH]`` (e.g. ``hanning:6``, ``lanczos``) into (kind, width); else ParameterError ``window``.

    Examples
    --------
    >>> from prtkit.lights import parse_window
    >>> parse_window("hanning:6"), parse_window(" Lanczos ")
    (('hanning', 6.0), ('lanczos', None))
    >>> parse_window("box")
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: window: unknown window 'box' (expected hanning, lanczos or none)
    """
    m = re.fullmatch(r"\s*([A-Za-z]+)\s*(?::\s*([^\s]+)\s*)?", text or "")
    if not m:
        raise ParameterError("window", f"expected KIND[:WIDTH] such as hanning:6, got {text!r}")
    kind = m.group(1).lower()
    if kind not in ("hanning", "lanczos", "none"):
        raise ParameterError("window", f"unknown window {kind!r} (expected hanning, lanczos or none)")
    width = None
    if m.group(2) is not None:
        try:
            width = float(m.group(2))
        except ValueError:
            raise ParameterError("window", f"width {m.group(2)!r} is not a number") from None
        if not (np.isfinite(width) and width > 0):
            raise ParameterError("window", f"width must be > 0, got {m.group(2)}")
    return kind, width


#: |ev| beyond this is no exposure but an overflow (2.0**1024 is not a float).
MAX_EV = 1000.0


def expose(coeffs, ev: float) -> np.ndarray:
    """Multiply a light by 2**ev (photographic exposure in stops); ev finite, |ev| <= 1000.

    ValueError when ev is out of range or the exposed light overflows to Inf.

    Examples
    --------
    One stop doubles the light, minus two stops quarters it.

    >>> from prtkit.lights import expose
    >>> expose([[1.0, 2.0, 3.0]], 1).tolist(), expose([[1.0, 2.0, 3.0]], -2).tolist()
    ([[2.0, 4.0, 6.0]], [[0.25, 0.5, 0.75]])
    """
    if not (np.isfinite(ev) and abs(float(ev)) <= MAX_EV):
        raise ValueError(f"exposure: must be a finite number of stops in -{MAX_EV:g}..{MAX_EV:g}, got {ev!r}")
    with np.errstate(over="ignore"):
        out = np.asarray(coeffs, dtype=float) * (2.0 ** float(ev))
    if not np.all(np.isfinite(out)):
        raise ValueError(f"exposure: 2**{float(ev):g} times this light overflows to Inf")
    return out


def irradiance(coeffs) -> np.ndarray:
    """Irradiance SH E_lm = A_l L_lm (order**2, C); evaluate with :func:`prtkit.sh.reconstruct`.

    Examples
    --------
    A constant radiance L gives irradiance pi L in every direction.

    >>> import numpy as np
    >>> from prtkit.lights import constant, irradiance
    >>> from prtkit.sh import reconstruct
    >>> E = irradiance(constant(2.0, order=3))
    >>> E.shape, bool(np.allclose(reconstruct(E, [[0, 1, 0], [1, 0, 0]]), 2 * np.pi))
    ((9, 3), True)
    """
    c = np.asarray(coeffs, dtype=float)
    return sh.convolve(c, sh.clamped_cosine(_order(c)))


def diffuse_exit_radiance(coeffs, normals) -> np.ndarray:
    """Exit radiance (N, C) of a white unshadowed diffuse surface with unit ``normals`` (N, 3): E / pi.

    Examples
    --------
    Under constant radiance L a white diffuse surface shows L, whatever its normal.

    >>> import numpy as np
    >>> from prtkit.lights import constant, diffuse_exit_radiance
    >>> np.round(diffuse_exit_radiance(constant([0.5, 1.0, 2.0]), [[0, 1, 0], [0, 0, -1]]), 10).tolist()
    [[0.5, 1.0, 2.0], [0.5, 1.0, 2.0]]
    """
    return sh.reconstruct(irradiance(coeffs), normals) / math.pi


__all__ = [
    "rotation_from",
    "rotate_light",
    "window_light",
    "parse_window",
    "expose",
    "irradiance",
    "diffuse_exit_radiance",
]
