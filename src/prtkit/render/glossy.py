"""View-dependent shading of glossy transfer matrices (Sloan, Kautz & Snyder 2002, section 6).

For a vertex with normal n, transfer matrix M (global frame), material
(D, S, lobe) and unit view direction v (from the vertex toward the eye):

    L_in = M L                                     (transferred incident radiance, SH)
    B    = D/pi  sum_k A_l      L_in,k y_k(n)      (diffuse: clamped-cosine convolution at n)
         + S     sum_k a_l      L_in,k y_k(R)      (glossy: the seed's sum_i alpha_i G*_i (M L)_i y_i(R))
    R    = 2 (n.v) n - v

A_l = prtkit.sh.clamped_cosine, a_l = prtkit.sh.phong (Funk-Hecke factors of
the normalised lobe, a_0 = 1).  One-channel matrices are shared by the three
colours of L; D and S colour the result.

The GPU twin is :class:`GlossyPrtMesh` (shaders/prt_glossy.vert), evaluated
per vertex like the diffuse path, so a pixel on a vertex equals
:func:`relight_glossy` for the camera's eye.
"""

from __future__ import annotations

import math

import numpy as np

from .. import sh
from ..errors import PrtkitError
from ..transfer.glossy import GlossyMaterial

__all__ = [
    "GlossyMaterial",
    "GlossyPrtMesh",
    "incident_radiance",
    "material_of",
    "reflect",
    "relight_glossy",
    "shade",
    "view_directions",
]


def material_of(bake) -> GlossyMaterial | None:
    """The glossy material of a bake (None for a diffuse bake)."""
    m = (bake.meta or {}).get("material")
    if m is None or (isinstance(m, dict) and m.get("type", "diffuse") == "diffuse"):
        return None
    return GlossyMaterial.from_meta(m)


def _check_matrices(transfer) -> np.ndarray:
    t = np.asarray(transfer)
    if t.ndim != 4 or t.shape[1] not in (1, 3) or t.shape[2] != t.shape[3]:
        raise ValueError(f"transfer: expected matrices (V, 1|3, order**2, order**2), got {t.shape}")
    return t


def _check_light(light, n2: int) -> np.ndarray:
    L = np.asarray(light, dtype=np.float32)
    if L.ndim != 2 or L.shape[1] != 3:
        raise ValueError(f"light: expected shape (order**2, 3), got {L.shape}")
    if L.shape[0] != n2:
        raise ValueError(
            f"light: order {int(round(L.shape[0] ** 0.5))} does not match the transfer's order {int(round(n2**0.5))}"
        )
    return L


def incident_radiance(transfer, light) -> np.ndarray:
    """Transferred incident radiance M L per vertex and colour: (V, 3, n^2) float32."""
    t = _check_matrices(transfer)
    v, c, n2, _ = t.shape
    L = _check_light(light, n2)
    if c == 1:
        # One BLAS product: (V n2, n2) @ (n2, 3).
        out = (t.reshape(v * n2, n2).astype(np.float32, copy=False) @ L).reshape(v, n2, 3)
        return np.ascontiguousarray(out.transpose(0, 2, 1))
    return np.stack([t[:, k].astype(np.float32, copy=False) @ L[:, k] for k in range(3)], axis=1)


def reflect(view, normals) -> np.ndarray:
    """R = 2 (n.v) n - v for unit view directions v (toward the eye) and normals n, (V, 3)."""
    n = np.asarray(normals, dtype=np.float64)
    v = np.asarray(view, dtype=np.float64)
    r = 2.0 * np.einsum("ij,ij->i", n, v)[:, None] * n - v
    return r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-30)


def view_directions(positions, eye) -> np.ndarray:
    """Unit directions (V, 3) from each vertex toward the eye point (3,)."""
    e = np.asarray(eye, dtype=np.float64).reshape(-1)
    if e.shape != (3,) or not np.all(np.isfinite(e)):
        raise ValueError(f"eye: expected 3 finite numbers, got {eye!r}")
    d = e[None] - np.asarray(positions, dtype=np.float64)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("eye: the eye point lies on a vertex (no view direction)")
    return d / n


def shade(incident, normals, view, material: GlossyMaterial) -> np.ndarray:
    """Exit radiance (V, 3) float32 from incident radiance (V, 3, n^2), normals and unit view directions."""
    I = np.asarray(incident, dtype=np.float32)
    if I.ndim != 3 or I.shape[1] != 3:
        raise ValueError(f"incident: expected (V, 3, order**2), got {I.shape}")
    order = int(round(math.sqrt(I.shape[2])))
    n = np.asarray(normals, dtype=np.float64)
    l_of_k = sh.bands(order)
    bd = (sh.eval_basis(n, order) * material.diffuse_factors(order)[l_of_k]).astype(np.float32)
    bs = (sh.eval_basis(reflect(view, n), order) * material.lobe_factors(order)[l_of_k]).astype(np.float32)
    dif = np.einsum("vck,vk->vc", I, bd)
    spec = np.einsum("vck,vk->vc", I, bs)
    return (dif * np.asarray(material.diffuse, np.float32) + spec * np.asarray(material.specular, np.float32)).astype(
        np.float32
    )


def relight_glossy(transfer, light, normals, positions, eye, material: GlossyMaterial) -> np.ndarray:
    """Exit radiance (V, 3) toward ``eye`` (a point, 3,) of glossy transfer matrices (V, C, n^2, n^2)."""
    return shade(incident_radiance(transfer, light), normals, view_directions(positions, eye), material)


