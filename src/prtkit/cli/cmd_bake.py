"""prtkit bake: per-vertex PRT transfer for a mesh."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import PrtkitError
from ._args import floats, positive_int


def register(sub) -> None:
    p = sub.add_parser("bake", help="bake per-vertex transfer vectors for a mesh",
                       description="Bake diffuse PRT transfer (Sloan 2002) for every vertex of MESH.")
    p.add_argument("mesh", metavar="MESH", help="OBJ, PLY, STL, OFF, glTF or GLB (Draco too)")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="OUT.npz or OUT.glb")
    p.add_argument("--mode", default="shadowed", choices=["unshadowed", "shadowed", "interreflected"])
    p.add_argument("--order", type=positive_int("--order", 1, 10), default=4, help="SH order 1..10 (default 4)")
    p.add_argument("--bounces", type=positive_int("--bounces", 0), default=1,
                   help="interreflection bounces (interreflected mode; default 1)")
    p.add_argument("--rays", type=positive_int("--rays", 1), default=256, help="rays per vertex (default 256)")
    p.add_argument("--channels", type=int, choices=[1, 3], default=1, help="1 grey or 3 RGB transfer channels")
    p.add_argument("--albedo", type=floats((1, 3), "--albedo"), metavar="R,G,B",
                   help="diffuse albedo (linear, 0..1), overriding vertex/material colours")
    p.add_argument("--blocker", action="append", default=[], metavar="MESH",
                   help="extra mesh that casts shadows and reflects light (no transfer of its own); repeatable")
    p.add_argument("--max-distance", type=float, metavar="D", help="ignore occluders farther than D")
    p.add_argument("--store-all", action="store_true",
                   help="also store the intermediate transfer sets (unshadowed, shadowed)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=positive_int("--threads", 1), help="worker threads (default: all cores)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..geometry import load_mesh
    from ..io.atomic import check_writable
    from ..io.bakefile import BAKE_SUFFIXES, Bake, save_bake
    from ..transfer import BakeOptions, bake_diffuse

    out = Path(args.output)
    if out.suffix.lower() not in BAKE_SUFFIXES:
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use .npz or .glb)")
    check_writable(out)
    if args.max_distance is not None and not args.max_distance > 0:
        raise PrtkitError(f"--max-distance: must be > 0, got {args.max_distance}")
    opt = BakeOptions(mode=args.mode, order=args.order, rays=args.rays, bounces=args.bounces,
                      channels=args.channels, seed=args.seed, threads=args.threads,
                      max_distance=args.max_distance, quiet=args.quiet).check()
    mesh = load_mesh(args.mesh)
    blockers = [load_mesh(b) for b in args.blocker]
    t0 = time.perf_counter()
    result = bake_diffuse(mesh, opt, blockers=blockers, albedo=args.albedo)
    seconds = time.perf_counter() - t0
    sets = result.sets if args.store_all else {opt.mode: result.transfer}
    meta = {"bounces": opt.bounces if opt.mode == "interreflected" else 0, "rays": opt.rays if opt.mode != "unshadowed"
            else 0, "seed": opt.seed, "source": Path(args.mesh).name,
            "albedo": "override" if args.albedo else ("mesh colours" if mesh.albedo is not None else "1"),
            "blockers": [Path(b).name for b in args.blocker]}
    if opt.max_distance is not None:
        meta["max_distance"] = opt.max_distance
    bake = Bake(mesh.positions, mesh.normals, mesh.faces, result.transfer, opt.order, opt.mode, sets, meta)
    save_bake(out, bake)
    if not args.quiet:
        rays = result.stats.get("traced_vertices", 0) * opt.rays * (1 + (opt.bounces if opt.mode == "interreflected"
                                                                        and not result.stats.get("hit_cache") else 0))
        rate = f", {rays / seconds / 1e6:.2f} Mrays/s" if rays and seconds > 0 else ""
        deg = mesh.stats.get("degenerate_faces", 0)
        print(f"baked {mesh.n_vertices} vertices ({opt.mode}, order {opt.order}, {opt.channels} channel(s)) "
              f"in {seconds:.1f} s{rate}; {deg} zero-area faces skipped; normals {mesh.stats.get('normals')}",
              file=sys.stderr)
        print(f"wrote {out}", file=sys.stderr)
    return 0
