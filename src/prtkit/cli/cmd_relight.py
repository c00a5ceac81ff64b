"""prtkit relight: per-vertex exit radiance of a bake under a light."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

from ..errors import PrtkitError
from ._args import add_wavelet_light_args, check_bake_and_light, floats, light_files, light_source, real
from .relight_deform import add_args as add_deform_args
from .relight_deform import refuse_deform
from .relight_deform import run as run_ldprt
from .relight_output import write_radiance
from .relight_probes import run_probe_relight
from .relight_texture import run_texture
from .summary import add_summary_args, note, reported

OUT_SUFFIXES = (".npz", ".ply", ".glb")


def register(sub) -> None:
    p = sub.add_parser(
        "relight",
        help="exit radiance per vertex (T . L) under a light",
        description="Per-vertex exit radiance of BAKED under an SH light or environment map.",
    )
    p.add_argument("baked", metavar="BAKED", help="a .npz or .glb written by prtkit bake")
    p.add_argument(
        "--light",
        required=True,
        type=light_source,
        metavar="LIGHT",
        help="light.json, an environment map (.exr/.hdr/...) or a bundled HDRI by name (venice_sunset)",
    )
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
    _add_material_args(p)
    p.add_argument("--set", dest="set_name", metavar="NAME", help="transfer set to use (default: the baked mode)")
    p.add_argument(
        "--exposure",
        type=real("--exposure", -64.0, 64.0),
        default=0.0,
        metavar="EV",
        help="exposure in -64..64 for the vertex colours of .ply/.glb output (radiance * 2**EV)",
    )
    p.add_argument(
        "-o", "--output", required=True, metavar="OUT", help="OUT.npz, OUT.ply, OUT.glb; lightmap .exr|.png|.ktx2"
    )
    add_summary_args(p, "print nothing on success (no summary line)")
    add_deform_args(p)
    p.set_defaults(func=reported("relight", run, _fill))


def _add_material_args(p) -> None:
    """``--material glossy --lobe L --specular S --diffuse D``: a shadowed wavelet bake shaded by triple products."""
    p.add_argument(
        "--material",
        choices=("glossy",),
        help="shadowed wavelet bake: shade it with this material toward --view by triple products (no re-bake)",
    )
    p.add_argument("--lobe", metavar="phong:E|blinn:E|halfway:E|ward:A|merl:FILE", help="--material glossy: lobe")
    for name, default in (("specular", 0.5), ("diffuse", 0.5)):
        p.add_argument(
            f"--{name}",
            type=floats((1, 3), f"--{name}", 0.0, 1.0),
            metavar=name[0].upper(),
            help=f"--material glossy: {name} colour, 1 or 3 values in 0..1 (default {default})",
        )


def _material(args, kind):
    """The triple-product material of ``--material`` (None without it); refused on any bake but a wavelet one."""
    if args.material is None:
        for flag in ("lobe", "specular", "diffuse"):
            if getattr(args, flag) is not None:
                raise PrtkitError(f"--{flag}: applies with --material glossy only")
        return None
    kind.require("material", args.baked, "--material applies to shadowed wavelet bakes only")
    from ..kinds.wavelet.triple import triple_material

    return triple_material(args.material, args.lobe, specular=args.specular, diffuse=args.diffuse)


def run(args) -> int:
    from ..kinds.registry import kind_of

    check_bake_and_light(args.baked, args.light)
    kind = kind_of(args.baked)  # the registry decides; each kind has its relight below
    kind.require("relight", args.baked, "relight takes SH, wavelet, texture and LDPRT bakes")
    material = _material(args, kind)
    note(args, kind=kind.name)
    if kind.name != "ldprt":  # --deform, --self-shadow, --raster-radius pose an LDPRT bake only
        refuse_deform(args)
    if kind.name == "texture":  # radiance per texel or a lightmap
        bake = kind.load(Path(args.baked))
        note(args, texels=bake.n_texels, texture_size=[int(s) for s in bake.texture_size])
        return run_texture(args, bake)
    if kind.name == "probes":  # the incident SH per probe, .npz or .json (docs/probes.md)
        return run_probe_relight(args, kind)
    if kind.name == "ldprt":  # its rest pose or the pose --deform MESH (docs/ldprt.md)
        return run_ldprt(args)
    return _run_per_vertex(args, kind, material)


def _run_per_vertex(args, kind, material=None) -> int:
    """A kind relit per vertex (SH, wavelet): its ``relight`` reads the parameters it uses and refuses the rest
    (a ParameterError the CLI prints with the flag); the radiance goes to .npz, .ply or .glb."""
    from ..io.atomic import check_output
    from ..kinds.sh.glb import save_glb
    from ..kinds.wavelet.files import save_colored_glb
    from ..relight.finite import finite_radiance

    out = Path(args.output)
    if out.suffix.lower() not in OUT_SUFFIXES:
        lightmap = out.suffix.lower() in (".png", ".exr", ".ktx2")
        hint = "; a lightmap needs a texture bake, prtkit bake --texture" if lightmap else ""
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use {', '.join(OUT_SUFFIXES)}{hint})")
    check_output(out, [args.baked, *light_files(args.light)])
    bake = kind.load(Path(args.baked))
    params = dict(rotate=args.rotate, eye=args.view, set_name=args.set_name, terms=args.terms, weighting=args.weighting)
    if material is not None:  # the wavelet kind's triple-product route (docs/wavelet.md, "Triple products")
        params["material"] = material
    radiance = finite_radiance(lambda: kind.relight(bake, args.light, **params), args.baked, args.light)

    def write_glb(colours: np.ndarray) -> None:
        if kind.name == "sh":  # the bake itself with COLOR_0 (linear in glTF), still a bake
            save_glb(out, bake, colors=colours)
        else:
            save_colored_glb(out, bake.positions, bake.normals, bake.faces, colours, bake.meta)

    write_radiance(out, radiance, bake.positions, bake.faces, bake.normals, args.exposure, write_glb)
    note(args, outputs=[str(out)], vertices=bake.n_vertices, mean_radiance=radiance.mean(0))
    if not args.quiet:
        print(
            f"wrote {out} ({bake.n_vertices} vertices, "
            f"mean radiance {', '.join(f'{x:.3g}' for x in radiance.mean(0))})",
            file=sys.stderr,
        )
    return 0


def _fill(args, report: dict) -> None:
    """--json of the relights that print their own line (texture, LDPRT): the counts read back."""
    import numpy as np

    if report.get("kind") == "ldprt" and "vertices" not in report:
        from ..kinds.ldprt.glb import load_ldprt

        report["vertices"] = load_ldprt(args.baked).n_vertices
    if "mean_radiance" not in report and Path(args.output).suffix.lower() == ".npz":
        with np.load(args.output) as f:
            report["mean_radiance"] = f["radiance"].mean(0)
