"""The LDPRT kind in the registry: zonal lobes in local frames, skinned in a .glb (docs/ldprt.md)."""

from __future__ import annotations

from ..base import BakeKind
from ..common.suffix import by_suffix
from .describe import describe_ldprt
from .glb import is_ldprt_file, load_ldprt, save_ldprt_glb
from .model import LdprtBake, save_ldprt_npz


def save(path, bake: LdprtBake, **options) -> None:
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
