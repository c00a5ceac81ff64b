"""``prtkit bake`` at scale: ``--stream``, ``--resume`` and ``--scheduler`` (docs/scale.md).

A thin layer over :func:`prtkit.scale.stream.bake_streamed` and
:class:`prtkit.scale.distributed.DaskRunner`; ``cmd_bake`` calls
:func:`add_scale_args`, :func:`check_scale_args` and :func:`run_scaled`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import ParameterError, PrtkitError


def add_scale_args(p) -> None:
    """Add the flags of bounded-memory, resumable and distributed bakes to the ``bake`` parser."""
    g = p.add_argument_group("scale (one mesh, -o OUT; diffuse SH bakes; docs/scale.md)")
    g.add_argument(
        "--stream",
        action="store_true",
        help="bake in vertex blocks streamed to a checkpoint OUT.partial/ (bounded memory); chosen by itself "
        "when the transfer sets reach 64 MiB (about 1M vertices at order 4, grey)",
    )
    g.add_argument(
        "--resume",
        action="store_true",
        help="continue the checkpoint OUT.partial/ of an interrupted bake of the same inputs (implies --stream)",
    )
    g.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="bake the blocks on Dask distributed: a scheduler address (tcp://host:8786) or local:N for a "
        "LocalCluster of N workers (implies --stream)",
    )


def check_scale_args(args, out: Path | None) -> None:
    """Refuse, before any work, the scale flags where they do not apply (a batch, a wavelet bake)."""
    given = [f for f, v in (("--stream", args.stream), ("--resume", args.resume), ("--scheduler", args.scheduler)) if v]
    if not given:
        return
    if out is None:
        raise PrtkitError(f"{given[0]} applies to one mesh (-o OUT), not to a batch (--out-dir)")
    if args.basis != "sh":
        raise PrtkitError(f"{given[0]} applies to --basis sh only (a wavelet bake is baked in memory)")
    for flag, on in (
        ("--texture", getattr(args, "texture", None) is not None),
        ("--adaptive", bool(getattr(args, "adaptive", False))),
    ):
        if on:  # these bakes run in memory: the flag would be ignored
            raise PrtkitError(f"{given[0]}: not with {flag} (texture-space and adaptive bakes are baked in memory)")
    if args.scheduler is not None:
        from ..scale.distributed import parse_scheduler

        parse_scheduler(args.scheduler)


def run_scaled(args, out: Path, opt, kwargs, mesh, blockers) -> int | None:
    """Bake ``mesh`` streamed when asked or when it is large (:func:`~prtkit.scale.stream.should_stream`);
    None to let ``cmd_bake`` bake it in memory."""
    from ..scale.stream import bake_streamed, can_stream, should_stream

    forced = args.stream or args.resume or args.scheduler is not None
    material = kwargs["material"]
    if forced:
        why = can_stream(opt, material)
        if why is not None:
            flag = "--scheduler" if args.scheduler else ("--resume" if args.resume else "--stream")
            raise PrtkitError(f"{flag}: {why}")
    elif not should_stream(mesh, opt, material=material, store_all=kwargs["store_all"]):
        return None
    runner = None
    if args.scheduler is not None:
        from ..scale.distributed import DaskRunner

        try:
            runner = DaskRunner(args.scheduler)
        except ParameterError:  # DaskRunner's own ("cannot connect"): main() prints it with its flag
            raise
        except ValueError as exc:  # distributed's own parse of the address ("missing port number ...")
            raise PrtkitError(
                f"--scheduler {args.scheduler}: not a scheduler address ({exc}); expected tcp://host:8786 or local:N"
            ) from None
    t0 = time.perf_counter()
    try:
        # The output appears at the command's end, and the checkpoint is removed after it (io.atomic.after_outputs).
        result = bake_streamed(
            mesh,
            out,
            opt,
            blockers=blockers,
            albedo=kwargs["albedo"],
            store_all=kwargs["store_all"],
            source=args.mesh[0],
            blocker_sources=args.blocker,
            resume=args.resume,
            runner=runner,
            glb_bits=args.glb_bits if args.glb_bits == "auto" else int(args.glb_bits),
        )
    except KeyboardInterrupt:
        print(f"prtkit: checkpoint kept in {out.name}.partial (continue with --resume)", file=sys.stderr)
        raise
    finally:
        if runner is not None:
            runner.close()
    if not args.quiet:
        seconds = time.perf_counter() - t0
        how = f"on {args.scheduler}" if args.scheduler else "streamed"
        passes = result.passes  # resumed_blocks counts over every traced pass, blocks one pass's
        again = (
            f", {result.resumed_blocks} of {result.blocks * passes} blocks resumed "
            f"({result.blocks} blocks x {passes} pass{'es' if passes > 1 else ''})"
            if result.resumed_blocks
            else ""
        )
        print(
            f"baked {mesh.n_vertices} vertices ({opt.mode}, order {opt.order}, {opt.channels} channel(s), {how}"
            f"{again}) in {seconds:.1f} s",
            file=sys.stderr,
        )
        print(f"wrote {out}", file=sys.stderr)
    return 0
