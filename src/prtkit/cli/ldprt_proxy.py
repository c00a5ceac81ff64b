"""``--raster-proxy`` and ``--proxy-faces``: the far proxy of rasterised self-shadow for LDPRT bakes, the
flags ``prtkit relight --deform`` and ``prtkit animate`` share (their defaults and range from
:mod:`prtkit.kinds.ldprt.params`; docs/ldprt.md, "Rasterised self-shadowing")."""

from __future__ import annotations

from ..errors import PrtkitError
from ..kinds.ldprt.params import DEFAULT_PROXY_FACES, PROXY_FACES_RANGE, RASTER_PROXY
from ._args import positive_int

#: The far-proxy flags and the attributes argparse gives them.
PROXY_FLAGS = (("--raster-proxy", "raster_proxy"), ("--proxy-faces", "proxy_faces"))


def add_raster_proxy_args(p) -> None:
    """``--raster-proxy`` and ``--proxy-faces``, shared by ``prtkit relight`` and ``prtkit animate`` for LDPRT
    bakes (checked by :func:`raster_proxy_of`)."""
    p.add_argument(
        "--raster-proxy",
        choices=RASTER_PROXY,
        default=None,
        help="--self-shadow rasterize: what shadows beyond the radius: nothing (none, the default) or a coarse "
        "copy of the mesh posed with it (mesh; the radius defaults to about one of its triangles)",
    )
    lo, hi = PROXY_FACES_RANGE
    p.add_argument(
        "--proxy-faces",
        type=positive_int("--proxy-faces", lo, hi),
        default=None,
        metavar="N",
        help=f"--raster-proxy mesh: at most N triangles in the coarse copy (default {DEFAULT_PROXY_FACES})",
    )


def raster_proxy_of(args, rasterize: bool) -> tuple[str, int]:
    """(raster_proxy, proxy_faces) of the command line: refuses either flag without ``--self-shadow
    rasterize``, and ``--proxy-faces`` without ``--raster-proxy mesh``, in one line."""
    proxy = getattr(args, "raster_proxy", None)
    faces = getattr(args, "proxy_faces", None)
    if not rasterize:
        for flag, attr in PROXY_FLAGS:
            if getattr(args, attr, None) is not None:
                raise PrtkitError(f"{flag} applies to --self-shadow rasterize")
    if faces is not None and proxy != "mesh":
        raise PrtkitError("--proxy-faces applies to --raster-proxy mesh")
    return proxy or "none", DEFAULT_PROXY_FACES if faces is None else faces


__all__ = ["PROXY_FLAGS", "add_raster_proxy_args", "raster_proxy_of"]
