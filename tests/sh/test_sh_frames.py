import math

import numpy as np
import pytest

import prtkit.sh as sh


def test_zup_conversion_is_blender_rule():
    # Blender's z-up "up" is glTF +Y; Blender +Y (forward) is glTF -Z.
    assert np.allclose(sh.zup_to_gltf([0, 0, 1]), [0, 1, 0])
    assert np.allclose(sh.zup_to_gltf([0, 1, 0]), [0, 0, -1])
    assert np.allclose(sh.zup_to_gltf([1, 0, 0]), [1, 0, 0])
    assert np.isclose(np.linalg.det(sh.ZUP_TO_GLTF), 1.0)  # a rotation: handedness kept
    v = np.random.default_rng(0).normal(size=(10, 3))
    assert np.allclose(sh.gltf_to_zup(sh.zup_to_gltf(v)), v)


def test_euler_and_axis_angle():
    assert np.allclose(sh.euler_yxz(90) @ [0, 0, 1], [1, 0, 0])  # yaw turns +Z toward +X
    assert np.allclose(sh.euler_yxz(0, 90) @ [0, 1, 0], [0, 0, 1])  # pitch about +X: +Y to +Z
    assert np.allclose(sh.euler_yxz(0, 0, 90) @ [1, 0, 0], [0, 1, 0])  # roll about +Z: +X to +Y
    R = sh.euler_yxz(30, 40, 50)
    assert np.allclose(
        R,
        sh.axis_angle([0, 1, 0], math.radians(30))
        @ sh.axis_angle([1, 0, 0], math.radians(40))
        @ sh.axis_angle([0, 0, 1], math.radians(50)),
    )
    with pytest.raises(ValueError, match="axis"):
        sh.axis_angle([0, 0, 0], 1.0)
    with pytest.raises(ValueError, match="yaw"):
        sh.euler_yxz(np.inf)
