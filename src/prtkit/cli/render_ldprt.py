"""``prtkit render`` for LDPRT bakes: a still of the rest pose, or ``--animate`` to play the .glb's skin animation
with the lobes turned in the vertex shader (prt_ldprt.vert), or with ``--self-shadow rasterize`` each pose's own
shadows rasterised on the CPU (Kautz et al. 2004) and drawn as vertex colours (docs/ldprt.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import PrtkitError
from ._args import integer, light_files, number, real, view_settings
from .ldprt_proxy import PROXY_FLAGS, add_raster_proxy_args, raster_proxy_of


def add_args(p) -> None:
    """``--animate``, ``--frames`` and ``--time`` of ``prtkit render``."""
    p.add_argument(
        "--animate",
        action="store_true",
        help="LDPRT .glb (prtkit ldprt): play its glTF skin animation, lobes rotated on the GPU (GIF)",
    )
    p.add_argument("--frames", metavar="F", help="--animate: frames over one loop of the animation (default 48)")
    p.add_argument(
        "--time",
        metavar="T",
        help="LDPRT .glb still: the pose T seconds into its animation (default 0; the frame --animate shows at T)",
    )
    add_self_shadow_args(
        p,
        "LDPRT bake: shade each pose with the bake's rotated lobes on the GPU (default) or rasterise the "
        "posed triangles into each vertex's hemisphere on the CPU (Kautz et al. 2004; docs/ldprt.md)",
    )
    add_raster_proxy_args(p)


def add_self_shadow_args(p, self_shadow_help: str) -> None:
    """``--self-shadow`` (lobes or rasterize, help ``self_shadow_help``) and ``--raster-radius``, the flags
    ``prtkit render``, ``relight`` and ``animate`` share for LDPRT bakes (checked by :func:`check_raster_radius`)."""
    p.add_argument("--self-shadow", choices=("lobes", "rasterize"), default=None, help=self_shadow_help)
    p.add_argument(
        "--raster-radius",
        type=real("--raster-radius", above=0.0),
        default=None,
        metavar="R",
        help="--self-shadow rasterize: only triangles within R shadow a vertex (default: the bake's max distance, "
        "else all)",
    )


def refuse_self_shadow(args, baked) -> None:
    """``--self-shadow`` / ``--raster-radius`` given for a bake that is not an LDPRT bake: a one-line error."""
    for flag, val in (("--self-shadow", "self_shadow"), ("--raster-radius", "raster_radius"), *PROXY_FLAGS):
        if getattr(args, val, None) is not None:
            raise PrtkitError(f"{flag} applies to LDPRT bakes only ({baked} is not one)")


def check_raster_radius(args) -> bool:
    """Whether ``--self-shadow rasterize`` was asked; refuses ``--raster-radius`` without it, or not > 0."""
    import math

    rasterize = getattr(args, "self_shadow", None) == "rasterize"
    radius = getattr(args, "raster_radius", None)
    if radius is not None and not rasterize:
        raise PrtkitError("--raster-radius applies to --self-shadow rasterize")
    if radius is not None and not (math.isfinite(radius) and radius > 0):
        raise PrtkitError(f"--raster-radius: expected a distance > 0, got {radius!r}")
    return rasterize


def run(args) -> int:
    import numpy as np

    from ..io.animation import check_animation_writer, write_animation
    from ..io.atomic import check_output
    from ..io.images import write_image
    from ..kinds.ldprt.glb import load_ldprt
    from ..kinds.ldprt.skin_files import skinned_pose
    from ..kinds.sh.relight import resolve_light
    from ..lights import load_environment
    from ..runtimes import gl as render
    from ..runtimes.gl.ldprt_gl import AnimatedLdprt, joint_matrices, load_animated_ldprt, upload_animated
    from .render_common import IMAGE_SUFFIXES, background_of

    out = Path(args.output)
    for flag, val in (
        ("--compare", args.compare),
        ("--set", args.set_name),
        ("--terms", args.terms),
        ("--weighting", args.weighting),
        ("--turntable", args.turntable),
    ):
        if val is not None:
            raise PrtkitError(f"{flag} does not apply to LDPRT bakes ({args.baked} is one)")
    rasterize = check_raster_radius(args)
    proxy, proxy_faces = raster_proxy_of(args, rasterize)
    check_output(out, [args.baked, *light_files(args.light)])
    if args.animate:
        check_animation_writer(out)
    elif out.suffix.lower() not in IMAGE_SUFFIXES:
        raise PrtkitError(
            f"{out}: unknown image format {out.suffix!r} (use {', '.join(IMAGE_SUFFIXES)}; GIF: --animate)"
        )
    n_frames = 48 if args.frames is None else integer(args.frames, "--frames", 1, 3600)
    if args.animate and args.time is not None:
        raise PrtkitError("--time picks the pose of a still; --animate plays the whole loop")
    still_time = 0.0 if args.time is None else number(args.time, "--time", 0.0, 1e6)
    width, height, yaw, pitch, dist, fov, exposure, fps, samples, rotate, rot = view_settings(args)
    if Path(args.baked).suffix.lower() == ".glb":
        anim = load_animated_ldprt(args.baked)
    else:
        ld = load_ldprt(args.baked)
        v = ld.n_vertices
        anim = AnimatedLdprt(
            ld, np.zeros((v, 4), np.int64), np.tile([1.0, 0, 0, 0], (v, 1)), np.zeros(0, int), np.eye(4)[None], None
        )
    if args.animate and anim.scene is None:
        raise PrtkitError(f"{args.baked}: has no skin animation to play (--animate needs a skinned LDPRT .glb)")
    light_path = Path(args.light)
    light = resolve_light(light_path, anim.bake.order, rotate)
    background = background_of(args.background, light_path.suffix.lower() != ".json")
    if background == "env":
        background = load_environment(light_path)
    loop = [anim.duration * i / n_frames for i in range(n_frames)] if anim.scene is not None else [0.0]
    times = loop if args.animate else [still_time]
    mats = [joint_matrices(anim, t) for t in times]
    # Frame every pose of the loop at once, so the camera holds still while the mesh moves and a still at
    # --time T is the --animate frame at T (the viewer frames the same poses: viewer/src/kinds/ldprt/ldprt_view.ts).
    posed = [
        skinned_pose(anim.joints, anim.weights, joint_matrices(anim, t), anim.bake.positions, anim.bake.normals,
                     anim.bake.normals)[0]
        for t in loop
    ]  # fmt: skip
    cam = render.orbit_camera(np.vstack(posed), width, height, yaw, pitch, dist, fov)
    linear = out.suffix.lower() in (".exr", ".hdr") and not args.animate
    frames = []
    from .. import progress  # a bar over the --animate frames on a terminal (a still draws one frame)
    from ..relight.finite import check_finite_radiance, finite_radiance

    shaded = None
    if rasterize:  # each pose's radiance on the CPU first (its own bar), then drawn as vertex colours
        from ..kinds.ldprt.animate_raster import animate_ldprt

        with np.errstate(over="ignore", invalid="ignore"):  # radiance beyond float32 is refused below, in one line
            shaded = animate_ldprt(
                anim, light, times, self_shadow="rasterize", radius=args.raster_radius, raster_proxy=proxy,
                proxy_faces=proxy_faces, quiet=args.quiet,
            )  # fmt: skip
        shaded.radiance = finite_radiance(lambda: shaded.radiance, args.baked, light_path)
    bar = progress.progress(len(mats), "drawing" if rasterize else "frames", unit="frame",
                            quiet=args.quiet or not args.animate)  # fmt: skip
    settings = {"exposure": exposure, "background": background, "env_rotation": rot}
    with bar, render.OffscreenRenderer(width, height, samples=samples) as r:
        if shaded is not None:
            for pos, rad in zip(shaded.positions, shaded.radiance):
                colours = render.ColorMesh(r, pos, shaded.faces)
                frames.append(r.render(colours, rad, cam, linear=linear, **settings))
                colours.release()
                bar.update(1)
        else:
            mesh = upload_animated(r, anim)
            if not linear:  # tone mapping hides inf (white) and NaN: look at the first frame's radiance itself
                mesh.set_joints(mats[0])
                shot = r.render(mesh, light, cam, linear=True, **settings)
                check_finite_radiance(shot, args.baked, light_path)
            for m in mats:
                mesh.set_joints(m)
                frames.append(r.render(mesh, light, cam, linear=linear, **settings))
                bar.update(1)
    if args.animate:
        write_animation(out, np.stack(frames), fps)
    else:
        if linear:  # radiance beyond float32 in the shader: the image would hold inf
            check_finite_radiance(frames[0], args.baked, light_path)
        write_image(out, frames[0] if linear else frames[0].astype(np.float32) / 255.0, encoded=not linear)
    if not args.quiet:
        what = f"{len(frames)} frames over {anim.duration:.3g} s" if args.animate else f"{width}x{height}"
        how = "rasterised self-shadow" if rasterize else f"LDPRT {anim.bake.lobes} lobe(s)"
        print(f"wrote {out} ({what}, {how}, light {light_path.name})", file=sys.stderr)
    return 0


def draw_frames(frames, size: tuple[int, int], exposure: float, quiet: bool = False):
    """uint8 images (F, H, W, 3) of shaded frames (``positions`` (F, V, 3), ``radiance`` (F, V, 3), ``faces``),
    one camera framing every frame's positions (as ``prtkit animate`` draws its frames)."""
    import numpy as np

    from .. import progress
    from ..runtimes.gl import ColorMesh, OffscreenRenderer, orbit_camera

    w, h = size
    camera = orbit_camera(frames.positions.reshape(-1, 3), w, h, yaw=30.0, pitch=25.0)
    images = []
    with (
        progress.progress(len(frames.positions), "drawing", unit="frame", quiet=quiet) as bar,
        OffscreenRenderer(w, h) as r,
    ):
        for pos, rad in zip(frames.positions, frames.radiance):
            mesh = ColorMesh(r, pos, frames.faces)
            images.append(r.render(mesh, rad, camera, exposure=exposure))
            mesh.release()
            bar.update(1)
    return np.stack(images)


def check_view(baked: Path, light: Path | None) -> None:
    """``prtkit view`` of an LDPRT file: the page plays a .glb (its skin and animation), lit by a map or an SH
    light of the bake's order; one-line errors otherwise (docs/viewer.md, "LDPRT bakes")."""
    from ..runtimes.gl.ldprt_gl import load_animated_ldprt

    if baked.suffix.lower() != ".glb":
        raise PrtkitError(f"{baked}: the viewer plays LDPRT bakes as .glb (prtkit ldprt BAKE -o {baked.stem}.glb)")
    order = load_animated_ldprt(baked).bake.order
    if light is None:
        return
    if light.suffix.lower() == ".json":
        from ..lights import load_light
        from ..sh import order_of

        n = order_of(load_light(light).shape[0])  # load_light checked it is order**2
        if n != order:
            raise PrtkitError(f"{light}: light has order {n} but the LDPRT bake has order {order}")
    else:
        from ..lights import load_environment

        load_environment(light)