def relight_glossy_bake(bake, light, eye, set_name: str | None = None) -> np.ndarray:
    """Exit radiance (V, 3) of a glossy :class:`~prtkit.io.bakefile.Bake` toward ``eye``; a CPCA-compressed
    bake is relit from its compressed form (prtkit.compress.matrix)."""
    material = material_of(bake)
    if material is None:
        raise PrtkitError("this bake is diffuse (no glossy material); relight it without --view")
    if bake.compressed is not None and (set_name is None or set_name == bake.mode):
        from ..compress.matrix import relight_compressed

        return relight_compressed(bake.compressed, light, bake.normals, bake.positions, eye, material)
    return relight_glossy(bake.transfer_set(set_name), light, bake.normals, bake.positions, eye, material)


# --------------------------------------------------------------------------- GPU


def pack_matrices(transfer, quads: int) -> np.ndarray:
    """(V, C, n2, n2) -> (V * C * n2 * quads, 4) float32 texels in the layout of prt_glossy.vert."""
    t = np.asarray(transfer, dtype=np.float32)
    v, c, n2, _ = t.shape
    out = np.zeros((v, c, n2, quads * 4), np.float32)
    out[..., :n2] = t
    return out.reshape(v * c * n2 * quads, 4)


class GlossyPrtMesh:
    """A glossy bake's mesh on the GPU of an :class:`~prtkit.render.gl.OffscreenRenderer`.

    ``positions``, ``normals`` (V, 3), ``faces`` (F, 3), ``transfer``
    (V, C, n2, n2), ``material``.  Drawn by ``renderer.render(mesh, light,
    camera, ...)`` like a diffuse :class:`~prtkit.render.gl.PrtMesh`; the view
    direction of each vertex is toward ``camera.eye``.
    """

    def __init__(self, renderer, positions, normals, faces, transfer, material: GlossyMaterial):
        from . import gl

        t = _check_matrices(transfer)
        p = np.asarray(positions, dtype=np.float32)
        nrm = np.asarray(normals, dtype=np.float32)
        f = np.asarray(faces)
        if t.shape[0] != len(p) or nrm.shape != p.shape:
            raise ValueError(f"transfer {t.shape}, positions {p.shape} and normals {nrm.shape} do not agree")
        if f.ndim != 2 or f.shape[1] != 3 or (f.size and (f.min() < 0 or f.max() >= len(p))):
            raise ValueError(f"faces: expected (F, 3) indices into {len(p)} vertices")
        self.order = int(round(math.sqrt(t.shape[2])))
        if self.order**2 != t.shape[2]:
            raise ValueError(f"transfer: {t.shape[2]} is not a square order**2")
        self.renderer = renderer
        self.material = material
        self.channels = int(t.shape[1])
        self.quads = -(-t.shape[2] // 4)
        self.n_vertices = len(p)
        self.bounds = gl.bounding_sphere(p)
        self.program = renderer.program(
            "prt_glossy.vert",
            "prt.frag",
            {"PRT_CHANNELS": self.channels, "PRT_QUADS": self.quads, "PRT_ORDER": self.order},
        )
        self.texture, self.tex_width = gl.transfer_texture(
            renderer.ctx, pack_matrices(t, self.quads), f"{len(p)} vertices x {self.channels} matrices"
        )
        ctx = renderer.ctx
        self.vbo = ctx.buffer(np.hstack([p, nrm]).astype(np.float32).tobytes())
        self.ibo = ctx.buffer(f.astype(np.uint32).tobytes())
        self.vao = ctx.vertex_array(
            self.program, [(self.vbo, "3f 3f", "aPosition", "aNormal")], index_buffer=self.ibo, index_element_size=4
        )

    def draw(self, light, camera, exposure_scale: float, linear: bool) -> None:
        from .gl import _pack_light

        L = np.asarray(light)
        if L.ndim != 2 or L.shape[1] != 3:
            raise ValueError(f"light: expected shape (order**2, 3), got {L.shape}")
        if L.shape[0] != self.order**2:
            raise ValueError(
                f"light: order {int(round(math.sqrt(L.shape[0])))} does not match the transfer's "
                f"order {self.order}; re-project it with 'prtkit light SOURCE --order {self.order}'"
            )
        prog, m = self.program, self.material
        prog["uViewProj"].write(camera.view_projection.T.astype(np.float32).tobytes())
        prog["uLight"].write(_pack_light(L, self.quads).tobytes())
        prog["uTexWidth"].value = self.tex_width
        prog["uEye"].value = tuple(float(x) for x in camera.eye)
        prog["uDiffuseFactors"].write(m.diffuse_factors(self.order).astype(np.float32).tobytes())
        prog["uLobeFactors"].write(m.lobe_factors(self.order).astype(np.float32).tobytes())
        prog["uDiffuse"].value = tuple(m.diffuse)
        prog["uSpecular"].value = tuple(m.specular)
        prog["uExposureScale"].value = exposure_scale
        prog["uOutputLinear"].value = int(linear)
        prog["uTransfer"].value = 0
        self.texture.use(0)
        self.vao.render()

    def release(self) -> None:
        for o in (self.vao, self.vbo, self.ibo, self.texture):
            o.release()
