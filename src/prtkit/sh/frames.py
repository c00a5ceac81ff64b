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
    """Convert vectors (..., 3) from a right-handed z-up frame to glTF's y-up frame."""
    return _vecs(v, "v") @ ZUP_TO_GLTF.T


def gltf_to_zup(v: npt.ArrayLike) -> FloatArray:
    """Convert vectors (..., 3) from glTF's y-up frame to a right-handed z-up frame."""
    return _vecs(v, "v") @ GLTF_TO_ZUP.T


def axis_angle(axis: npt.ArrayLike, angle: float) -> FloatArray:
    """Rotation matrix (3, 3) of ``angle`` radians about ``axis`` (right-hand rule, Rodrigues)."""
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
    """
    for name, v in (("yaw", yaw_deg), ("pitch", pitch_deg), ("roll", roll_deg)):
        if not np.isfinite(v):
            raise ValueError(f"{name}: must be finite")
    ry = axis_angle([0, 1, 0], math.radians(yaw_deg))
    rx = axis_angle([1, 0, 0], math.radians(pitch_deg))
    rz = axis_angle([0, 0, 1], math.radians(roll_deg))
    return ry @ rx @ rz
