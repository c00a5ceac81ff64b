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

The GPU twin is :class:`prtkit.runtimes.gl.GlossyPrtMesh` (shaders/prt_glossy.vert),
evaluated per vertex like the diffuse path, so a pixel on a vertex equals
:func:`relight_glossy` for the camera's eye.
"""

from __future__ import annotations

import numpy as np

from .. import sh
from ..lights.checks import check_light
from ..transfer.material import GlossyMaterial

__all__ = ["check_matrices", "incident_radiance", "reflect", "relight_glossy", "shade", "view_directions"]


def check_matrices(transfer) -> np.ndarray:
    """Transfer matrices (V, 1|3, n^2, n^2) as an array; ValueError for another shape.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.relight import check_matrices
    >>> check_matrices(np.zeros((2, 3, 4, 4))).shape
    (2, 3, 4, 4)
    >>> check_matrices(np.zeros((2, 3, 4)))
    Traceback (most recent call last):
    ...
    ValueError: transfer: expected matrices (V, 1|3, order**2, order**2), got (2, 3, 4)
    """
    t = np.asarray(transfer)
    if t.ndim != 4 or t.shape[1] not in (1, 3) or t.shape[2] != t.shape[3]:
        raise ValueError(f"transfer: expected matrices (V, 1|3, order**2, order**2), got {t.shape}")
    return t


def incident_radiance(transfer, light) -> np.ndarray:
    """Transferred incident radiance M L per vertex and colour: (V, 3, n^2) float32.

    Examples
    --------
    Identity matrices pass the light through unchanged.

    >>> import numpy as np
    >>> from prtkit.relight import incident_radiance
    >>> L = np.arange(12, dtype=float).reshape(4, 3)
    >>> I = incident_radiance(np.broadcast_to(np.eye(4), (2, 1, 4, 4)), L)
    >>> I.shape, I.dtype, bool(np.array_equal(I[0], L.T))
    ((2, 3, 4), dtype('float32'), True)
    """
    t = check_matrices(transfer)
    v, c, n2, _ = t.shape
    L = check_light(light, sh.order_of(n2))
    if c == 1:
        # One BLAS product: (V n2, n2) @ (n2, 3).
        out = (t.reshape(v * n2, n2).astype(np.float32, copy=False) @ L).reshape(v, n2, 3)
        return np.ascontiguousarray(out.transpose(0, 2, 1))
    return np.stack([t[:, k].astype(np.float32, copy=False) @ L[:, k] for k in range(3)], axis=1)


def reflect(view, normals) -> np.ndarray:
    """R = 2 (n.v) n - v for unit view directions v (toward the eye) and normals n, (V, 3).

    Examples
    --------
    Viewed head-on the reflection is the view itself; at 45 degrees it mirrors about n.

    >>> import numpy as np
    >>> from prtkit.relight import reflect
    >>> n = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    >>> v = np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]) / np.array([[1.0], [np.sqrt(2)]])
    >>> bool(np.allclose(reflect(v, n), [[0, 1, 0], [-1 / np.sqrt(2), 1 / np.sqrt(2), 0]]))
    True
    """
    n = np.asarray(normals, dtype=np.float64)
    v = np.asarray(view, dtype=np.float64)
    r = 2.0 * np.einsum("ij,ij->i", n, v)[:, None] * n - v
    return r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-30)


def view_directions(positions, eye) -> np.ndarray:
    """Unit directions (V, 3) from each vertex toward the eye point (3,).

    Examples
    --------
    >>> from prtkit.relight import view_directions
    >>> view_directions([[0.0, 0.0, 0.0], [0.0, 0.0, 5.0]], [0.0, 0.0, 10.0]).tolist()
    [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    """
    e = np.asarray(eye, dtype=np.float64).reshape(-1)
    if e.shape != (3,) or not np.all(np.isfinite(e)):
        raise ValueError(f"eye: expected 3 finite numbers, got {eye!r}")
    d = e[None] - np.asarray(positions, dtype=np.float64)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("eye: the eye point lies on a vertex (no view direction)")
    return d / n


def shade(incident, normals, view, material: GlossyMaterial) -> np.ndarray:
    """Exit radiance (V, 3) float32 from incident radiance (V, 3, n^2), normals and unit view directions.

    Examples
    --------
    Under constant incident radiance L the diffuse term is D L (E = pi L) and the
    glossy term S L (the lobe integrates to one), whatever the view.

    >>> import numpy as np
    >>> from prtkit.relight import shade
    >>> from prtkit.transfer.material import GlossyMaterial
    >>> I = np.zeros((1, 3, 4), np.float32)
    >>> I[0, :, 0] = 2 * np.sqrt(np.pi)  # constant radiance 1
    >>> m = GlossyMaterial("phong", 8.0, diffuse=(0.5, 0.2, 0.0), specular=(0.25, 0.25, 0.25))
    >>> np.round(shade(I, [[0.0, 1.0, 0.0]], [[0.6, 0.8, 0.0]], m).astype(float), 5).tolist()
    [[0.75, 0.45, 0.25]]
    """
    I = np.asarray(incident, dtype=np.float32)
    if I.ndim != 3 or I.shape[1] != 3:
        raise ValueError(f"incident: expected (V, 3, order**2), got {I.shape}")
    order = sh.order_of(I.shape[2])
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
    """Exit radiance (V, 3) toward ``eye`` (a point, 3,) of glossy transfer matrices (V, C, n^2, n^2).

    Examples
    --------
    Identity transfer under a constant light of radiance 1 gives D + S.

    >>> import numpy as np
    >>> from prtkit.lights import constant
    >>> from prtkit.relight import relight_glossy
    >>> from prtkit.transfer.material import GlossyMaterial
    >>> M = np.broadcast_to(np.eye(9), (1, 1, 9, 9))
    >>> m = GlossyMaterial("blinn", 32.0, diffuse=(0.5, 0.5, 0.5), specular=(0.3, 0.3, 0.3))
    >>> B = relight_glossy(M, constant(1.0), [[0, 1, 0]], [[0, 0, 0]], eye=[0, 2, 2], material=m)
    >>> B.shape, np.round(B.astype(float), 5).tolist()
    ((1, 3), [[0.8, 0.8, 0.8]])
    """
    return shade(incident_radiance(transfer, light), normals, view_directions(positions, eye), material)
