"""``prtkit bake MESH --adaptive``: refine the mesh where its transfer varies (docs/adaptive.md).

A thin layer over :func:`prtkit.kinds.sh.bake_adaptive`: the flags, the checks
of the flags against the rest of ``prtkit bake``, one line per level on
stderr, and the refined bake written to ``-o OUT`` (.npz or .glb).
"""

from __future__ import annotations

import sys
import time

from ..errors import PrtkitError
from ._args import positive_int, real

#: Defaults of the flags (bake_adaptive's defaults).
DEFAULT_THRESHOLD = 0.1
DEFAULT_MAX_SUBDIV = 3


def add_adaptive_args(p) -> None:
    """Add the ``--adaptive`` group to the ``bake`` parser."""
    from ..kinds.sh.params import MAX_SUBDIV

    g = p.add_argument_group("adaptive tessellation (--adaptive; docs/adaptive.md)")
    g.add_argument(
        "--adaptive",
        action="store_true",
        help="split edges whose transfer varies more than --threshold, bake the new vertices, repeat; "
        "the refined mesh is the output (original vertices first)",
    )
    g.add_argument(
        "--threshold",
        type=real("--threshold", above=0.0),
        metavar="T",
        help=f"largest edge variation left unsplit: ||T_a - T_b|| / RMS transfer norm, > 0 "
        f"(default {DEFAULT_THRESHOLD})",
    )
    g.add_argument(
        "--max-subdiv",
        type=positive_int("--max-subdiv", 0, MAX_SUBDIV),
        metavar="S",
        help=f"refinement levels 0..{MAX_SUBDIV} (default {DEFAULT_MAX_SUBDIV})",
    )
    g.add_argument(
        "--min-edge",
        type=real("--min-edge", above=0.0),
        metavar="E",
        help="never split edges shorter than E, in mesh units, > 0 (default 1e-3 of the bounding-box diagonal)",
    )


def adaptive_requested(args) -> bool:
    """True for ``--adaptive``; refuses --threshold/--max-subdiv/--min-edge without it."""
    if not args.adaptive:
        flags = (("--threshold", args.threshold), ("--max-subdiv", args.max_subdiv), ("--min-edge", args.min_edge))
        for flag, val in flags:
            if val is not None:
                raise PrtkitError(f"{flag} applies to --adaptive only")
        return False
    refused = (
        ("--out-dir", args.out_dir is not None, "give one MESH and -o OUT"),
        ("--basis wavelet", args.basis != "sh", "adaptive bakes are SH bakes"),
        ("--material glossy", args.material != "diffuse", "adaptive bakes are diffuse"),
        ("--mode subsurface", args.mode == "subsurface", "adaptive bakes are unshadowed, shadowed or interreflected"),
    )
    for flag, given, why in refused:
        if given:
            raise PrtkitError(f"--adaptive: not with {flag} ({why})")
    return True


def run_adaptive(args, out, opt, kwargs) -> int:
    """Bake ``args.mesh[0]`` adaptively with the BakeOptions ``opt`` and write the refined bake to ``out``."""
    from ..geometry import load_mesh
    from ..kinds.registry import save_bake
    from ..kinds.sh.adaptive import bake_adaptive

    mesh = load_mesh(args.mesh[0], args.crease_angle)
    blockers = [load_mesh(b, args.crease_angle) for b in args.blocker]
    threshold = DEFAULT_THRESHOLD if args.threshold is None else args.threshold

    def report(lv) -> None:
        if args.quiet:
            return
        added = f"{lv.added} vertices added" if lv.added else "done"
        print(
            f"level {lv.level}: {lv.vertices} vertices, max edge variation {lv.max_variation:.4g}, "
            f"{lv.over_threshold} edges over {threshold:g}: {added}",
            file=sys.stderr,
        )

    t0 = time.perf_counter()
    bake = bake_adaptive(
        mesh,
        opt,
        threshold=threshold,
        max_subdiv=DEFAULT_MAX_SUBDIV if args.max_subdiv is None else args.max_subdiv,
        min_edge=args.min_edge,
        blockers=blockers,
        albedo=kwargs.get("albedo"),
        store_all=kwargs.get("store_all", False),
        source=args.mesh[0],
        blocker_sources=args.blocker,
        on_level=report,
    )
    seconds = time.perf_counter() - t0
    save_bake(out, bake)
    if not args.quiet:
        print(
            f"baked {mesh.n_vertices} -> {bake.n_vertices} vertices ({opt.mode}, order {opt.order}, "
            f"{bake.channels} channel(s), {len(bake.meta['adaptive']['levels']) - 1} level(s)) in {seconds:.1f} s",
            file=sys.stderr,
        )
        print(f"wrote {out}", file=sys.stderr)
    return 0
