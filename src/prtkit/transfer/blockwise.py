"""Diffuse SH transfer one vertex block at a time: the kernels of streamed, resumable and distributed bakes.

:class:`DiffuseBlocks` holds what every block of a diffuse bake shares (the
Embree scene, the ray pattern, the albedo) and computes one block's rows of
each stage of :func:`prtkit.transfer.bake_diffuse` from nothing but those and
the block's vertex range:

* :meth:`direct` -- the unshadowed (closed form) and shadowed transfer of the block;
* :meth:`bounce` -- one interreflection bounce of the block, gathering the previous
  bounce of *all* traced vertices (an array or a read-only memory map);
* :meth:`combine` -- shadowed + bounce 1 + ... + bounce N of the block, in float64.

A block's rows depend only on the rows' vertices (each vertex's spin is
drawn at its own index of the seeded stream, :func:`vertex_frames` with
``start``), so the result is bit-identical however the vertices are split
into blocks or spread over threads, processes and machines, and equal to
:func:`bake_diffuse`'s for the same options and seed.  The estimator is
Sloan, Kautz & Snyder 2002, sections 4-5 (see :mod:`prtkit.transfer.diffuse`).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np

from .. import sh
from ..geometry.mesh import Mesh, combine
from ..geometry.raycast import RayScene, ray_epsilon
from ..geometry.warp_raycast import make_ray_scene
from .diffuse import unshadowed_transfer
from .exact_sums import ray_sums
from .options import BakeOptions
from .sampling import hemisphere_pattern, vertex_frames
from .tracing import Tracer, vertex_albedo

#: The modes a block bake computes (glossy and subsurface bakes need every vertex at once).
BLOCK_MODES = ("unshadowed", "shadowed", "interreflected")


class DiffuseBlocks:
    """The shared inputs of a diffuse SH bake of ``mesh`` (with ``blockers``), block by block.

    unshadowed : whether :meth:`direct` returns the unshadowed rows too.
    Attributes: ``n_main`` (the mesh's vertices, which get output), ``n_trace`` (the vertices
    traced: the mesh's, plus the blockers' when bounces need their transfer), ``channels``,
    ``n2`` (order**2), ``bouncing``.  Arrays returned are float32 (V_block, C, n2) unless noted.

    Examples
    --------
    Blocks give the rows of the whole bake, bit for bit.

    >>> import numpy as np
    >>> from prtkit.geometry import Mesh
    >>> from prtkit.transfer.blockwise import DiffuseBlocks
    >>> from prtkit.transfer.diffuse import bake_diffuse, unshadowed_transfer
    >>> from prtkit.transfer.options import BakeOptions
    >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), np.tile([0.0, 1, 0], (3, 1)))
    >>> opt = BakeOptions(order=2, rays=16)
    >>> blocks = DiffuseBlocks(tri, opt)
    >>> rows = np.concatenate([blocks.shadowed(0, 2), blocks.shadowed(2, 3)])
    >>> bool(np.array_equal(rows, bake_diffuse(tri, opt).transfer))
    True
    >>> d = blocks.direct(0, 3)
    >>> bool(np.allclose(d["unshadowed"][:, 0], unshadowed_transfer(tri.normals, 2)))
    True
    """

    def __init__(
        self, mesh: Mesh, options: BakeOptions, blockers: Sequence[Mesh] = (), albedo=None, unshadowed: bool = True
    ):
        opt = options.check()
        if opt.mode not in BLOCK_MODES:
            raise ValueError(f"mode: a block bake computes {', '.join(BLOCK_MODES)}, got {opt.mode!r}")
        self.options = opt
        self.channels = opt.channels
        self.n2 = opt.order * opt.order
        meshes = [mesh, *blockers]
        self.n_main = mesh.n_vertices
        self.bouncing = opt.mode == "interreflected" and opt.bounces > 0
        if blockers:
            positions, faces, _ = combine(meshes)
            normals = np.vstack([m.normals for m in meshes])
        else:  # no copies of a large mesh
            positions, faces, normals = mesh.positions, mesh.faces, mesh.normals
        self.n_trace = positions.shape[0] if self.bouncing else self.n_main
        self.positions = positions[: self.n_trace]
        self.normals = normals[: self.n_trace]
        rho = vertex_albedo(mesh, opt.channels, albedo)
        if self.bouncing:
            rho = np.vstack([rho] + [vertex_albedo(b, opt.channels, albedo) for b in blockers])
        self.rho = rho
        self.faces = faces
        #: What built this (mesh, blockers, options, albedo): a Dask worker rebuilds the job from it.
        self.source_arguments = (mesh, list(blockers), opt, albedo, unshadowed)
        self.keep_unshadowed = unshadowed
        self._all_positions = positions
        self._scene: RayScene | None = None
        self._lock = threading.Lock()
        self.eps = ray_epsilon(float(np.linalg.norm(positions.max(0) - positions.min(0))))
        self.pattern = hemisphere_pattern(opt.rays, opt.seed)
        self.y_local = sh.eval_basis(self.pattern, opt.order)  # (R, n2) float64, as bake_diffuse's

    @property
    def scene(self) -> RayScene:
        """The ray scene (Embree, or Warp for ``options.device``) of the mesh and blockers, built on first
        use (a Dask client never needs it).

        >>> from prtkit.geometry import Mesh
        >>> up = np.tile([0.0, 1, 0], (3, 1))
        >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), up)
        >>> blocks = DiffuseBlocks(tri, BakeOptions(order=2, rays=16))
        >>> blocks.scene is blocks.scene  # built once, on first use
        True
        """
        with self._lock:
            if self._scene is None:
                self._scene = make_ray_scene(self._all_positions, self.faces, self.options.device)
            return self._scene

    def _tracer(self, lo: int, hi: int):
        alpha, beta, gamma = vertex_frames(self.normals[lo:hi], self.options.seed, start=lo)
        frames = sh.euler_yxy_matrix(alpha, beta, gamma)
        tracer = Tracer(
            self.scene, self.positions[lo:hi], self.normals[lo:hi], frames, self.pattern, self.eps,
            self.options.max_distance,
        )  # fmt: skip
        return tracer, (alpha, beta, gamma)

    def unshadowed(self, lo: int, hi: int) -> np.ndarray:
        """Rows lo..hi (of the mesh) of the unshadowed transfer, rho/pi A_l Y_k(n) in closed form.

        A vertex facing +Y with albedo 1: Y_0 = 0.282095 and (2/3) 0.488603 = 0.325735 on the y function.

        >>> from prtkit.geometry import Mesh
        >>> up = np.tile([0.0, 1, 0], (3, 1))
        >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), up)
        >>> np.round(DiffuseBlocks(tri, BakeOptions(order=2, rays=16)).unshadowed(0, 1)[0, 0].astype(float), 6).tolist()
        [0.282095, 0.0, 0.325735, 0.0]
        """
        t_un = unshadowed_transfer(self.normals[lo:hi], self.options.order)
        return (self.rho[lo:hi, :, None] * t_un[:, None, :]).astype(np.float32)

    def shadowed(self, lo: int, hi: int) -> np.ndarray:
        """Rows lo..hi (of the traced vertices) of the shadowed transfer: rho/R sum_w V(x, w) Y_k(w).

        Nothing blocks an open triangle: every ray is visible and the DC is Y_0 exactly.

        >>> from prtkit.geometry import Mesh
        >>> up = np.tile([0.0, 1, 0], (3, 1))
        >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), up)
        >>> rows = DiffuseBlocks(tri, BakeOptions(order=2, rays=16)).shadowed(1, 3)
        >>> rows.shape, np.round(rows[:, 0, 0].astype(float), 6).tolist()
        ((2, 1, 4), [0.282095, 0.282095])
        """
        tracer, (alpha, beta, gamma) = self._tracer(lo, hi)
        vis = tracer.visibility(0, hi - lo)
        s_local = ray_sums(vis, self.y_local)  # exact sums: any block split, the same bytes
        t_sh = sh.rotate_euler_yxy(s_local, alpha, beta, gamma) / self.options.rays
        return (self.rho[lo:hi, :, None] * t_sh[:, None, :]).astype(np.float32)

    def direct(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """The direct stages of rows lo..hi: ``unshadowed`` (rows of the mesh only) and ``shadowed``.

        >>> from prtkit.geometry import Mesh
        >>> up = np.tile([0.0, 1, 0], (3, 1))
        >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), up)
        >>> sorted(DiffuseBlocks(tri, BakeOptions(order=2, rays=16)).direct(0, 3))
        ['shadowed', 'unshadowed']
        >>> sorted(DiffuseBlocks(tri, BakeOptions(mode="unshadowed", order=2)).direct(0, 3))
        ['unshadowed']
        """
        out: dict[str, np.ndarray] = {}
        if lo < self.n_main and self.keep_unshadowed:
            out["unshadowed"] = self.unshadowed(lo, min(hi, self.n_main))
        if self.options.mode != "unshadowed":
            out["shadowed"] = self.shadowed(lo, hi)
        return out

    def bounce(self, lo: int, hi: int, prev) -> np.ndarray:
        """Rows lo..hi of the next bounce: rho/R sum over front hits of the previous bounce ``prev``
        (n_trace, C, n2), barycentrically interpolated on the hit triangle (Sloan 2002 section 5).

        An open triangle has nothing to gather light from:

        >>> from prtkit.geometry import Mesh
        >>> up = np.tile([0.0, 1, 0], (3, 1))
        >>> tri = Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, -1]]), np.array([[0, 1, 2]]), up)
        >>> blocks = DiffuseBlocks(tri, BakeOptions(mode="interreflected", order=2, rays=16, bounces=1))
        >>> bool(np.all(blocks.bounce(0, 3, np.ones((3, 1, 4), np.float32)) == 0))
        True
        """
        tracer, _ = self._tracer(lo, hi)
        owner, prim, u, v = tracer.hits(0, hi - lo)[1]
        width = self.channels * self.n2
        acc = np.zeros((hi - lo, width))
        if len(owner):
            f = self.faces[prim]
            flat = np.asarray(prev).reshape(-1, width)
            val = (
                (1 - u - v)[:, None] * flat[f[:, 0]] + u[:, None] * flat[f[:, 1]] + v[:, None] * flat[f[:, 2]]
            )  # fmt: skip
            # Hits are grouped by owner vertex, so a segmented sum replaces a slow np.add.at.
            starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
            acc[owner[starts]] = np.add.reduceat(val.astype(np.float64), starts, axis=0)
        gathered = acc.reshape(hi - lo, self.channels, self.n2) / self.options.rays
        return (self.rho[lo:hi, :, None] * gathered).astype(np.float32)

    @staticmethod
    def combine(shadowed: np.ndarray, bounces: Sequence[np.ndarray]) -> np.ndarray:
        """Interreflected rows: shadowed + bounce 1 + ... + bounce N summed in float64, then float32.

        >>> DiffuseBlocks.combine(np.ones((1, 1, 2)), [np.full((1, 1, 2), 0.25)] * 2).tolist()
        [[[1.5, 1.5]]]
        """
        total = np.asarray(shadowed).astype(np.float64)
        for b in bounces:
            total += np.asarray(b)
        return total.astype(np.float32)
