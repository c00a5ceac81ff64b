"""A glossy wavelet bake on the GPU: exit radiance shaded on the CPU per frame toward the camera, drawn as
vertex colours (runtimes/glsl/vertex_color.vert, prt.frag's tone map).

Liu et al. 2004 split the relight into a view-independent part, the row radiances y_r = T_r . L (the sparse
wavelet product, once per light), and a view-dependent one, B = D y_0 + S sum_k g_k(wo) y_k with wo the
direction toward the eye in each vertex's local frame (:func:`prtkit.relight.wavelet_glossy.shade_wavelet_glossy`).
The "light" given at draw time is y (V, R, 3); each draw re-shades it toward ``camera.eye``, so an orbiting
camera (a turntable) sees the highlight move without another product with the light.
"""

from __future__ import annotations

import numpy as np

from ...relight.glossy import view_directions
from ...relight.wavelet_glossy import shade_wavelet_glossy
from .camera import Camera
from .color_gl import ColorMesh


class WaveletGlossyMesh(ColorMesh):
    """A glossy wavelet bake's mesh (any object with the bake's ``positions``, ``normals``, ``faces``,
    ``brdf``, ``diffuse``, ``specular``, ``diffuse_row``); drawn with its row radiances y (V, R, 3) as the
    light: a pixel at a vertex shows the tone-mapped :func:`~prtkit.relight.wavelet_glossy.relight_wavelet_glossy`
    of that vertex toward the camera's eye."""

    def __init__(self, renderer, bake) -> None:
        super().__init__(renderer, bake.positions, bake.faces)
        self.positions = np.asarray(bake.positions, dtype=np.float64)
        self.normals = np.asarray(bake.normals, dtype=np.float64)
        self.brdf = bake.brdf
        self.diffuse, self.specular = bake.diffuse, bake.specular
        self.diffuse_row = bool(bake.diffuse_row)

    def radiance(self, rows: np.ndarray, eye) -> np.ndarray:
        """Exit radiance (V, 3) float32 toward the eye point ``eye`` (3,) from row radiances (V, R, 3)."""
        y = np.asarray(rows, dtype=np.float32)
        view = view_directions(self.positions, eye)
        return shade_wavelet_glossy(
            y, self.brdf, self.normals, view, self.diffuse, self.specular, diffuse_row=self.diffuse_row
        )

    def draw(self, light, camera: Camera, exposure_scale: float, linear: bool) -> None:
        rows = np.asarray(light, dtype=np.float32)
        if rows.ndim != 3 or rows.shape[0] != self.n_vertices or rows.shape[2] != 3:
            raise ValueError(f"row radiance: expected ({self.n_vertices}, R, 3) values, got shape {rows.shape}")
        super().draw(self.radiance(rows, camera.eye), camera, exposure_scale, linear)


__all__ = ["WaveletGlossyMesh"]
