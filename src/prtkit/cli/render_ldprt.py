"""``prtkit render`` for LDPRT bakes: a still of the rest pose, or ``--animate`` to play the .glb's skin animation
with the lobes turned in the vertex shader (prt_ldprt.vert; docs/ldprt.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import PrtkitError
from ._args import integer, light_files, number, view_settings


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

    bar = progress.progress(len(mats), "frames", unit="frame", quiet=args.quiet or not args.animate)
    from ..relight.finite import check_finite_radiance

    with bar, render.OffscreenRenderer(width, height, samples=samples) as r:
        mesh = upload_animated(r, anim)
        if not linear:  # tone mapping hides inf (white) and NaN: look at the first frame's radiance itself
            mesh.set_joints(mats[0])
            shot = r.render(mesh, light, cam, exposure=exposure, background=background, env_rotation=rot, linear=True)
            check_finite_radiance(shot, args.baked, light_path)
        for m in mats:
            mesh.set_joints(m)
            frames.append(
                r.render(mesh, light, cam, exposure=exposure, background=background, env_rotation=rot, linear=linear)
            )
            bar.update(1)
    if args.animate:
        write_animation(out, np.stack(frames), fps)
    else:
        if linear:  # radiance beyond float32 in the shader: the image would hold inf
            check_finite_radiance(frames[0], args.baked, light_path)
        write_image(out, frames[0] if linear else frames[0].astype(np.float32) / 255.0, encoded=not linear)
    if not args.quiet:
        what = f"{len(frames)} frames over {anim.duration:.3g} s" if args.animate else f"{width}x{height}"
        print(f"wrote {out} ({what}, LDPRT {anim.bake.lobes} lobe(s), light {light_path.name})", file=sys.stderr)
    return 0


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
