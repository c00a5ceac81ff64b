"""prtkit bake: per-vertex PRT transfer for a mesh (``-o OUT``) or for many (``--out-dir DIR``, a batch)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import ParameterError, PrtkitError
from ._args import add_crease_angle_arg, floats, mesh_source, positive_int, real, seed
from ._params import flag_of
from .bake_adaptive import adaptive_requested, add_adaptive_args, run_adaptive
from .bake_device import add_device_args, apply_device
from .bake_json import batch_summary, fill_bake
from .bake_pifu import run_pifu
from .bake_probes import add_probe_args, probes_requested, run_probes
from .bake_scale import add_scale_args, check_scale_args, run_scaled
from .bake_texture import add_texture_args, run_texture, texture_requested
from .bake_wavelet_glossy import with_wavelet_glossy
from .summary import add_summary_args, reported

#: Bounds of options that cost time without bound (each bounce is a full pass over the mesh).
MAX_BOUNCES = 100
MAX_THREADS = 4096


def register(sub) -> None:
    from ..transfer import CHANNELS, GLOSSY_ORDER, MODES, ORDER, BakeOptions
    from ..transfer.options import DEFAULT_BITS, DEFAULT_CUBE_SIZE, DEFAULT_LOBE
    from ..wavelet import BITS

    defaults = BakeOptions()  # the library owns every default (docs/architecture.md, rule 3)
    p = sub.add_parser(
        "bake",
        help="bake per-vertex transfer vectors for a mesh",
        description="Bake diffuse PRT transfer (Sloan 2002) for every vertex of MESH: into -o OUT, or, for "
        "any number of meshes in one process, into --out-dir DIR (a batch; docs/baking.md, Batches).",
    )
    p.add_argument(
        "mesh", nargs="+", type=mesh_source, metavar="MESH",
        help="OBJ, PLY, STL, OFF, glTF or GLB (Draco too), or a bundled mesh by name (prtkit info --data)",
    )  # fmt: skip
    p.add_argument("-o", "--output", metavar="OUT", help="OUT.npz or OUT.glb (one MESH); --format pifu: a folder")
    p.add_argument(
        "--out-dir",
        metavar="DIR",
        help="batch: write each MESH to DIR/<stem>.<format>; exit status 1 if any mesh failed",
    )
    p.add_argument("--format", choices=["npz", "glb", "pifu"], help="batch: npz (default) or glb; pifu: PIFu's bounce/")
    p.add_argument("--skip-existing", action="store_true", help="batch: leave meshes whose output exists alone")
    p.add_argument(
        "--basis",
        default="sh",
        choices=["sh", "wavelet"],
        help="sh: spherical harmonics (default); wavelet: Haar wavelets on a cube map, all-frequency "
        "shadows (Ng 2003; docs/wavelet.md)",
    )
    p.add_argument(
        "--cube-size",
        type=positive_int("--cube-size", 1, 128),
        metavar="N",
        help=f"wavelet: cube face size N, a power of two (default {DEFAULT_CUBE_SIZE})",
    )
    p.add_argument(
        "--bits",
        type=int,
        choices=BITS,
        help=f"wavelet: quantisation bits per coefficient (default {DEFAULT_BITS}; 32 = float)",
    )
    p.add_argument(
        "--glb-bits",
        default="auto",
        choices=["auto", "32", "16", "8"],
        help=".glb transfer: float32 or normalized 16/8-bit integers (default auto: 16 for glossy bakes over 16 MiB)",
    )
    p.add_argument(
        "--mode",
        default=defaults.mode,
        choices=MODES,
        help="what the transfer holds: cosine only, + self-shadowing, + interreflection (--bounces), or "
        "subsurface scattering (default %(default)s; docs/baking.md)",
    )
    p.add_argument(
        "--order",
        type=positive_int("--order", ORDER.lo, ORDER.hi),
        default=None,  # the owner's default of the material: ORDER's, GLOSSY_ORDER's (sh_order)
        help=f"SH order {ORDER.lo}..{ORDER.hi} (default {ORDER.default}); "
        f"glossy: {GLOSSY_ORDER.lo}..{GLOSSY_ORDER.hi} (default {GLOSSY_ORDER.default}), order**4 floats a vertex "
        "a channel (40 KB at 10; the memory is checked first, docs/glossy.md)",
    )
    p.add_argument(
        "--material",
        default="diffuse",
        choices=["diffuse", "glossy"],
        help="diffuse: transfer vectors; glossy: transfer matrices for view-dependent shading (docs/glossy.md)",
    )
    p.add_argument("--lobe", metavar="phong:E|blinn:E", help=f"glossy lobe and exponent (default {DEFAULT_LOBE})")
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
        default=defaults.bounces,
        help=f"interreflection bounces 0..{MAX_BOUNCES} (interreflected mode; default %(default)s)",
    )
    p.add_argument(
        "--rays",
        type=positive_int("--rays", 1),
        default=None,
        help=f"rays per vertex (default {defaults.rays}; wavelet: 12 N^2; at most $PRTKIT_MAX_RAYS, docs/limits.md)",
    )
    p.add_argument(
        "--channels",
        type=int,
        choices=CHANNELS,
        default=defaults.channels,
        help="1 grey or 3 RGB transfer channels (default %(default)s)",
    )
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
        type=mesh_source,
        metavar="MESH",
        help="extra mesh that casts shadows and reflects light (no transfer of its own); repeatable",
    )
    add_crease_angle_arg(p)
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
    p.add_argument(
        "--seed", type=seed, default=defaults.seed, help="random seed, an integer in 0..2**32-1 (default %(default)s)"
    )
    p.add_argument(
        "--threads",
        type=positive_int("--threads", 1, MAX_THREADS),
        help=f"worker threads 1..{MAX_THREADS} (default: all cores)",
    )
    add_summary_args(p, "no progress bar, no summary line")
    add_texture_args(p)
    add_adaptive_args(p)
    add_device_args(p)
    add_scale_args(p)
    add_probe_args(p)
    p.set_defaults(func=reported("bake", with_wavelet_glossy(p, run), fill_bake))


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
    except ParameterError as exc:  # the dipole's parameter (sigma_a, preset, ...) as its flag
        raise PrtkitError(f"{flag_of(exc.parameter)}: {exc.problem}") from None


def run(args) -> int:
    from ..io.atomic import check_output
    from ..kinds.common.meta import BAKE_SUFFIXES
    from ..limits import check_limit

    if probes_requested(args):  # a grid of volume probes (cli/bake_probes.py, docs/probes.md)
        return run_probes(args)
    if args.format == "pifu":  # PIFu's bounce/ files, for -o DIR or --out-dir DIR (cli/bake_pifu.py)
        return run_pifu(args, _sh_setup, _run_batch)
    out = None
    if args.output is not None:
        if args.out_dir is not None:
            raise PrtkitError("-o OUT names the output of one mesh: give -o or --out-dir DIR, not both")
        if len(args.mesh) > 1:
            raise PrtkitError(
                f"-o {args.output}: names one output but {len(args.mesh)} meshes were given "
                "(bake several with --out-dir DIR)"
            )
        for flag, given in (("--format", args.format is not None), ("--skip-existing", args.skip_existing)):
            if given:
                raise PrtkitError(f"{flag} applies to --out-dir only (-o OUT takes its format from its suffix)")
        out = Path(args.output)
        if out.suffix.lower() not in BAKE_SUFFIXES:
            raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use .npz or .glb)")
        check_output(out, [args.mesh[0], *args.blocker])
    elif args.out_dir is None:
        raise PrtkitError("no output: give -o OUT (one mesh) or --out-dir DIR (any number of meshes)")
    if args.glb_bits != "auto" and (out is None or out.suffix.lower() != ".glb"):
        raise PrtkitError(f"--glb-bits {args.glb_bits} applies to one -o OUT.glb (.npz and batches keep float32)")
    check_scale_args(args, out)
    if args.rays is not None:
        check_limit("rays", args.rays, f"--rays {args.rays}")
    if args.max_distance is not None and not args.max_distance > 0:
        raise PrtkitError(f"--max-distance: must be > 0, got {args.max_distance}")
    if args.basis == "wavelet":
        opt, kwargs = _wavelet_setup(args, out)
    else:
        opt, kwargs = _sh_setup(args)
    apply_device(args, opt)
    if texture_requested(args):
        return run_texture(args, out, opt, kwargs)
    if adaptive_requested(args):
        return run_adaptive(args, out, opt, kwargs)
    if out is None:
        return _run_batch(args, opt, kwargs)
    if args.basis == "wavelet":
        return _run_wavelet(args, out, opt, kwargs)
    return _run_sh(args, out, opt, kwargs)


def _options(args, **basis):
    """The checked BakeOptions of ``prtkit bake``'s flags common to both bases (mode, bounces, channels, seed,
    threads, max distance, quiet), plus ``basis``: the SH bake's order and rays; BakeOptions' defaults else."""
    from ..transfer import BakeOptions

    return BakeOptions(
        mode=args.mode,
        bounces=args.bounces,
        channels=args.channels,
        seed=args.seed,
        threads=args.threads,
        max_distance=args.max_distance,
        quiet=args.quiet,
        **basis,
    ).check()


def sh_order(args) -> int:
    """The SH order of ``prtkit bake``: ``--order``, else its owner's default for ``--material``
    (``transfer.ORDER``, ``transfer.GLOSSY_ORDER``); a glossy order out of range is refused naming ``order``."""
    from ..transfer import GLOSSY_ORDER, ORDER, check_glossy_order

    if args.material != "glossy":
        return ORDER.default if args.order is None else args.order
    return check_glossy_order(GLOSSY_ORDER.default if args.order is None else args.order)


def _sh_setup(args):
    """The BakeOptions and bake_mesh's keyword arguments of an SH bake; refuses the wavelet-only flags."""
    from ..transfer import BakeOptions, GlossyMaterial
    from ..transfer.material import DEFAULT_LOBE

    for flag, val in (("--cube-size", args.cube_size), ("--bits", args.bits)):
        if val is not None:
            raise PrtkitError(f"{flag} applies to --basis wavelet only")
    args.rays = BakeOptions().rays if args.rays is None else args.rays
    material = None
    if args.material == "glossy":
        if args.albedo is not None:
            raise PrtkitError("--albedo: a glossy material takes --diffuse D and --specular S instead")
        order = sh_order(args)
        try:
            material = GlossyMaterial.parse(args.lobe or DEFAULT_LOBE, specular=args.specular, diffuse=args.diffuse)
        except ValueError as exc:
            msg = str(exc)
            raise PrtkitError(msg if msg.startswith("--") else f"--{msg}") from None
    else:
        for flag, val in (("--lobe", args.lobe), ("--specular", args.specular), ("--diffuse", args.diffuse)):
            if val is not None:
                raise PrtkitError(f"{flag} applies to --material glossy only (diffuse bakes take --albedo)")
        order = sh_order(args)
    opt = _options(args, order=order, rays=args.rays)
    dipole = _dipole(args) if opt.mode == "subsurface" and material is None else None
    kwargs = dict(
        material=material,
        dipole=dipole,
        length_scale=args.length_scale,
        albedo=args.albedo,
        store_all=args.store_all,
        preset=args.material_preset,
    )
    return opt, kwargs


