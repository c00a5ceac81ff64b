"""The LDPRT kind, derived from SH: zonal-harmonic lobes in local frames for deformable meshes (Sloan, Luna
& Snyder 2005; docs/ldprt.md): :class:`LdprtBake`, :func:`fit_ldprt`, its ``.npz`` and skinned ``.glb``.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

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

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "glb": "is_ldprt_file load_ldprt load_ldprt_glb save_ldprt_glb",
        "model": "LdprtBake fit_ldprt ldprt_as_bake load_ldprt_npz pose_frames relight_ldprt_bake save_ldprt_npz",
    }.items()
    for name in names.split()
}


if not TYPE_CHECKING:  # mypy sees the imports above and nothing else

    def __getattr__(name: str) -> object:
        if name not in _SOURCE:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
