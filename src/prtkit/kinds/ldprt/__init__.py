"""The LDPRT kind, derived from SH: zonal-harmonic lobes in local frames for deformable meshes (Sloan, Luna
& Snyder 2005; docs/ldprt.md): :class:`LdprtBake`, :func:`fit_ldprt`, its ``.npz`` and skinned ``.glb``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...lazy import lazy_names

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .glb import is_ldprt_file, load_ldprt, load_ldprt_glb, save_ldprt_glb
    from .model import (
        LdprtBake,
        fit_ldprt,
        ldprt_as_bake,
        load_ldprt_npz,
        pose_frames,
        relight_ldprt_bake,
        save_ldprt_npz,
    )

__all__ = [
    "LdprtBake",
    "fit_ldprt",
    "is_ldprt_file",
    "ldprt_as_bake",
    "load_ldprt",
    "load_ldprt_glb",
    "load_ldprt_npz",
    "pose_frames",
    "relight_ldprt_bake",
    "save_ldprt_glb",
    "save_ldprt_npz",
]

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "glb": "is_ldprt_file load_ldprt load_ldprt_glb save_ldprt_glb",
            "model": "LdprtBake fit_ldprt ldprt_as_bake load_ldprt_npz pose_frames relight_ldprt_bake save_ldprt_npz",
        },
        __all__,
    )
