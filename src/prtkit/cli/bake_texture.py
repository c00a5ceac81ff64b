"""``prtkit bake MESH --texture SIZE``: transfer per texel of a UV atlas (docs/texture-space.md).

A thin layer over :func:`prtkit.kinds.texture.bake_texture_mesh`: the flags, their
checks against the rest of ``prtkit bake`` (diffuse SH only, one mesh, -o),
a summary line and the bake written to ``-o OUT`` (.npz or .glb).
"""

from __future__ import annotations

import sys
import time

from ..errors import PrtkitError
from ._args import positive_int

DEFAULT_PADDING = 4


def add_texture_args(p) -> None:
    """Add the ``--texture`` group to the ``bake`` parser."""
    from ..geometry.params import MAX_TEXTURE, MIN_TEXTURE

    g = p.add_argument_group("texture-space bake (--texture; docs/texture-space.md)")
    g.add_argument(
        "--texture",
        type=positive_int("--texture", MIN_TEXTURE, MAX_TEXTURE),
        metavar="SIZE",
        help=f"bake per texel of a SIZE x SIZE atlas ({MIN_TEXTURE}..{MAX_TEXTURE}) instead of per vertex",
    )
    g.add_argument(
        "--atlas",
        choices=["auto", "uv0"],
        help="auto: a new atlas by xatlas (default); uv0: the mesh's own TEXCOORD_0, checked for overlaps",
    )
    g.add_argument(
        "--padding",
        type=positive_int("--padding", 1, 64),
        metavar="PX",
        help=f"texels between charts and gutter rings dilated around them, 1..64 (default {DEFAULT_PADDING})",
    )


def texture_requested(args) -> bool:
    """Whether the texture flags were given; --atlas/--padding without --texture are refused."""
    if getattr(args, "texture", None) is None:
        for flag, val in (("--atlas", args.atlas), ("--padding", args.padding)):
            if val is not None:
                raise PrtkitError(f"{flag} applies to --texture SIZE only")
        return False
    return True


def run_texture(args, out, opt, kwargs) -> int:
    """Bake one mesh into a texture and write ``out``; refuses what a texture bake does not support."""
    from ..geometry import load_mesh
    from ..kinds.registry import save_bake
    from ..kinds.texture.model import bake_texture_mesh

    refused = (
        ("--basis wavelet", args.basis != "sh"),
        ("--material glossy", kwargs.get("material") is not None),
        ("--mode subsurface", opt.mode == "subsurface"),
        ("--store-all", args.store_all),
        ("--out-dir", out is None),
        ("--adaptive", bool(getattr(args, "adaptive", False))),
        ("--glb-bits", getattr(args, "glb_bits", "auto") not in (None, "auto")),
    )
    for flag, given in refused:
        if given:
            raise PrtkitError(f"{flag}: not supported with --texture (a texture bake is diffuse SH, one mesh, -o OUT)")
    mesh = load_mesh(args.mesh[0], args.crease_angle)
    blockers = [load_mesh(b, args.crease_angle) for b in args.blocker]
    t0 = time.perf_counter()
    bake = bake_texture_mesh(
        mesh,
        args.texture,
        opt,
        atlas=args.atlas or "auto",
        padding=DEFAULT_PADDING if args.padding is None else args.padding,
        blockers=blockers,
        albedo=args.albedo,
        source=args.mesh[0],
        blocker_sources=args.blocker,
    )
    seconds = time.perf_counter() - t0
    save_bake(out, bake)
    if not args.quiet:
        s = bake.stats
        w, h = bake.texture_size
        print(
            f"baked {bake.n_texels} texels of {w}x{h} ({bake.meta['atlas']} atlas in {s['atlas_seconds']:.2f} s, "
            f"{opt.mode}, order {opt.order}, {bake.channels} channel(s), {s.get('buried', 0)} buried) "
            f"in {seconds:.1f} s",
            file=sys.stderr,
        )
        print(f"wrote {out}", file=sys.stderr)
    return 0