def _run_sh(args, out: Path, opt, kwargs) -> int:
    from ..geometry import load_mesh
    from ..kinds.registry import save_bake
    from ..kinds.sh.build import bake_mesh

    mesh = load_mesh(args.mesh[0], args.crease_angle)
    blockers = [load_mesh(b, args.crease_angle) for b in args.blocker]
    if (done := run_scaled(args, out, opt, kwargs, mesh, blockers)) is not None:
        return done
    t0 = time.perf_counter()
    bake = bake_mesh(mesh, opt, blockers=blockers, source=args.mesh[0], blocker_sources=args.blocker, **kwargs)
    seconds = time.perf_counter() - t0
    save_bake(out, bake, glb_bits=args.glb_bits if args.glb_bits == "auto" else int(args.glb_bits))
    if not args.quiet:
        print(_summary(mesh, opt, bake, kwargs["material"], seconds), file=sys.stderr)
        print(f"wrote {out}", file=sys.stderr)
    return 0


def _wavelet_setup(args, out: Path | None):
    """``--basis wavelet``: refuse the SH-only flags; the BakeOptions and bake_wavelet_mesh's keyword arguments."""
    from ..limits import check_limit
    from ..transfer.wavelet import DEFAULT_BITS, DEFAULT_CUBE_SIZE, WAVELET_MODES, default_rays
    from ..wavelet import check_cube_size

    sh_only = (
        ("--order", args.order is not None),
        ("--material glossy", args.material != "diffuse"),
        ("--lobe", args.lobe is not None),
        ("--specular", args.specular is not None),
        ("--diffuse", args.diffuse is not None),
        ("--store-all", args.store_all),
        ("--material-preset", args.material_preset is not None),
        ("--sigma-a", args.sigma_a is not None),
        ("--sigma-s-prime", args.sigma_s_prime is not None),
        ("--eta", args.eta is not None),
        ("--length-scale", args.length_scale != 1.0),
    )
    for flag, given in sh_only:
        if given:
            raise PrtkitError(f"{flag} applies to --basis sh only (a wavelet bake is diffuse, docs/wavelet.md)")
    if args.mode not in WAVELET_MODES:
        raise PrtkitError(f"--mode {args.mode}: --basis wavelet bakes {', '.join(WAVELET_MODES)}")
    if args.glb_bits != "auto":
        raise PrtkitError("--glb-bits applies to SH bakes (a wavelet .glb keeps the --bits quantisation)")
    try:
        n = check_cube_size(DEFAULT_CUBE_SIZE if args.cube_size is None else args.cube_size, "cube-size")
    except ValueError as exc:
        raise PrtkitError(f"--{exc}") from None
    rays = default_rays(n) if args.rays is None else args.rays
    check_limit("rays", rays, f"--rays {rays}")
    opt = _options(args)  # a wavelet bake's rays and cube size go to bake_wavelet_mesh
    bits = DEFAULT_BITS if args.bits is None else args.bits
    return opt, dict(cube_size=n, rays=rays, bits=bits, albedo=args.albedo)


