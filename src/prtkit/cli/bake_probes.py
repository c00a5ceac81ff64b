"""``prtkit bake SCENE --probes auto|NX,NY,NZ``: a grid of volume PRT probes (docs/probes.md).

A thin layer over :func:`prtkit.kinds.probes.bake_probes`: the flags (``--probes``, ``--bounds``,
``--spacing``), their checks against the rest of ``prtkit bake`` (one scene, -o OUT.npz, shadowed or
interreflected), a summary line and the grid written to ``-o``, in memory or streamed (``--stream``,
``--resume``, ``--scheduler``: :func:`prtkit.scale.probes_stream.bake_probes_streamed`).  ``cmd_bake``
registers the flags with :func:`add_probe_args` and hands over to :func:`run_probes` when
:func:`probes_requested`.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..errors import ParameterError, PrtkitError
from ._args import floats, real
from .summary import note


def _counts(text: str):
    if text == "auto":
        return "auto"
    try:
        c = [int(x) for x in text.split(",")]
    except ValueError:
        c = []
    if len(c) != 3 or min(c) < 1:
        raise argparse.ArgumentTypeError(f"--probes: expected auto or NX,NY,NZ (three counts >= 1), got {text!r}")
    return tuple(c)


def add_probe_args(p) -> None:
    """Add the ``--probes`` group to the ``bake`` parser."""
    g = p.add_argument_group("volume probes (--probes; docs/probes.md)")
    g.add_argument(
        "--probes",
        type=_counts,
        metavar="auto|NX,NY,NZ",
        help="bake a grid of incident-light probes in the scene instead of per-vertex transfer: NX x NY x NZ "
        "cells of --bounds, or auto (cells of --spacing, default the longest side / 8)",
    )
    g.add_argument(
        "--bounds",
        type=floats((6,), "--bounds"),
        metavar="XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX",
        help="the box the probes fill (default: the scene's bounding box)",
    )
    g.add_argument("--spacing", type=real("--spacing", above=0.0), metavar="S", help="--probes auto: cell size")


def probes_requested(args) -> bool:
    """Whether ``--probes`` was given; --bounds/--spacing without it are refused."""
    if getattr(args, "probes", None) is None:
        for flag, val in (("--bounds", args.bounds), ("--spacing", args.spacing)):
            if val is not None:
                raise PrtkitError(f"{flag} applies to --probes only")
        return False
    return True


def _refuse(args) -> None:
    refused = (
        ("--basis wavelet", args.basis != "sh"),
        ("--material glossy", args.material != "diffuse"),
        ("--mode " + str(args.mode), args.mode not in ("shadowed", "interreflected")),
        ("--channels 3", args.channels != 1),
        ("--store-all", args.store_all),
        ("--out-dir", args.out_dir is not None),
        ("--format", args.format is not None),
        ("--skip-existing", args.skip_existing),
        ("--glb-bits", args.glb_bits not in (None, "auto")),
        ("--texture", getattr(args, "texture", None) is not None),
        ("--adaptive", bool(getattr(args, "adaptive", False))),
    )
    for flag, given in refused:
        if given:
            raise PrtkitError(
                f"{flag}: not supported with --probes (a probe grid is shadowed or interreflected grey SH, "
                "one scene, -o OUT.npz)"
            )
    if args.albedo is not None and args.mode != "interreflected":
        raise PrtkitError("--albedo applies to --probes with --mode interreflected (the surfaces' reflectance)")
    if args.spacing is not None and args.probes != "auto":
        raise PrtkitError("--spacing applies to --probes auto only (NX,NY,NZ gives the cells)")
    if getattr(args, "scheduler", None) is not None:
        from ..scale.distributed import parse_scheduler

        parse_scheduler(args.scheduler)


def _streamed(args, mesh, out, kwargs):
    """``--stream``, ``--resume``, ``--scheduler``: the blocks of probes through a checkpoint (and Dask)."""
    from ..scale.probes_stream import bake_probes_streamed

    runner = None
    if args.scheduler is not None:
        from ..scale.distributed import DaskRunner

        try:
            runner = DaskRunner(args.scheduler)
        except ParameterError:  # DaskRunner's own ("cannot connect"): main() prints it with its flag
            raise
        except ValueError as exc:  # distributed's own parse of the address
            raise PrtkitError(f"--scheduler {args.scheduler}: not a scheduler address ({exc})") from None
    try:
        return bake_probes_streamed(mesh, out, args.probes, resume=args.resume, runner=runner, scene=mesh, **kwargs)
    except KeyboardInterrupt:
        print(f"prtkit: checkpoint kept in {out.name}.partial (continue with --resume)", file=sys.stderr)
        raise
    finally:
        if runner is not None:
            runner.close()


def run_probes(args) -> int:
    """Bake the probe grid of ``args.mesh[0]`` and write ``-o OUT.npz``."""
    from ..geometry import load_mesh
    from ..io.atomic import check_output
    from ..kinds.probes import bake_probes
    from ..kinds.registry import save_bake
    from ..transfer import ORDER
    from ..transfer.probes import PROBE_RAYS

    _refuse(args)
    if args.output is None:
        raise PrtkitError("--probes: no output: give -o OUT.npz")
    if len(args.mesh) > 1:
        raise PrtkitError(f"--probes: one scene, got {len(args.mesh)} meshes (give the others as --blocker)")
    out = Path(args.output)
    if out.suffix.lower() not in (".npz", ".glb"):
        raise PrtkitError(f"{out}: a probe grid is written as .npz or .glb (docs/probes.md)")
    check_output(out, [args.mesh[0], *args.blocker])
    bounds = None if args.bounds is None else (args.bounds[:3], args.bounds[3:])
    mesh = load_mesh(args.mesh[0], args.crease_angle)
    blockers = [load_mesh(b, args.crease_angle) for b in args.blocker]
    interreflected = args.mode == "interreflected"
    kwargs = dict(
        bounds=bounds,
        spacing=args.spacing,
        order=ORDER.default if args.order is None else args.order,
        rays=PROBE_RAYS.default if args.rays is None else args.rays,
        seed=args.seed,
        mode=args.mode,
        bounces=args.bounces if interreflected else 1,
        albedo=args.albedo,
        blockers=blockers,
        max_distance=args.max_distance,
        threads=args.threads,
        device=getattr(args, "device", "cpu"),
        quiet=args.quiet,
        source=args.mesh[0],
    )
    t0 = time.perf_counter()
    if args.stream or args.resume or getattr(args, "scheduler", None) is not None:
        bake = _streamed(args, mesh, out, kwargs)
    else:
        bake = bake_probes(mesh, args.probes, **kwargs)
        save_bake(out, bake, scene=mesh)  # a .glb carries the scene for the viewer; a .npz ignores it
    seconds = time.perf_counter() - t0
    nx, ny, nz = bake.counts
    note(args, meshes=1, baked=1, skipped=0, failed=0, errors=[], kind="probes", probes=bake.n_probes,
         grid=[nx, ny, nz], moved=int(bake.moved.sum()), invalid=int((~bake.valid).sum()))  # fmt: skip
    if not args.quiet:
        print(
            f"baked {bake.n_probes} probes ({nx}x{ny}x{nz}, order {bake.order}, {bake.rays} rays, "
            f"{int(bake.moved.sum())} moved out of geometry, {int((~bake.valid).sum())} invalid) in {seconds:.1f} s",
            file=sys.stderr,
        )
        print(f"wrote {out}", file=sys.stderr)
    return 0
