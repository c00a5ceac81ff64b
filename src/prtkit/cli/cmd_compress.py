"""prtkit compress: CPCA (or PCA / VQ) compression of a bake's transfer."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import InputError, PrtkitError
from ._args import check_bake_and_light, positive_int, seed
from .summary import add_summary_args, note, reported


def register(sub) -> None:
    from ..compress.params import ITERATIONS

    p = sub.add_parser(
        "compress",
        help="compress transfer with clustered PCA (Sloan 2003)",
        description="Compress BAKED with CPCA: K clusters, each a mean and M principal vectors. "
        "--clusters 1 is plain PCA, --pca 0 is VQ (k-means).",
    )
    p.add_argument("baked", metavar="BAKED", help="an SH .npz or .glb written by prtkit bake")
    p.add_argument(
        "-o", "--output", required=True, metavar="SMALL.npz|SMALL.glb", help="the compressed bake, .npz or .glb"
    )
    p.add_argument("--clusters", type=positive_int("--clusters", 1), default=64, help="K (default 64)")
    p.add_argument(
        "--pca", type=positive_int("--pca", 0), default=8, help="M principal vectors per cluster (default 8)"
    )
    p.add_argument("--bits", type=int, choices=[8, 16, 32], default=16, help="storage precision (default 16)")
    p.add_argument(
        "--glb-weights",
        choices=["float", "normalized"],
        default="float",
        help="a .glb's 8/16-bit weights as float (default: Blender, three.js and gltf-transform keep them) or "
        "normalized BYTE/SHORT (smaller; NOT kept by Blender's glTF importer, which drops them)",
    )
    p.add_argument(
        "--iterations",
        type=positive_int("--iterations", 1),
        default=ITERATIONS,
        help="CPCA iterations (default %(default)s)",
    )
    p.add_argument("--seed", type=seed, default=0, help="k-means seed, an integer in 0..2**32-1 (default 0)")
    add_summary_args(p, "no progress bar, no summary line (the error is measured under one light only)")
    p.set_defaults(func=reported("compress", run))


def run(args) -> int:
    import numpy as np

    from ..compress.evaluate import evaluation_lights, radiance_error
    from ..io.atomic import check_output
    from ..kinds.registry import save_bake
    from ..kinds.sh.compressed import compress_bake
    from ..kinds.sh.glb import save_glb
    from ..kinds.sh.model import material_of
    from ..relight.finite import OVERFLOW

    out = Path(args.output)
    if out.suffix.lower() not in (".npz", ".glb"):
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use .npz or .glb)")
    if args.glb_weights != "float" and out.suffix.lower() != ".glb":
        raise PrtkitError(f"{out}: --glb-weights {args.glb_weights} applies to .glb output only")
    check_output(out, [args.baked])
    from ..kinds.registry import load_as

    check_bake_and_light(args.baked)
    kind, bake = load_as(args.baked, "compress", "compress takes SH and glossy wavelet bakes")
    if kind.derived_from == "wavelet":  # a glossy wavelet bake: CPCA per row set (Liu et al. 2004)
        return _run_wavelet_glossy(args, kind, bake, out)
    if bake.compressed is not None:
        raise PrtkitError(f"{args.baked}: is already compressed; compress the original bake")
    d = bake.transfer[0].size
    if args.clusters > bake.n_vertices:
        raise PrtkitError(f"--clusters: {args.clusters} is more than the bake's {bake.n_vertices} vertices")
    if args.pca > d:
        raise PrtkitError(f"--pca: {args.pca} is more than the transfer's {d} values per vertex")
    t0 = time.perf_counter()
    from ..progress import progress

    # CPCA stops early once no vertex changes cluster: the bar is an upper bound, closed when it stops.
    with progress(max(1, args.iterations), "CPCA iterations", unit="it", quiet=args.quiet) as bar:
        small = compress_bake(
            bake, args.clusters, args.pca, bits=args.bits, iterations=args.iterations, seed=args.seed,
            on_iteration=lambda: bar.update(1),
        )  # fmt: skip
    ct = small.compressed
    assert ct is not None  # compress_bake always returns the compressed form
    seconds = time.perf_counter() - t0
    glossy = None
    if bake.transfer.ndim == 4:
        glossy = (bake.normals, bake.positions, material_of(bake))
    # The error report doubles as the check that both forms relight to finite radiance (docs/limits.md): a
    # transfer of 1e38 compresses, but relights to inf.  Quiet, without a report, the bound of a unit light
    # (the sum of |T| per row, as prtkit view checks) is that check, without projecting the test lights.
    err = None
    if args.quiet and not args.json:
        from ..relight.finite import check_unit_light

        check_unit_light(bake.transfer, args.baked)
    else:
        lights = evaluation_lights(bake.order, rotations=2 if glossy else 4)
        with np.errstate(over="ignore", invalid="ignore"):
            err = radiance_error(bake.transfer, ct, lights, glossy)
        if not all(np.isfinite(err[k]) for k in ("rms_rel", "worst_rel")):
            raise InputError(args.baked, f"radiance under the test lights {OVERFLOW}")
    if out.suffix.lower() == ".glb":
        save_glb(out, small, cpca_weights=args.glb_weights)
    else:
        save_bake(out, small)
    raw = bake.transfer.astype(np.float32).nbytes
    if err is None:  # quiet: nothing is reported
        return 0
    note(
        args, outputs=[str(out)], vertices=bake.n_vertices, values=d, clusters=ct.n_clusters,
        components=ct.n_components, bits=ct.bits, iterations=ct.info["iterations"], bytes=ct.nbytes(),
        raw_bytes=raw, rms_error=err["rms_rel"], worst_error=err["worst_rel"], lights=err["lights"],
    )  # fmt: skip
    if not args.quiet:
        c = bake.channels
        print(
            f"compressed {bake.n_vertices} vertices x {d} values: K={ct.n_clusters} clusters, M={ct.n_components} "
            f"vectors, {ct.bits}-bit, {ct.info['iterations']} iterations, {seconds:.1f} s",
            file=sys.stderr,
        )
        print(
            f"  size: {ct.nbytes() / 1e6:.2f} MB vs {raw / 1e6:.2f} MB float32 transfer -> {raw / ct.nbytes():.1f}x "
            f"smaller",
            file=sys.stderr,
        )
        print(
            f"  exit radiance error over {err['lights']} test lights (bundled HDRIs, random rotations): "
            f"RMS {100 * err['rms_rel']:.2f}%, worst {100 * err['worst_rel']:.1f}% of the mean radiance",
            file=sys.stderr,
        )
        dense = bake.order**2 * (bake.order**2 if glossy else 1)
        print(
            f"  relight cost per vertex: {ct.n_components} multiply-adds per {'coefficient' if glossy else 'colour'} "
            f"(uncompressed: {dense}{' per channel' if c == 3 else ''})",
            file=sys.stderr,
        )
        print(f"wrote {out}", file=sys.stderr)
    return 0


def _run_wavelet_glossy(args, kind, bake, out: Path) -> int:
    """CPCA of each of a glossy wavelet bake's R row sets; the error is that of the row radiances T_r . L
    (view independent) under the bundled HDRIs on the bake's cube, all terms, against the sparse rows."""
    import numpy as np

    from ..kinds.wavelet_glossy.compress import compress_wavelet_glossy_bake
    from ..kinds.wavelet_glossy.relight import wavelet_glossy_rows
    from ..lights import load_environment
    from ..lights.wavelet import project_wavelet
    from ..progress import progress
    from ..resources import bundled_hdris

    if out.suffix.lower() != ".npz":
        raise PrtkitError(f"{out}: a compressed glossy wavelet bake is written as .npz")
    if bake.compressed is not None:
        raise PrtkitError(f"{args.baked}: is already compressed; compress the original bake")
    t0 = time.perf_counter()
    r = bake.rows_per_vertex
    with progress(r * max(1, args.iterations), "CPCA iterations", unit="it", quiet=args.quiet) as bar:
        small = compress_wavelet_glossy_bake(
            bake, args.clusters, args.pca, bits=args.bits, iterations=args.iterations, seed=args.seed,
            on_iteration=lambda: bar.update(1),
        )  # fmt: skip
    seconds = time.perf_counter() - t0
    errs: list[float] = []
    if not (args.quiet and not args.json):
        for path in list(bundled_hdris().values())[:2]:
            light = project_wavelet(load_environment(path), bake.cube_size).all_terms()
            with np.errstate(over="ignore", invalid="ignore"):
                ref = wavelet_glossy_rows(bake, light).astype(np.float64)
                got = wavelet_glossy_rows(small, light).astype(np.float64)
            errs.append(float(np.sqrt(np.mean((got - ref) ** 2) / max(float(np.mean(ref**2)), 1e-300))))
        if not np.all(np.isfinite(errs)):
            raise InputError(args.baked, "row radiance under the test lights overflows (values beyond float32)")
    kind.save(out, small)
    stored, raw = sum(ct.nbytes() for ct in small.compressed or ()), bake.transfer.nbytes
    if not errs:
        return 0
    note(
        args, outputs=[str(out)], vertices=bake.n_vertices, values=bake.transfer.n_coefficients, row_sets=r,
        clusters=args.clusters, components=args.pca, bits=args.bits, bytes=stored, raw_bytes=raw,
        rms_error=max(errs), lights=len(errs),
    )  # fmt: skip
    if not args.quiet:
        print(
            f"compressed {bake.n_vertices} vertices x {r} row sets of {bake.transfer.n_coefficients} wavelet "
            f"coefficients: {args.clusters} clusters, {args.pca} vectors, {args.bits}-bit, {seconds:.1f} s; "
            f"{stored / 1e6:.2f} MB vs {raw / 1e6:.2f} MB sparse; row radiance RMS error {100 * max(errs):.2f}% "
            f"over {len(errs)} HDRIs",
            file=sys.stderr,
        )
        print(f"wrote {out}", file=sys.stderr)
    return 0