def _run_wavelet(args, out: Path, opt, kwargs) -> int:
    from ..geometry import load_mesh
    from ..kinds.registry import save_bake
    from ..kinds.wavelet.build import bake_wavelet_mesh
    from ..limits import check_limit

    n = kwargs["cube_size"]
    mesh = load_mesh(args.mesh[0], args.crease_angle)
    blockers = [load_mesh(b, args.crease_angle) for b in args.blocker]
    if args.mode == "interreflected":  # the gather is dense: V x C x 6 N^2 float64 per bounce
        v = mesh.n_vertices + sum(b.n_vertices for b in blockers)
        check_limit("array_bytes", v * args.channels * 6 * n * n * 8, "interreflected wavelet transfer")
    t0 = time.perf_counter()
    bake = bake_wavelet_mesh(mesh, opt, blockers=blockers, source=args.mesh[0], blocker_sources=args.blocker, **kwargs)
    seconds = time.perf_counter() - t0
    save_bake(out, bake)
    if not args.quiet:
        t = bake.transfer
        print(
            f"baked {mesh.n_vertices} vertices (wavelet, {opt.mode}, cube {n}: {t.n_coefficients} coefficients, "
            f"{t.bits} bits, {t.nonzero_fraction:.1%} non-zero, {t.nbytes:,} bytes) in {seconds:.1f} s",
            file=sys.stderr,
        )
        print(f"wrote {out}", file=sys.stderr)
    return 0


