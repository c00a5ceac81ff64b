"""``prtkit relight`` for LDPRT bakes: ``--deform MESH`` relights a pose of the fitted mesh (docs/ldprt.md)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

from ..errors import InputError, PrtkitError
from ._args import light_files
from .ldprt_proxy import PROXY_FLAGS, add_raster_proxy_args, raster_proxy_of
from .relight_output import write_radiance
from .render_ldprt import add_self_shadow_args, refuse_self_shadow


def add_args(p) -> None:
    """The ``--deform`` flag of ``prtkit relight``."""
    p.add_argument(
        "--deform",
        metavar="MESH",
        help="LDPRT bake (prtkit ldprt): a deformed pose of its mesh (.obj/.ply/.glb, same vertices in order)",
    )
    add_self_shadow_args(
        p,
        "LDPRT bake: shadow the pose with the bake's rotated lobes (default) or rasterise the posed "
        "triangles into each vertex's hemisphere (Kautz et al. 2004; docs/ldprt.md)",
    )
    add_raster_proxy_args(p)


def refuse_deform(args) -> None:
    """``--deform`` given with a bake that is not an LDPRT bake: a one-line error."""
    if getattr(args, "deform", None) is not None:
        raise PrtkitError(f"--deform applies to LDPRT bakes only ({args.baked} is not one; fit one with prtkit ldprt)")
    refuse_self_shadow(args, args.baked)
    for flag, attr in PROXY_FLAGS:
        if getattr(args, attr, None) is not None:
            raise PrtkitError(f"{flag} applies to LDPRT bakes only ({args.baked} is not one)")


def run(args) -> int:
    """Relight an LDPRT bake in its rest pose or in the pose ``--deform`` and write OUT (.npz/.ply/.glb)."""
    import numpy as np

    from ..geometry import load_mesh
    from ..io.atomic import check_output
    from ..kinds.ldprt.glb import load_ldprt
    from ..kinds.ldprt.model import relight_ldprt_bake
    from ..kinds.sh.relight import resolve_light
    from ..kinds.wavelet.files import save_colored_glb
    from ..relight.finite import finite_radiance

    out = Path(args.output)
    if out.suffix.lower() not in (".npz", ".ply", ".glb"):
        lightmap = out.suffix.lower() in (".png", ".exr")
        hint = "; a lightmap needs a texture bake, prtkit bake --texture" if lightmap else ""
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use .npz, .ply, .glb{hint})")
    for flag, val in (
        ("--view", args.view),
        ("--set", args.set_name),
        ("--terms", args.terms),
        ("--weighting", args.weighting),
    ):
        if val is not None:
            raise PrtkitError(f"{flag} does not apply to LDPRT bakes ({args.baked} is one)")
    inputs = [args.baked, *light_files(args.light)] + ([args.deform] if args.deform else [])
    check_output(out, inputs)
    ld = load_ldprt(args.baked)
    light = resolve_light(args.light, ld.order, args.rotate)
    positions, normals, faces = ld.positions, ld.normals, ld.faces
    if args.deform is not None:
        mesh = load_mesh(args.deform, crease_angle=180)  # the pose's own vertices, never split again
        if mesh.n_vertices != ld.n_vertices:
            raise InputError(
                args.deform,
                f"has {mesh.n_vertices} vertices, the LDPRT bake {ld.n_vertices}: the pose needs the same vertices "
                "in order (a bake of a mesh without normals has its hard edges split: give the pose with the "
                "bake's vertices, e.g. a .glb with normals, or bake with --crease-angle 180)",
            )
        if mesh.faces.shape != ld.faces.shape or not np.array_equal(mesh.faces, ld.faces):
            raise InputError(
                args.deform, "its triangles differ from the LDPRT bake's: the pose needs the same topology"
            )
        positions, normals = mesh.positions, mesh.normals
    rasterize = args.self_shadow == "rasterize"
    if args.raster_radius is not None and not rasterize:
        raise PrtkitError("--raster-radius applies to --self-shadow rasterize")
    proxy, proxy_faces = raster_proxy_of(args, rasterize)
    if rasterize:
        from ..kinds.ldprt.raster_shadow import raster_radiance

        def shade() -> np.ndarray:
            return raster_radiance(
                ld, light, positions, normals, args.raster_radius, raster_proxy=proxy, proxy_faces=proxy_faces
            )
    else:

        def shade() -> np.ndarray:
            return relight_ldprt_bake(ld, light, positions, normals, args.deform or args.baked)

    radiance = finite_radiance(shade, args.baked, args.light)

    def write_glb(colours: np.ndarray) -> None:
        save_colored_glb(out, positions, normals, faces, colours, ld.meta)

    write_radiance(out, radiance, positions, faces, normals, args.exposure, write_glb)
    if not getattr(args, "quiet", False):
        print(
            f"wrote {out} ({ld.n_vertices} vertices, {'deformed pose' if args.deform else 'rest pose'}"
            f"{', rasterised self-shadowing' if rasterize else ''}{', far proxy mesh' if proxy == 'mesh' else ''}, "
            f"mean radiance {', '.join(f'{x:.3g}' for x in radiance.mean(0))})",
            file=sys.stderr,
        )
    return 0
