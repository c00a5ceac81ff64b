"""An LDPRT .glb with its glTF skin and animation: :func:`load_animated_ldprt` reads it (a .glb without a skin is
static), :func:`joint_matrices` gives the skinning matrices at a time t (glTF 2.0 section 3.7.3)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io.gltf import load_gltf, read_accessor
from ...io.gltf_scene import GltfScene, read_scene
from .glb import load_ldprt_glb
from .model import LdprtBake
from .skin_files import MAX_JOINTS


@dataclass
class AnimatedLdprt:
    """An LDPRT bake with its glTF skin: joints (V, 4) int, weights (V, 4), the joints' node indices (J,),
    inverse bind matrices (J, 4, 4) and the scene whose animation poses them (None: a static mesh).

    Examples
    --------
    >>> import tempfile
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.ldprt.glb import save_ldprt_glb
    >>> from prtkit.kinds.ldprt.skin_files import bending_tube
    >>> p, f, skin = bending_tube(rings=4, around=6, n_joints=2, keys=3, seconds=2.0)
    >>> m, ax = finish_mesh("tube", p, f), np.tile([0, 1.0, 0], (30, 1, 1))
    >>> b = LdprtBake(m.positions, m.normals, m.faces, ax, np.ones((30, 1, 1, 2)), np.full(30, -1), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_glb(Path(d) / "tube.glb", b, skin)
    ...     anim = load_animated_ldprt(Path(d) / "tube.glb")
    >>> anim.duration, anim.joint_nodes.tolist(), anim.weights.shape
    (2.0, [1, 2], (30, 4))
    """

    bake: LdprtBake
    joints: np.ndarray
    weights: np.ndarray
    joint_nodes: np.ndarray
    inverse_bind: np.ndarray
    scene: GltfScene | None

    @property
    def duration(self) -> float:
        """Seconds of the animation (0 for a static mesh).

        Examples
        --------
        >>> import tempfile
        >>> from prtkit.kinds.ldprt.glb import save_ldprt_glb
        >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
        >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 2)), np.full(3, -1), 2, "x")
        >>> with tempfile.TemporaryDirectory() as d:
        ...     save_ldprt_glb(Path(d) / "static.glb", b)
        ...     load_animated_ldprt(Path(d) / "static.glb").duration
        0.0
        """
        return 0.0 if self.scene is None else self.scene.duration


def load_animated_ldprt(path) -> AnimatedLdprt:
    """An LDPRT .glb with its skin (JOINTS_0, WEIGHTS_0, skins[0]) and animation; a .glb without a skin is
    static (one joint, the identity).  InputError naming the file for a bad skin.

    Examples
    --------
    A .glb without a skin is static: one joint, the identity.

    >>> import tempfile
    >>> from prtkit.kinds.ldprt.glb import save_ldprt_glb
    >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 2)), np.full(3, -1), 2, "x")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_glb(Path(d) / "static.glb", b)
    ...     anim = load_animated_ldprt(Path(d) / "static.glb")
    >>> anim.scene is None, anim.inverse_bind.shape, anim.bake.n_vertices
    (True, (1, 4, 4), 3)
    """
    p = Path(path)
    ld = load_ldprt_glb(p)
    v = ld.n_vertices
    gltf = load_gltf(p)
    if not gltf.skins:
        return AnimatedLdprt(
            ld, np.zeros((v, 4), np.int64), np.tile([1.0, 0, 0, 0], (v, 1)), np.zeros(0, int), np.eye(4)[None], None
        )
    skin = gltf.skins[0]
    attrs = {k: val for k, val in vars(gltf.meshes[0].primitives[0].attributes).items() if val is not None}
    if "JOINTS_0" not in attrs or "WEIGHTS_0" not in attrs:
        raise InputError(p, "the skinned mesh needs JOINTS_0 and WEIGHTS_0")
    cache: dict = {}
    joints = read_accessor(gltf, p, attrs["JOINTS_0"], cache).reshape(v, -1)
    weights = read_accessor(gltf, p, attrs["WEIGHTS_0"], cache).reshape(v, -1).astype(np.float64)
    nodes = np.asarray(skin.joints or [], int)
    j = len(nodes)
    if joints.shape != (v, 4) or weights.shape != (v, 4) or not 1 <= j <= MAX_JOINTS:
        raise InputError(p, f"skin: JOINTS_0/WEIGHTS_0 must be VEC4 per vertex and 1..{MAX_JOINTS} joints, got {j}")
    if joints.min() < 0 or joints.max() >= j or np.any(nodes < 0) or np.any(nodes >= len(gltf.nodes)):
        raise InputError(p, "skin: a joint index is out of range")
    if skin.inverseBindMatrices is None:
        ibm = np.tile(np.eye(4), (j, 1, 1))
    else:
        raw = read_accessor(gltf, p, skin.inverseBindMatrices, cache).reshape(-1, 16)
        if len(raw) != j:
            raise InputError(p, f"skin: {len(raw)} inverse bind matrices for {j} joints")
        ibm = np.swapaxes(raw.reshape(j, 4, 4), 1, 2)  # stored column-major
    if not np.all(np.isfinite(weights)) or not np.all(np.isfinite(ibm)):
        raise InputError(p, "skin: weights or inverse bind matrices contain NaN or Inf")
    return AnimatedLdprt(ld, joints.astype(np.int64), weights, nodes, ibm, read_scene(p))


def joint_matrices(anim: AnimatedLdprt, t: float) -> np.ndarray:
    """Skinning matrices (J, 4, 4) at time ``t`` seconds: world(joint, t) @ inverse bind (glTF 2.0 section 3.7.3).

    Examples
    --------
    In the bind pose (the tube's first key) every skinning matrix is the identity:

    >>> import tempfile
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.ldprt.glb import save_ldprt_glb
    >>> from prtkit.kinds.ldprt.skin_files import bending_tube
    >>> p, f, skin = bending_tube(rings=4, around=6, n_joints=2, keys=3)
    >>> m, ax = finish_mesh("tube", p, f), np.tile([0, 1.0, 0], (30, 1, 1))
    >>> b = LdprtBake(m.positions, m.normals, m.faces, ax, np.ones((30, 1, 1, 2)), np.full(30, -1), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_glb(Path(d) / "tube.glb", b, skin)
    ...     mats = joint_matrices(load_animated_ldprt(Path(d) / "tube.glb"), 0.0)
    >>> mats.shape, bool(np.allclose(mats, np.eye(4)))
    ((2, 4, 4), True)
    """
    if anim.scene is None:
        return np.eye(4)[None]
    world = anim.scene.world_matrices(float(t))
    return world[anim.joint_nodes] @ anim.inverse_bind
