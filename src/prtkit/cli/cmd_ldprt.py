"""prtkit ldprt: fit a diffuse bake with zonal lobes in local frames (local, deformable PRT; Sloan 2005)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import PrtkitError
from ._args import check_bake_and_light, positive_int
from .summary import add_summary_args, note, reported, wants_json

OUT_SUFFIXES = (".npz", ".glb")


def register(sub) -> None:
    from ..sh.params import FIT_ITERATIONS

    p = sub.add_parser(
        "ldprt",
        help="fit a bake with zonal lobes per vertex for deformable meshes (LDPRT)",
        description="Fit each vertex's transfer of BAKE, in its local frame, with N zonal-harmonic lobes "
        "(Sloan, Luna & Snyder 2005). Relight a deformed pose with prtkit relight OUT --deform MESH. "
        "Diffuse bakes only (unshadowed, shadowed, interreflected, subsurface); see docs/ldprt.md.",
    )
    p.add_argument("baked", metavar="BAKE", help="a diffuse .npz or .glb written by prtkit bake")
    p.add_argument("-o", "--output", required=True, metavar="OUT.npz|OUT.glb", help="the LDPRT bake, .npz or .glb")
    p.add_argument(
        "--lobes",
        type=positive_int("--lobes", 1, 4),
        default=2,
        metavar="N",
        help="zonal lobes per vertex, 1..4 (default 2)",
    )
    p.add_argument("--set", dest="set_name", metavar="NAME", help="transfer set to fit (default: the baked mode)")
    p.add_argument(
        "--iterations",
        type=positive_int("--iterations", 0, 10000),
        default=FIT_ITERATIONS,
        metavar="I",
        help="L-BFGS iterations per added lobe (default %(default)s)",
    )
    p.add_argument(
        "--skin",
        metavar="SKINNED.glb",
        help="OUT.glb: copy this glTF's skin and rotation animation (same vertices in order; docs/ldprt.md)",
    )
    p.add_argument(
        "--uvs",
        metavar="MESH",
        help="take the tangents from this mesh's TEXCOORD_0 (direction of increasing u; same vertices in order); "
        "default: a fixed neighbour edge",
    )
    add_summary_args(p, "no progress bar (the summary line stays; --json replaces it)")
    p.set_defaults(func=reported("ldprt", run))


def run(args) -> int:
    from ..io.atomic import check_output
    from ..kinds.ldprt.model import fit_ldprt, save_ldprt_npz

    out = Path(args.output)
    if out.suffix.lower() not in OUT_SUFFIXES:
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use {', '.join(OUT_SUFFIXES)})")
    if args.skin is not None and out.suffix.lower() != ".glb":
        raise PrtkitError(f"--skin: the skin goes into a .glb output, not {out.suffix!r}")
    check_output(out, [args.baked] + [f for f in (args.skin, args.uvs) if f])
    from ..kinds.registry import load_as

    check_bake_and_light(args.baked)
    _, bake = load_as(args.baked, "ldprt", "ldprt fits zonal lobes to an SH bake")
    uvs = None
    if args.uvs is not None:
        from ..errors import InputError
        from ..geometry import load_mesh

        # The file's own vertices; or, if the bake split hard edges of this same mesh, the same split of it.
        m = load_mesh(args.uvs, crease_angle=180)
        if m.n_vertices != bake.n_vertices:
            split = load_mesh(args.uvs)
            m = split if split.n_vertices == bake.n_vertices else m
        if m.uvs is None:
            raise InputError(args.uvs, "has no texture coordinates (TEXCOORD_0) for --uvs")
        if m.n_vertices != bake.n_vertices:
            raise InputError(args.uvs, f"has {m.n_vertices} vertices, the bake {bake.n_vertices}")
        from ..geometry.tangents import uv_tangents

        if not uv_tangents(bake.positions, bake.faces, m.uvs).any():  # e.g. every vt 0 0: no u to follow
            raise InputError(args.uvs, "its texture coordinates span no area on any face: no tangent for --uvs")
        uvs = m.uvs
    skin = None
    if args.skin is not None:  # read before the fit: a bad skin fails at once
        from ..kinds.ldprt.skin_files import read_skin

        skin = read_skin(args.skin, bake.n_vertices)
    t0 = time.perf_counter()
    try:
        ld = fit_ldprt(bake, args.lobes, uvs=uvs, set_name=args.set_name, iterations=args.iterations, quiet=args.quiet)
    except PrtkitError as exc:
        raise PrtkitError(f"{args.baked}: {exc}") from None
    seconds = time.perf_counter() - t0
    if out.suffix.lower() == ".glb":
        from ..kinds.ldprt.glb import save_ldprt_glb

        save_ldprt_glb(out, ld, skin)
    else:
        save_ldprt_npz(out, ld)
    fit = ld.meta["fit"]
    note(
        args, outputs=[str(out)], vertices=ld.n_vertices, lobes=ld.lobes, channels=ld.channels, order=ld.order,
        relative_rms=fit["relative_rms"], worst_vertex_relative=fit["max_vertex_relative"],
    )  # fmt: skip
    if wants_json(args):
        return 0
    print(
        f"wrote {out} ({ld.n_vertices} vertices, {ld.lobes} lobe(s), {ld.channels} channel(s), order {ld.order}; "
        f"fit error: relative RMS {100 * fit['relative_rms']:.3g}%, "
        f"worst vertex {100 * fit['max_vertex_relative']:.3g}%; "
        f"{seconds:.2f} s)",
        file=sys.stderr,
    )
    return 0
