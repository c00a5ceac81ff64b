"""The LDPRT kind in the registry: zonal lobes in local frames, skinned in a .glb (docs/ldprt.md)."""

from __future__ import annotations

from ..base import BakeKind
from ..common.suffix import by_suffix
from .describe import describe_ldprt
from .glb import is_ldprt_file, load_ldprt, save_ldprt_glb
from .model import LdprtBake, save_ldprt_npz


def save(path, bake: LdprtBake, **options) -> None:
    """Write an LDPRT bake as .npz or .glb (by suffix; ``options``, e.g. ``skin``, go to the .glb writer).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.kinds.ldprt.glb import is_ldprt_file
    >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 2)), np.full(3, -1), 2, "x")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save(f"{d}/l.npz", b)
    ...     save(f"{d}/l.glb", b)
    ...     is_ldprt_file(f"{d}/l.npz"), is_ldprt_file(f"{d}/l.glb")
    (True, True)
    """
    writer = by_suffix(path, save_ldprt_npz, save_ldprt_glb)
    writer(path, bake, **options) if writer is save_ldprt_glb else writer(path, bake)


KIND = BakeKind(
    name="ldprt",
    label="LDPRT bake",
    model=LdprtBake,
    sniff=is_ldprt_file,
    load=load_ldprt,
    save=save,
    describe=lambda path, bake: describe_ldprt(path),
    capabilities=frozenset({"relight", "render", "view", "animate"}),
    derived_from="sh",
    doc="docs/ldprt.md",
)
