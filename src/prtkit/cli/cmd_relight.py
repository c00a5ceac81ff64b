"""prtkit relight: per-vertex exit radiance of a bake under a light."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..errors import PrtkitError
from ._args import add_wavelet_light_args, check_bake_and_light, floats, light_files, real
from .relight_deform import add_args as add_deform_args
from .relight_deform import is_ldprt, refuse_deform
from .relight_deform import run as run_ldprt
from .relight_output import write_radiance
from .relight_texture import maybe_relight_texture

OUT_SUFFIXES = (".npz", ".ply", ".glb")


def register(sub) -> None:
    p = sub.add_parser(
        "relight",
        help="exit radiance per vertex (T . L) under a light",
        description="Per-vertex exit radiance of BAKED under an SH light or environment map.",
    )
    p.add_argument("baked", metavar="BAKED", help="a .npz or .glb written by prtkit bake")
    p.add_argument("--light", required=True, metavar="LIGHT", help="light.json or an environment map (.exr/.hdr/...)")
    p.add_argument(
        "--rotate",
        type=floats((1, 2, 3), "--rotate"),
        metavar="Y,P,R",
        help="rotate the light: yaw,pitch,roll in degrees",
    )
    p.add_argument(
        "--view",
        type=floats((3,), "--view"),
        metavar="X,Y,Z",
        help="eye point for a glossy bake (each vertex is seen from it); ignored for diffuse bakes",
    )
    add_wavelet_light_args(p)
    p.add_argument("--set", dest="set_name", metavar="NAME", help="transfer set to use (default: the baked mode)")
    p.add_argument(
        "--exposure",
        type=real("--exposure", -64.0, 64.0),
        default=0.0,
        metavar="EV",
        help="exposure in -64..64 for the vertex colours of .ply/.glb output (radiance * 2**EV)",
    )
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="OUT.npz, OUT.ply, OUT.glb; lightmap .exr|.png")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success (no summary line)")
    add_deform_args(p)
    p.set_defaults(func=run)


def run(args) -> int:
    check_bake_and_light(args.baked, args.light)
    if (done := maybe_relight_texture(args)) is not None:  # a texture bake: radiance per texel or a lightmap
        return done
    if is_ldprt(args.baked):  # an LDPRT bake: its rest pose or the pose --deform MESH (docs/ldprt.md)
        return run_ldprt(args)
    refuse_deform(args)
    from ..io.atomic import check_output
    from ..kinds.registry import load_any_bake
    from ..kinds.sh.glb import save_glb
    from ..kinds.sh.model import Bake, is_matrix_bake
    from ..kinds.sh.relight import relight_bake, relight_glossy_bake, resolve_light
    from ..kinds.wavelet.files import save_colored_glb
    from ..kinds.wavelet.model import WaveletBake
    from ..kinds.wavelet.relight import relight_wavelet_bake, resolve_wavelet_light

    out = Path(args.output)
    if out.suffix.lower() not in OUT_SUFFIXES:
        lightmap = out.suffix.lower() in (".png", ".exr")
        hint = "; a lightmap needs a texture bake, prtkit bake --texture" if lightmap else ""
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use {', '.join(OUT_SUFFIXES)}{hint})")
    check_output(out, [args.baked, *light_files(args.light)])
    any_bake = load_any_bake(args.baked)
    if isinstance(any_bake, WaveletBake):
        wb = any_bake
        for flag, val in (("--view", args.view), ("--set", args.set_name)):
            if val is not None:
                raise PrtkitError(f"{flag} applies to SH bakes only ({args.baked} is a wavelet bake)")
        wlight = resolve_wavelet_light(args.light, wb, args.terms, args.weighting, args.rotate)
        radiance = relight_wavelet_bake(wb, wlight)
    else:
        assert isinstance(any_bake, Bake)  # a texture bake took maybe_relight_texture's path
        bake = any_bake
        for flag, val in (("--terms", args.terms), ("--weighting", args.weighting)):
            if val is not None:
                raise PrtkitError(f"{flag} applies to wavelet bakes only ({args.baked} is an SH bake)")
        glossy = is_matrix_bake(bake)
        if glossy and args.view is None:
            raise PrtkitError(f"{args.baked}: a glossy bake is view-dependent; give the eye point with --view X,Y,Z")
        light = resolve_light(args.light, bake.order, args.rotate)
        if glossy:
            radiance = relight_glossy_bake(bake, light, args.view, args.set_name)
        else:
            radiance = relight_bake(bake, light, args.set_name)

    def write_glb(colours: np.ndarray) -> None:
        if isinstance(any_bake, WaveletBake):
            save_colored_glb(out, any_bake.positions, any_bake.normals, any_bake.faces, colours, any_bake.meta)
        else:
            save_glb(out, any_bake, colors=colours)  # COLOR_0 is linear in glTF

    faces, normals = any_bake.faces, any_bake.normals
    write_radiance(out, radiance, any_bake.positions, faces, normals, args.exposure, write_glb)
    if not args.quiet:
        print(
            f"wrote {out} ({any_bake.n_vertices} vertices, "
            f"mean radiance {', '.join(f'{x:.3g}' for x in radiance.mean(0))})",
            file=sys.stderr,
        )
    return 0
