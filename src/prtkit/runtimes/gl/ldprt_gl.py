"""LDPRT on the GPU: a skinned mesh whose zonal lobes turn with its frames in the vertex shader (prt_ldprt.vert).

:class:`LdprtGpuMesh` uploads an :class:`prtkit.kinds.ldprt.LdprtBake` (lobes in a
texture read by ``gl_VertexID``; position, normal, tangent, joints and
weights as attributes); :meth:`LdprtGpuMesh.set_joints` poses it.
:func:`load_animated_ldprt` reads an LDPRT .glb with its skin and animation
(:func:`prtkit.kinds.ldprt.glb.save_ldprt_glb` with a skin), and
:func:`joint_matrices` gives the skinning matrices at a time t.
"""

from __future__ import annotations

import numpy as np

from ...kinds.ldprt.model import LdprtBake, pose_frames
from ...kinds.ldprt.skin import MAX_JOINTS, AnimatedLdprt, joint_matrices, load_animated_ldprt  # noqa: F401  (re-exported)
from ...lights.checks import check_light
from .camera import Camera
from .gpu_mesh import GpuMesh
from .textures import pack_light, quads_of, transfer_texture


class LdprtGpuMesh(GpuMesh):
    """An LDPRT bake on the GPU, skinned by the joint matrices of :meth:`set_joints` (default: one identity).

    >>> from prtkit.runtimes.gl import OffscreenRenderer
    >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.ones((3, 1, 1, 2))  # one lobe along each normal, order 2
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "unshadowed")
    >>> with OffscreenRenderer(4, 4, samples=0) as r:
    ...     m = LdprtGpuMesh(r, b)
    ...     print(m.order, m.lobes, m.channels, m.n_joints)
    2 1 1 1
    """

    def __init__(self, renderer, ld: LdprtBake, joints=None, weights=None, n_joints: int = 1) -> None:
        frames = pose_frames(ld)
        super().__init__(renderer, ld.positions, ld.faces, frames[:, :, 1])
        v = ld.n_vertices
        self.order, self.channels, self.lobes = ld.order, ld.channels, ld.lobes
        self.quads = quads_of(self.order**2)
        chunks = (self.order + 3) // 4
        jn = np.zeros((v, 4)) if joints is None else np.asarray(joints, np.float64)
        wt = np.tile([1.0, 0.0, 0.0, 0.0], (v, 1)) if weights is None else np.asarray(weights, np.float64)
        self.n_joints = max(1, int(n_joints))
        extra = np.hstack([frames[:, :, 0], -np.ones((v, 1)), jn, wt]).astype(np.float32)
        ctx = renderer.ctx
        self.vbo2 = ctx.buffer(extra.tobytes())
        defines = {
            "PRT_ORDER": self.order,
            "PRT_QUADS": self.quads,
            "PRT_CHANNELS": self.channels,
            "LDPRT_LOBES": self.lobes,
            "LDPRT_CHUNKS": chunks,
            "LDPRT_JOINTS": self.n_joints,
        }
        self.program = renderer.program("prt_ldprt.vert", "prt.frag", defines)
        self.vao = ctx.vertex_array(
            self.program,
            [
                (self.vbo, "3f 3f", "aPosition", "aNormal"),
                (self.vbo2, "4f 4f 4f", "aTangent", "aJoints", "aWeights"),
            ],
            index_buffer=self.ibo,
            index_element_size=4,
        )
        z = np.zeros((v, self.lobes, self.channels, 4 * chunks), np.float32)
        z[..., : self.order] = np.swapaxes(ld.coeffs, 1, 2)
        axes = np.concatenate([ld.axes, np.zeros((v, self.lobes, 1), np.float32)], 2)
        texels = np.concatenate([axes, z.reshape(v, self.lobes * self.channels * chunks, 4)], 1).reshape(-1, 4)
        self.texture, self.tex_width = transfer_texture(ctx, texels.astype(np.float32), f"{v} vertices of lobes")
        self.textures.append(self.texture)
        self.set_joints(np.tile(np.eye(4), (self.n_joints, 1, 1)))

    def set_joints(self, mats) -> None:
        """Skinning matrices (J, 4, 4) for the next draws (J = the mesh's joint count).

        >>> from prtkit.runtimes.gl import OffscreenRenderer
        >>> ax, z = np.tile([0, 1.0, 0], (3, 1, 1)), np.ones((3, 1, 1, 2))
        >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, z, np.full(3, -1), 2, "unshadowed")
        >>> with OffscreenRenderer(4, 4, samples=0) as r:
        ...     LdprtGpuMesh(r, b).set_joints(np.zeros((2, 4, 4)))  # the mesh has one joint
        Traceback (most recent call last):
        ValueError: joint matrices: expected (1, 4, 4), got (2, 4, 4)
        """
        m = np.asarray(mats, np.float64)
        if m.shape != (self.n_joints, 4, 4):
            raise ValueError(f"joint matrices: expected ({self.n_joints}, 4, 4), got {m.shape}")
        self._joints = np.ascontiguousarray(np.swapaxes(m, 1, 2), dtype=np.float32)  # GLSL reads column-major

    def draw(self, light, camera: Camera, exposure_scale: float, linear: bool) -> None:
        L = check_light(light, self.order)
        prog = self.program
        prog["uViewProj"].write(camera.view_projection.T.astype(np.float32).tobytes())
        prog["uJoints"].write(self._joints.tobytes())
        prog["uLight"].write(pack_light(L, self.quads).tobytes())
        prog["uTexWidth"].value = self.tex_width
        prog["uExposureScale"].value = exposure_scale
        prog["uOutputLinear"].value = int(linear)
        prog["uLobes"].value = 0
        self.texture.use(0)
        self.vao.render()

    def release(self) -> None:
        self.vbo2.release()
        super().release()


def upload_animated(renderer, anim: AnimatedLdprt) -> LdprtGpuMesh:
    """The GPU mesh of an animated LDPRT bake (its joint count from the skin)."""
    return LdprtGpuMesh(renderer, anim.bake, anim.joints, anim.weights, max(1, len(anim.joint_nodes)))
