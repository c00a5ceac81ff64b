"""``prtkit bake MESH --basis wavelet --material glossy``: separable BRDF x Haar wavelets (Liu et al. 2004;
docs/wavelet.md, "Glossy wavelet bakes").

A thin layer over :func:`prtkit.kinds.wavelet_glossy.bake_wavelet_glossy_mesh`: the flags ``--brdf-terms K`` and
``--brdf-resolution M``, their checks against the rest of ``prtkit bake`` (one mesh, -o OUT.npz|glb, unshadowed or
shadowed, one colourless channel) and a summary line.  ``cmd_bake`` hooks it in with one call,
:func:`with_wavelet_glossy` (it adds the flags and hands ``--basis wavelet --material glossy`` here; every other
bake goes on to ``cmd_bake.run``, which still refuses ``--material glossy`` for a diffuse wavelet bake).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import ParameterError, PrtkitError
from ._args import positive_int
from ._params import flag_of


def add_wavelet_glossy_args(p) -> None:
    """Add the ``--brdf-terms`` group to the ``bake`` parser."""
    from ..transfer.options import DEFAULT_BRDF_TERMS, DEFAULT_RESOLUTION, MAX_BRDF_TERMS, MAX_RESOLUTION

    g = p.add_argument_group("glossy wavelet bakes (--basis wavelet --material glossy; docs/wavelet.md)")
    g.add_argument(
        "--brdf-terms",
        type=positive_int("--brdf-terms", 1, MAX_BRDF_TERMS),
        metavar="K",
        help=f"separable BRDF terms K, 1..{MAX_BRDF_TERMS} (default {DEFAULT_BRDF_TERMS}); the --lobe may also be "
        "halfway:E (Blinn-Phong on the halfway vector), ward:ALPHA (isotropic Ward) or merl:FILE (a measured MERL "
        ".binary BRDF; then --diffuse defaults to 0 and --specular to 1)",
    )
    g.add_argument(
        "--brdf-resolution",
        type=positive_int("--brdf-resolution", 4, MAX_RESOLUTION),
        metavar="M",
        help=f"paraboloid map M x M of the BRDF factorisation (default {DEFAULT_RESOLUTION})",
    )


def with_wavelet_glossy(p, run):
    """Add the flags to ``p`` and return ``run`` with ``--basis wavelet --material glossy`` handed to this module."""
    add_wavelet_glossy_args(p)

    def dispatch(args) -> int:
        if args.basis == "wavelet" and args.material == "glossy":
            return run_wavelet_glossy(args)
        for flag, val in (("--brdf-terms", args.brdf_terms), ("--brdf-resolution", args.brdf_resolution)):
            if val is not None:
                raise PrtkitError(f"{flag} applies to --basis wavelet --material glossy only")
        return run(args)

    return dispatch


def _refuse(args) -> None:
    refused = (
        ("--out-dir", args.out_dir is not None),
        ("--format", args.format is not None),
        ("--skip-existing", args.skip_existing),
        ("--order", args.order is not None),
        ("--albedo", args.albedo is not None),
        ("--store-all", args.store_all),
        ("--channels 3", args.channels != 1),
        ("--glb-bits", args.glb_bits != "auto"),
        ("--material-preset", args.material_preset is not None),
        ("--sigma-a", args.sigma_a is not None),
        ("--sigma-s-prime", args.sigma_s_prime is not None),
        ("--eta", args.eta is not None),
        ("--length-scale", args.length_scale != 1.0),
        ("--texture", getattr(args, "texture", None) is not None),
        ("--adaptive", bool(getattr(args, "adaptive", False))),
        ("--stream", bool(getattr(args, "stream", False))),
        ("--resume", bool(getattr(args, "resume", False))),
        ("--scheduler", getattr(args, "scheduler", None) is not None),
        ("--probes", getattr(args, "probes", None) is not None),
    )
    for flag, given in refused:
        if given:
            raise PrtkitError(f"{flag} does not apply to a glossy wavelet bake (docs/wavelet.md, Glossy wavelet bakes)")
    if args.mode not in ("unshadowed", "shadowed"):
        raise PrtkitError(f"--mode {args.mode}: a glossy wavelet bake is unshadowed or shadowed")


def run_wavelet_glossy(args) -> int:
    """Bake one mesh into -o OUT.npz (or OUT.glb) as a glossy wavelet bake (module docstring)."""
    from ..geometry import load_mesh
    from ..io.atomic import check_output
    from ..kinds.registry import save_bake
    from ..kinds.wavelet_glossy.bake import DEFAULT_LOBE, bake_wavelet_glossy_mesh
    from ..limits import check_limit
    from ..transfer import BakeOptions
    from ..transfer.merl import MerlLobe
    from ..transfer.separable_brdf import DEFAULT_BRDF_TERMS, DEFAULT_RESOLUTION, parse_separable_lobe
    from ..transfer.wavelet import DEFAULT_BITS, DEFAULT_CUBE_SIZE, default_rays
    from ..wavelet import check_cube_size

    _refuse(args)
    if args.output is None or len(args.mesh) != 1:
        raise PrtkitError("a glossy wavelet bake takes one MESH and -o OUT.npz (or OUT.glb, for the viewer)")
    out = Path(args.output)
    if out.suffix.lower() not in (".npz", ".glb"):  # the .glb: docs/format-bake.md, "Glossy wavelet bakes as .glb"
        raise PrtkitError(f"{out}: a glossy wavelet bake is written as .npz or .glb")
    check_output(out, [args.mesh[0], *args.blocker])
    try:
        n = check_cube_size(DEFAULT_CUBE_SIZE if args.cube_size is None else args.cube_size, "cube-size")
    except ValueError as exc:
        raise PrtkitError(f"--{exc}") from None
    rays = default_rays(n) if args.rays is None else args.rays
    check_limit("rays", rays, f"--rays {rays}")
    if args.max_distance is not None and not args.max_distance > 0:
        raise PrtkitError(f"--max-distance: must be > 0, got {args.max_distance}")
    opt = BakeOptions(
        mode=args.mode, seed=args.seed, threads=args.threads, max_distance=args.max_distance, quiet=args.quiet
    ).check()
    opt.device = args.device
    k = DEFAULT_BRDF_TERMS if args.brdf_terms is None else args.brdf_terms
    m = DEFAULT_RESOLUTION if args.brdf_resolution is None else args.brdf_resolution
    mesh = load_mesh(args.mesh[0], args.crease_angle)
    blockers = [load_mesh(b, args.crease_angle) for b in args.blocker]
    t0 = time.perf_counter()
    try:
        lobe = parse_separable_lobe(args.lobe or DEFAULT_LOBE)
        # A measured BRDF holds the whole reflectance: no extra diffuse row unless asked for.
        d_default, s_default = (0.0, 1.0) if isinstance(lobe, MerlLobe) else (0.5, 0.5)
        bake = bake_wavelet_glossy_mesh(
            mesh, opt, lobe=lobe, diffuse=d_default if args.diffuse is None else args.diffuse,
            specular=s_default if args.specular is None else args.specular, brdf_terms=k, brdf_resolution=m,
            cube_size=n, rays=rays, bits=DEFAULT_BITS if args.bits is None else args.bits, blockers=blockers,
            source=args.mesh[0], blocker_sources=args.blocker,
        )  # fmt: skip
    except ParameterError as exc:
        raise PrtkitError(f"{flag_of(exc.parameter)}: {exc.problem}") from None
    seconds = time.perf_counter() - t0
    save_bake(out, bake)
    if not args.quiet:
        t, b = bake.transfer, bake.brdf
        print(
            f"baked {mesh.n_vertices} vertices (glossy wavelet {args.lobe or DEFAULT_LOBE}, {opt.mode}, cube {n}, "
            f"K = {b.terms} BRDF terms (Frobenius error {b.frobenius_error():.1%}), {bake.rows_per_vertex} rows a "
            f"vertex, {t.bits} bits, {t.nonzero_fraction:.1%} non-zero, {t.nbytes / mesh.n_vertices:,.0f} bytes a "
            f"vertex) in {seconds:.1f} s",
            file=sys.stderr,
        )
        print(f"wrote {out}", file=sys.stderr)
    return 0
