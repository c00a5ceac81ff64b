"""Haar wavelets on the cube: the all-frequency basis of Ng, Ramamoorthi & Hanrahan 2003.

* :mod:`.cube` -- the cube-map grid (prtkit's frame, docs/environment-maps.md), exact texel solid angles;
* :mod:`.haar` -- the orthonormal 2D non-standard Haar transform per face, supports;
* :mod:`.approx` -- non-linear approximation: the K largest light terms (weighting none | area | transport);
* :mod:`.sparse` -- quantised sparse transfer stored by coefficient, and its dot product with a K-term light.

numpy and scipy only (layer 2, beside :mod:`prtkit.sh`); the baker is :mod:`prtkit.transfer.wavelet`,
the light :mod:`prtkit.lights.wavelet`, the shading :mod:`prtkit.relight.wavelet`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .approx import WEIGHTINGS, check_terms, selection_weights, top_k, truncate
    from .cube import (
        FACE_NAMES,
        MAX_CUBE_SIZE,
        check_cube_size,
        check_sub,
        cube_directions,
        direction_to_face,
        direction_to_texel,
        face_directions,
        face_gl_vectors,
        face_solid_angles,
        grid_solid_angles,
        n_coefficients,
        supersample,
        texel_centres,
        texel_index,
        texel_solid_angles,
    )
    from .haar import cube_to_wavelet, forward_haar, inverse_haar, support_sizes, support_solid_angles, wavelet_to_cube
    from .params import BITS
    from .sparse import (
        RelightForm,
        SparseTransfer,
        check_bits,
        check_terms_arrays,
        quantize,
        sparse_from_dense,
        sparse_from_rows,
        value_dtype,
    )

__all__ = [
    "WEIGHTINGS",
    "check_terms",
    "selection_weights",
    "top_k",
    "truncate",
    "FACE_NAMES",
    "MAX_CUBE_SIZE",
    "check_cube_size",
    "check_sub",
    "cube_directions",
    "direction_to_face",
    "direction_to_texel",
    "face_directions",
    "face_gl_vectors",
    "face_solid_angles",
    "grid_solid_angles",
    "n_coefficients",
    "supersample",
    "texel_centres",
    "texel_index",
    "texel_solid_angles",
    "cube_to_wavelet",
    "forward_haar",
    "inverse_haar",
    "support_sizes",
    "support_solid_angles",
    "wavelet_to_cube",
    "BITS",
    "RelightForm",
    "SparseTransfer",
    "check_terms_arrays",
    "check_bits",
    "quantize",
    "sparse_from_dense",
    "sparse_from_rows",
    "value_dtype",
]

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "approx": "WEIGHTINGS check_terms selection_weights top_k truncate",
            "cube": (
                "FACE_NAMES MAX_CUBE_SIZE check_cube_size check_sub cube_directions direction_to_face "
                "direction_to_texel face_directions face_gl_vectors face_solid_angles grid_solid_angles "
                "n_coefficients supersample texel_centres texel_index texel_solid_angles"
            ),
            "haar": ("cube_to_wavelet forward_haar inverse_haar support_sizes support_solid_angles wavelet_to_cube"),
            "params": "BITS",
            "sparse": (
                "RelightForm SparseTransfer check_bits check_terms_arrays quantize sparse_from_dense "
                "sparse_from_rows value_dtype"
            ),
        },
        __all__,
    )