def _run_batch(args, opt, kwargs) -> int:
    """``--out-dir DIR``: every MESH into DIR/<stem>.<format> by bakes.bake_batch; 1 if any failed."""
    from ..io.atomic import renames_at_once
    from ..scale.batch import bake_batch, escaped, shown

    def report(r) -> None:  # one line per mesh: names with a newline or control character come escaped
        if r.status == "failed":
            print(f"prtkit: error: {escaped(str(r.error))}", file=sys.stderr)
        elif args.quiet:
            return
        elif r.status == "skipped":
            print(f"{shown(r.source)}: skipped, {shown(r.output)} exists", file=sys.stderr)
        else:
            line = f"{shown(r.source)}: {r.vertices} vertices in {r.seconds:.1f} s -> {shown(r.output)}"
            print(line, file=sys.stderr)

    t0 = time.perf_counter()
    with renames_at_once():  # each mesh's output as it is finished: a stopped batch keeps them (docs/baking.md)
        results = bake_batch(
            args.mesh,
            args.out_dir,
            opt,
            args.format or "npz",
            skip_existing=args.skip_existing,
            on_result=report,
            basis=args.basis,
            blockers=args.blocker,
            crease_angle=args.crease_angle,
            **kwargs,
        )
    return batch_summary(args, results, time.perf_counter() - t0)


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
