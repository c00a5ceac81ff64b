"""prtkit bake: per-vertex PRT transfer for a mesh."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import PrtkitError
from ._args import floats, positive_int, real, seed

#: Bounds of options that cost time without bound (each bounce is a full pass over the mesh).
MAX_BOUNCES = 100
MAX_THREADS = 4096


def register(sub) -> None:
    p = sub.add_parser(
        "bake",
        help="bake per-vertex transfer vectors for a mesh",
        description="Bake diffuse PRT transfer (Sloan 2002) for every vertex of MESH.",
    )
    p.add_argument("mesh", metavar="MESH", help="OBJ, PLY, STL, OFF, glTF or GLB (Draco too)")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="OUT.npz or OUT.glb")
    p.add_argument("--mode", default="shadowed", choices=["unshadowed", "shadowed", "interreflected", "subsurface"])
    p.add_argument(
        "--order",
        type=positive_int("--order", 1, 10),
        default=None,
        help="SH order 1..10 (default 4); glossy: 3..6 (default 5)",
    )
    p.add_argument(
        "--material",
        default="diffuse",
        choices=["diffuse", "glossy"],
        help="diffuse: transfer vectors; glossy: transfer matrices for view-dependent shading (docs/glossy.md)",
    )
    p.add_argument("--lobe", metavar="phong:E|blinn:E", help="glossy lobe and exponent (default phong:16)")
    p.add_argument(
        "--specular",
        type=floats((1, 3), "--specular", 0.0, 1.0),
        metavar="S",
        help="glossy: specular colour, 1 or 3 values in 0..1 (default 0.5)",
    )
    p.add_argument(
        "--diffuse",
        type=floats((1, 3), "--diffuse", 0.0, 1.0),
        metavar="D",
        help="glossy: diffuse albedo, 1 or 3 values in 0..1 (default 0.5)",
    )
    p.add_argument(
        "--bounces",
        type=positive_int("--bounces", 0, MAX_BOUNCES),
        default=1,
        help=f"interreflection bounces 0..{MAX_BOUNCES} (interreflected mode; default 1)",
    )
    p.add_argument(
        "--rays",
        type=positive_int("--rays", 1),
        default=256,
        help="rays per vertex (default 256; at most $PRTKIT_MAX_RAYS, docs/limits.md)",
    )
    p.add_argument("--channels", type=int, choices=[1, 3], default=1, help="1 grey or 3 RGB transfer channels")
    p.add_argument(
        "--albedo",
        type=floats((1, 3), "--albedo", 0.0, 1.0),
        metavar="R,G,B",
        help="diffuse albedo (linear, 0..1), overriding vertex/material colours",
    )
    p.add_argument(
        "--blocker",
        action="append",
        default=[],
        metavar="MESH",
        help="extra mesh that casts shadows and reflects light (no transfer of its own); repeatable",
    )
    p.add_argument("--max-distance", type=float, metavar="D", help="ignore occluders farther than D")
    p.add_argument(
        "--store-all", action="store_true", help="also store the intermediate transfer sets (unshadowed, shadowed)"
    )
    sss = p.add_argument_group("subsurface scattering (--mode subsurface; dipole model, Jensen et al. 2001)")
    sss.add_argument(
        "--material-preset",
        metavar="NAME",
        help="measured material of Jensen et al. 2001: apple, chicken1, chicken2, cream, ketchup, "
        "marble, potato, skimmilk, skin1, skin2, wholemilk",
    )
    sss.add_argument("--sigma-a", type=floats((1, 3), "--sigma-a"), metavar="R,G,B", help="absorption, 1/mm")
    sss.add_argument(
        "--sigma-s-prime", type=floats((1, 3), "--sigma-s-prime"), metavar="R,G,B", help="reduced scattering, 1/mm"
    )
    sss.add_argument(
        "--eta",
        type=real("--eta", hi=10.0, above=1.0),
        help="relative index of refraction, > 1 (default 1.3, also for the presets)",
    )
    sss.add_argument(
        "--length-scale",
        type=real("--length-scale", above=0.0),
        default=1.0,
        metavar="MM",
        help="millimetres per mesh unit (default 1)",
    )
    p.add_argument("--seed", type=seed, default=0, help="random seed, an integer in 0..2**32-1 (default 0)")
    p.add_argument(
        "--threads",
        type=positive_int("--threads", 1, MAX_THREADS),
        help=f"worker threads 1..{MAX_THREADS} (default: all cores)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _dipole(args):
    from ..transfer import Dipole

    if args.material_preset and (args.sigma_a or args.sigma_s_prime):
        raise PrtkitError("--material-preset: give either a preset or --sigma-a/--sigma-s-prime, not both")
    try:
        if args.material_preset:
            d = Dipole.preset(args.material_preset)
            return d if args.eta is None else Dipole.make(d.sigma_a, d.sigma_s_prime, args.eta)
        if not (args.sigma_a and args.sigma_s_prime):
            raise PrtkitError("--mode subsurface: needs --material-preset NAME or both --sigma-a and --sigma-s-prime")
        return Dipole.make(args.sigma_a, args.sigma_s_prime, *(() if args.eta is None else (args.eta,)))
    except ValueError as exc:
        raise PrtkitError(f"--{str(exc).split(':')[0].replace('_', '-')}: {str(exc).split(': ', 1)[1]}") from None


def run(args) -> int:
    from ..bakes import BAKE_SUFFIXES, bake_mesh, save_bake
    from ..geometry import load_mesh
    from ..io.atomic import check_output
    from ..limits import check_limit
    from ..transfer import GLOSSY_ORDERS, BakeOptions, GlossyMaterial

    out = Path(args.output)
    if out.suffix.lower() not in BAKE_SUFFIXES:
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use .npz or .glb)")
    check_output(out, [args.mesh, *args.blocker])
    check_limit("rays", args.rays, f"--rays {args.rays}")
    if args.max_distance is not None and not args.max_distance > 0:
        raise PrtkitError(f"--max-distance: must be > 0, got {args.max_distance}")
    material = None
    if args.material == "glossy":
        if args.albedo is not None:
            raise PrtkitError("--albedo: a glossy material takes --diffuse D and --specular S instead")
        order = 5 if args.order is None else args.order
        if order not in GLOSSY_ORDERS:
            raise PrtkitError(
                f"--order: a glossy bake needs {GLOSSY_ORDERS[0]}..{GLOSSY_ORDERS[-1]} "
                f"(transfer matrices of order**4 floats), got {order}"
            )
        try:
            material = GlossyMaterial.parse(args.lobe or "phong:16", specular=args.specular, diffuse=args.diffuse)
        except ValueError as exc:
            msg = str(exc)
            raise PrtkitError(msg if msg.startswith("--") else f"--{msg}") from None
    else:
        for flag, val in (("--lobe", args.lobe), ("--specular", args.specular), ("--diffuse", args.diffuse)):
            if val is not None:
                raise PrtkitError(f"{flag} applies to --material glossy only (diffuse bakes take --albedo)")
        order = 4 if args.order is None else args.order
    opt = BakeOptions(
        mode=args.mode,
        order=order,
        rays=args.rays,
        bounces=args.bounces,
        channels=args.channels,
        seed=args.seed,
        threads=args.threads,
        max_distance=args.max_distance,
        quiet=args.quiet,
    ).check()
    dipole = _dipole(args) if opt.mode == "subsurface" and material is None else None
    mesh = load_mesh(args.mesh)
    blockers = [load_mesh(b) for b in args.blocker]
    t0 = time.perf_counter()
    bake = bake_mesh(
        mesh,
        opt,
        material=material,
        dipole=dipole,
        length_scale=args.length_scale,
        blockers=blockers,
        albedo=args.albedo,
        store_all=args.store_all,
        source=args.mesh,
        blocker_sources=args.blocker,
        preset=args.material_preset,
    )
    seconds = time.perf_counter() - t0
    save_bake(out, bake)
    if not args.quiet:
        print(_summary(mesh, opt, bake, material, seconds), file=sys.stderr)
        print(f"wrote {out}", file=sys.stderr)
    return 0


def _summary(mesh, opt, bake, material, seconds: float) -> str:
    if material is not None:
        return (
            f"baked {mesh.n_vertices} vertices (glossy {material.lobe}:{material.exponent:g}, {opt.mode}, "
            f"order {opt.order}: {opt.order**4} floats x {opt.channels} channel(s) per vertex) in {seconds:.1f} s"
        )
    stats = bake.stats
    bounces = opt.bounces if opt.mode == "interreflected" and not stats.get("hit_cache") else 0
    rays = stats.get("traced_vertices", 0) * opt.rays * (1 + bounces)
    rate = f", {rays / seconds / 1e6:.2f} Mrays/s" if rays and seconds > 0 else ""
    deg = mesh.stats.get("degenerate_faces", 0)
    return (
        f"baked {mesh.n_vertices} vertices ({opt.mode}, order {opt.order}, {bake.channels} channel(s)) "
        f"in {seconds:.1f} s{rate}; {deg} zero-area faces skipped; normals {mesh.stats.get('normals')}"
    )
