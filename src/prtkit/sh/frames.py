"""Coordinate frames and rotations from angles.

prtkit works in glTF's frame: right-handed, +Y up, +Z toward the viewer of a
front-facing model, +X to the right.  Many math texts and tools (Blender,
3ds Max, most SH papers) use a right-handed z-up frame; the conversion here is
Blender's glTF exporter's: (X, Y, Z)_gltf = (x, z, -y)_zup.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray

#: Matrix taking z-up column vectors to the glTF frame.
ZUP_TO_GLTF: FloatArray = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: Inverse of :data:`ZUP_TO_GLTF`.
GLTF_TO_ZUP: FloatArray = ZUP_TO_GLTF.T.copy()


def _vecs(v: npt.ArrayLike, name: str) -> FloatArray:
    a = np.asarray(v, dtype=np.float64)
    if a.shape[-1:] != (3,):
        raise ValueError(f"{name}: expected shape (..., 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or Inf")
    return a


def zup_to_gltf(v: npt.ArrayLike) -> FloatArray:
    """Convert vectors (..., 3) from a right-handed z-up frame to glTF's y-up frame.

    Examples
    --------
    z-up's up (+Z) becomes glTF's up (+Y); its +Y (forward) becomes -Z.

    >>> from prtkit.sh import zup_to_gltf
    >>> zup_to_gltf([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]).tolist()
    [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]
    """
    return _vecs(v, "v") @ ZUP_TO_GLTF.T


def gltf_to_zup(v: npt.ArrayLike) -> FloatArray:
    """Convert vectors (..., 3) from glTF's y-up frame to a right-handed z-up frame.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import gltf_to_zup, zup_to_gltf
    >>> gltf_to_zup([0.0, 1.0, 0.0]).tolist()
    [0.0, 0.0, 1.0]
    >>> v = np.array([0.1, -0.2, 0.3])
    >>> bool(np.allclose(zup_to_gltf(gltf_to_zup(v)), v))
    True
    """
    return _vecs(v, "v") @ GLTF_TO_ZUP.T


def axis_angle(axis: npt.ArrayLike, angle: float) -> FloatArray:
    """Rotation matrix (3, 3) of ``angle`` radians about ``axis`` (right-hand rule, Rodrigues).

    Examples
    --------
    A quarter turn about +Y takes +Z to +X (right-hand rule).

    >>> import numpy as np
    >>> from prtkit.sh import axis_angle
    >>> R = axis_angle([0.0, 2.0, 0.0], np.pi / 2)  # the axis need not be unit
    >>> np.round(R @ [0.0, 0.0, 1.0], 12).tolist()
    [1.0, 0.0, 0.0]
    >>> bool(np.isclose(np.linalg.det(R), 1.0))
    True
    """
    a = _vecs(axis, "axis")
    n = np.linalg.norm(a)
    if a.shape != (3,) or n == 0:
        raise ValueError("axis: expected a non-zero 3-vector")
    if not np.isfinite(angle):
        raise ValueError("angle: must be finite")
    x, y, z = a / n
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def euler_yxz(yaw_deg: float, pitch_deg: float = 0.0, roll_deg: float = 0.0) -> FloatArray:
    """Rotation from yaw/pitch/roll in degrees: R = Ry(yaw) @ Rx(pitch) @ Rz(roll).

    Yaw turns about +Y (up), pitch about +X, roll about +Z, each right-handed.
    This is the order the CLI's ``--rotate Y,P,R`` uses.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.sh import axis_angle, euler_yxz
    >>> np.round(euler_yxz(90) @ [0.0, 0.0, 1.0], 12).tolist()  # yaw turns +Z toward +X
    [1.0, 0.0, 0.0]
    >>> R = euler_yxz(30, 20, 10)
    >>> bool(np.allclose(R, axis_angle([0, 1, 0], np.radians(30)) @ axis_angle([1, 0, 0], np.radians(20))
    ...                  @ axis_angle([0, 0, 1], np.radians(10))))
    True
    """
    for name, v in (("yaw", yaw_deg), ("pitch", pitch_deg), ("roll", roll_deg)):
        if not np.isfinite(v):
            raise ValueError(f"{name}: must be finite")
    ry = axis_angle([0, 1, 0], math.radians(yaw_deg))
    rx = axis_angle([1, 0, 0], math.radians(pitch_deg))
    rz = axis_angle([0, 0, 1], math.radians(roll_deg))
    return ry @ rx @ rz
