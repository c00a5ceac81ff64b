"""The engine runtime: prtkit's real-time shading as source files for engines (docs/runtime.md).

* ``prtkit.h`` -- C99 / C++ header-only: SH evaluation and rotation (order <= 10), zonal-harmonic
  rotation and convolution, diffuse T.L for dense and CPCA transfer, glossy M.L toward an eye point,
  LDPRT lobes turned by a (skinned) frame, light conversion from and to engine SH bases.
* ``prtkit.glsl``, ``prtkit.hlsl``, ``prtkit.wgsl`` -- shader includes with the same function names
  and storage-buffer layouts: SH evaluation, dense and CPCA diffuse T.L, glossy M.L, LDPRT and the
  engine SH conversions as functions a vertex shader calls, and compute kernels.
* one file per further kind and language, ``prtkit_<kind>.{h,glsl,hlsl,wgsl}`` (:data:`KINDS`): texture-space
  lightmaps, the wavelet sparse product with its top-K light, probe grids (relight, leak-aware trilinear
  interpolation, irradiance) and CPCA-compressed glossy matrices.  ``prtkit.h`` includes its kind headers;
  a shader kind file goes after its language's main file (:func:`source` puts them together).

The files ship as package data; :func:`path` and :func:`files` find them with
:mod:`importlib.resources`, so they work from a checkout, an editable install and a wheel alike.
:func:`source` returns a shader with the compile-time constants its host must put in front of it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["FILES", "KINDS", "path", "files", "source"]

#: The kinds with a file of their own in every language, ``prtkit_<kind>.<ext>``.
KINDS = ("texture", "wavelet", "probes", "glossy_cpca")
_MAIN = ("prtkit.h", "prtkit.glsl", "prtkit.hlsl", "prtkit.wgsl")

#: The runtime's files, by name: the four main files, then each kind's.
FILES = _MAIN + tuple(f"prtkit_{k}{Path(m).suffix}" for k in KINDS for m in _MAIN)


def path(name: str) -> Path:
    """The installed file ``name`` (one of :data:`FILES`); ValueError for another name."""
    if name not in FILES:
        raise ValueError(f"name: expected one of {', '.join(FILES)}, got {name!r}")
    return Path(str(resources.files(__name__) / name))


def files() -> dict[str, Path]:
    """Every file of the runtime, {name: path}."""
    return {name: path(name) for name in FILES}


def source(name: str, order: int, channels: int = 3, pca: int = 0, lobes: int = 0) -> str:
    """The text of shader ``name`` preceded by its constants PRT_ORDER, PRT_CHANNELS, PRT_PCA and PRT_LOBES.

    GLSL gets ``#version 450`` and ``#define`` lines, HLSL ``#define`` lines, WGSL ``const`` declarations
    (WGSL has no preprocessor).  order 1..10, channels 1 or 3, pca >= 0 (CPCA components; 0 when unused),
    lobes 0..4 (LDPRT lobes per vertex; 0 when unused).  A kind's shader (``prtkit_wavelet.wgsl``, ...)
    comes after its language's main file, which it builds on.

    Examples
    --------
    >>> text = source("prtkit_probes.wgsl", 3)
    >>> text.startswith("const PRT_ORDER: u32 = 3u;"), "fn prtEvalSH" in text, "fn prtProbeShade" in text
    (True, True, True)
    """
    if not isinstance(order, int) or not 1 <= order <= 10:
        raise ValueError(f"order: must be an integer 1..10, got {order!r}")
    if channels not in (1, 3):
        raise ValueError(f"channels: must be 1 or 3, got {channels!r}")
    if not isinstance(pca, int) or pca < 0:
        raise ValueError(f"pca: must be an integer >= 0, got {pca!r}")
    if not isinstance(lobes, int) or not 0 <= lobes <= 4:
        raise ValueError(f"lobes: must be an integer 0..4, got {lobes!r}")
    kind_file = name not in _MAIN and name in FILES
    main = "prtkit" + Path(name).suffix
    text = (path(main).read_text() + "\n" + path(name).read_text()) if kind_file else path(name).read_text()
    values = {"PRT_ORDER": order, "PRT_CHANNELS": channels, "PRT_PCA": pca, "PRT_LOBES": lobes}
    if name.endswith(".wgsl"):
        head = "".join(f"const {k}: u32 = {v}u;\n" for k, v in values.items())
    elif name.endswith((".glsl", ".hlsl")) and name in FILES:
        head = "".join(f"#define {k} {v}\n" for k, v in values.items())
        if name.endswith(".glsl"):
            head = "#version 450\n" + head
    else:
        shaders = [f for f in FILES if not f.endswith(".h")]
        raise ValueError(f"name: {name!r} is not a shader ({', '.join(shaders)})")
    return head + text
