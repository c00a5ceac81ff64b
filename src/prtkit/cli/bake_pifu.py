"""``prtkit bake --format pifu``: PIFu's ``bounce/bounce0.txt`` and ``bounce/face.npy`` (docs/baking.md, PIFu).

One mesh: ``prtkit bake MESH --format pifu -o DIR`` writes ``DIR/bounce/``; a batch:
``prtkit bake MESH... --format pifu --out-dir DIR`` writes ``DIR/<stem>/bounce/`` per mesh, PIFu's per-subject
layout.  A thin layer over :mod:`prtkit.kinds.sh.pifu` (the conversion, the checks, the writes) and
:func:`prtkit.scale.batch.bake_batch`; ``cmd_bake`` hands over to :func:`run_pifu` with its SH set-up and its
batch runner (passed in: this module does not import ``cmd_bake``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import PrtkitError
from .bake_device import apply_device


def _refuse_flags(args) -> None:
    """The flags of ``prtkit bake`` that a PIFu bake cannot take, refused in one line each."""
    refused = (
        ("--basis wavelet", args.basis != "sh", "PIFu's files hold SH transfer"),
        ("--material glossy", args.material != "diffuse", "PIFu's bounce0.txt holds diffuse transfer vectors"),
        ("--store-all", args.store_all, "PIFu's bounce0.txt holds one transfer set"),
        ("--glb-bits", args.glb_bits != "auto", "PIFu's bounce0.txt is text ('%.8f')"),
        ("--texture", getattr(args, "texture", None) is not None, "PIFu's transfer is per vertex"),
        ("--adaptive", bool(getattr(args, "adaptive", False)), "PIFu's transfer is of the mesh as it is"),
        ("--stream", bool(getattr(args, "stream", False)), "a PIFu bake is baked in memory"),
        ("--resume", bool(getattr(args, "resume", False)), "a PIFu bake is baked in memory"),
        ("--scheduler", getattr(args, "scheduler", None) is not None, "a PIFu bake is baked in memory"),
    )
    for flag, given, why in refused:
        if given:
            raise PrtkitError(f"{flag}: not with --format pifu ({why})")


def run_pifu(args, sh_setup, run_batch) -> int:
    """``prtkit bake ... --format pifu``.  ``sh_setup(args)`` gives the BakeOptions and ``bake_mesh``'s arguments
    of an SH bake (``cmd_bake``'s), ``run_batch(args, opt, kwargs)`` runs and reports a batch."""
    from ..kinds.sh.pifu import PIFU_ORDER, check_pifu_bake, check_pifu_outputs
    from ..limits import check_limit

    if args.output is not None and args.out_dir is not None:
        raise PrtkitError("--format pifu: give -o DIR (one mesh) or --out-dir DIR (a batch), not both")
    if args.output is None and args.out_dir is None:
        raise PrtkitError(
            "--format pifu: no output: give -o DIR (writes DIR/bounce/) or --out-dir DIR (DIR/<stem>/bounce/)"
        )
    if args.output is not None:
        if len(args.mesh) > 1:
            raise PrtkitError(
                f"-o {args.output}: names one output but {len(args.mesh)} meshes were given "
                "(bake several with --out-dir DIR)"
            )
        if args.skip_existing:
            raise PrtkitError("--skip-existing applies to --out-dir only")
    _refuse_flags(args)
    args.order = PIFU_ORDER if args.order is None else args.order
    check_pifu_bake(args, {"albedo": args.albedo})  # --order, --mode, --channels, --albedo: before any work
    if args.output is not None:
        check_pifu_outputs([args.output], [args.mesh[0], *args.blocker])
    if args.rays is not None:
        check_limit("rays", args.rays, f"--rays {args.rays}")
    if args.max_distance is not None and not args.max_distance > 0:
        raise PrtkitError(f"--max-distance: must be > 0, got {args.max_distance}")
    opt, kwargs = sh_setup(args)
    apply_device(args, opt)
    if args.output is None:
        return run_batch(args, opt, kwargs)  # bake_batch(..., fmt="pifu") checks and writes
    return _run_one(args, Path(args.output), opt, check_pifu_bake(opt, kwargs))


def _run_one(args, out: Path, opt, kwargs) -> int:
    from ..geometry import load_mesh
    from ..kinds.sh.build import bake_mesh
    from ..kinds.sh.pifu import save_pifu

    mesh = load_mesh(args.mesh[0], args.crease_angle)
    blockers = [load_mesh(b, args.crease_angle) for b in args.blocker]
    t0 = time.perf_counter()
    bake = bake_mesh(mesh, opt, blockers=blockers, source=args.mesh[0], blocker_sources=args.blocker, **kwargs)
    bounce0, face = save_pifu(out, bake)
    if not args.quiet:
        print(
            f"baked {mesh.n_vertices} vertices ({opt.mode}, order {opt.order}, {opt.rays} rays, PIFu's basis) "
            f"in {time.perf_counter() - t0:.1f} s; normals {mesh.stats.get('normals')}",
            file=sys.stderr,
        )
        print(f"wrote {bounce0} and {face}", file=sys.stderr)
    return 0
