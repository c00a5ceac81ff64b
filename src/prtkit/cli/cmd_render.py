"""prtkit render: offscreen pictures of bakes under a light (docs/rendering.md).

prtkit render BAKED --light LIGHT -o image.png
prtkit render --compare A.npz B.npz:shadowed ... --light LIGHT -o grid.png
prtkit render BAKED --light LIGHT --turntable 24 -o anim.gif
prtkit render SCENE_BAKE --probes PROBES.npz --object MESH --path X,Y,Z;... --light LIGHT -o image.png
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

from ..errors import PrtkitError
from ._args import add_wavelet_light_args, check_bake_and_light, integer, light_files, light_source, view_settings
from .render_common import IMAGE_SUFFIXES, background_of
from .render_ldprt import add_args as add_ldprt_args
from .render_ldprt import refuse_self_shadow
from .render_ldprt import run as run_ldprt
from .render_probes import add_args as add_probe_args
from .render_probes import run as run_probes
from .render_probes import wanted as probes_wanted
from .summary import add_summary_args, note, reported


def register(sub) -> None:
    p = sub.add_parser(
        "render",
        help="offscreen image of a bake under a light (GPU or Mesa llvmpipe)",
        description="Render BAKED (or several bakes with --compare) under an SH light or environment map "
        "with the vertex-shader dot product T . L; headless EGL through moderngl.",
    )
    p.add_argument("baked", nargs="?", metavar="BAKED", help="a .npz or .glb written by prtkit bake")
    p.add_argument(
        "--compare",
        nargs="+",
        metavar="BAKE[:SET]",
        help="render several bakes (or BAKE:SET for one of a bake's transfer sets) side by side, "
        "labelled, under the same light",
    )
    p.add_argument(
        "--light",
        required=True,
        type=light_source,
        metavar="LIGHT",
        help="light.json (order must match the bake), an environment map (.exr/.hdr/...) or a bundled HDRI by "
        "name (venice_sunset), or for a "
        "wavelet bake a wavelet light .npz (prtkit light --basis wavelet)",
    )
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="OUT.png (tone-mapped), OUT.exr/.hdr (linear radiance * 2^EV); OUT.gif with --turntable",
    )
    p.add_argument("--size", default="512x512", metavar="WxH", help="image size in pixels (default 512x512)")
    p.add_argument(
        "--camera",
        default="auto",
        metavar="auto|YAW,PITCH[,DIST]",
        help="auto frames the bounding sphere (yaw 0, pitch 15); else degrees about +Y (0 = on +Z), "
        "elevation degrees, distance in bounding radii",
    )
    p.add_argument("--fov", default="35", metavar="DEG", help="vertical field of view in degrees (default 35)")
    p.add_argument(
        "--rotate-light",
        "--rotate",
        metavar="Y,P,R",
        help="rotate the light (and the environment background): yaw,pitch,roll degrees, R = Ry Rx Rz "
        "(--rotate, as in prtkit relight and prtkit light)",
    )
    p.add_argument("--exposure", default="0", metavar="EV", help="scale radiance by 2^EV before the tone map")
    p.add_argument(
        "--background",
        metavar="env|R,G,B",
        help="env: the environment map along each camera ray (default when --light is a map); "
        "R,G,B: a solid colour, display values in 0..1 (default 0.2,0.2,0.2)",
    )
    p.add_argument(
        "--set",
        dest="set_name",
        metavar="NAME",
        help="transfer set (unshadowed, shadowed, interreflected; default: the baked mode)",
    )
    add_wavelet_light_args(p)
    p.add_argument("--turntable", metavar="N", help="N frames with the camera turning once around +Y (GIF)")
    p.add_argument("--fps", default="24", metavar="FPS", help="turntable frame rate (default 24)")
    p.add_argument("--samples", default="4", metavar="N", help="MSAA samples per pixel, 1 = off (default 4)")
    add_summary_args(p)
    add_ldprt_args(p)
    add_probe_args(p)  # --probes, --object, --path ...: a dynamic object lit by a probe grid (docs/probes.md)
    p.set_defaults(func=reported("render", run, _fill))


def _split_set(spec: str, default_set: str | None) -> tuple[Path, str | None]:
    """``BAKE`` or ``BAKE:SET`` (the split is taken only when BAKE alone names an existing file)."""
    p = Path(spec)
    if not p.exists() and ":" in spec:
        head, tail = spec.rsplit(":", 1)
        if Path(head).exists() and tail:
            return Path(head), tail
    return p, default_set


# ----------------------------------------------------------------------------- run


def run(args) -> int:
    import numpy as np

    for spec in ([args.baked] if args.baked else []) + list(args.compare or []):
        check_bake_and_light(_split_set(spec, None)[0])
    check_bake_and_light(light=args.light)
    from ..kinds.registry import kind_of

    # The registry decides each input's kind; render draws those that can be rendered, each its own way.
    inputs = [_split_set(spec, None)[0] for spec in ([args.baked] if args.baked else []) + list(args.compare or [])]
    if probes_wanted(args):
        return run_probes(args)
    kinds = [kind_of(path) for path in inputs]
    for path, k in zip(inputs, kinds):
        k.require("render", path, "render draws SH, wavelet, glossy wavelet, texture and LDPRT bakes")
    if kinds and kinds[0].name == "ldprt" and args.baked:  # a still, or --animate its skin (docs/ldprt.md)
        return run_ldprt(args)
    refuse_self_shadow(args, inputs[0] if inputs else "the bake")
    if args.animate or args.frames is not None or args.time is not None:
        raise PrtkitError(
            "--animate plays the skin animation of an LDPRT .glb and --time picks a pose of it "
            "(make one with prtkit ldprt -o X.glb)"
        )
    from ..io.animation import ANIMATION_SUFFIXES, check_animation_writer, compare_grid, write_animation
    from ..io.atomic import check_output
    from ..io.images import write_image
    from ..kinds.sh.relight import resolve_light
    from ..kinds.wavelet.relight import relight_wavelet_bake, resolve_wavelet_light
    from ..lights import load_environment
    from ..relight.finite import check_finite_radiance, finite_radiance
    from ..runtimes import gl as render

    out = Path(args.output)
    specs = ([args.baked] if args.baked else []) + list(args.compare or [])
    check_output(out, [*(_split_set(s, None)[0] for s in specs), *light_files(args.light)])
    suffix = out.suffix.lower()
    turntable = None if args.turntable is None else integer(args.turntable, "--turntable", 1, 3600)
    if turntable is not None:
        check_animation_writer(out)
    elif suffix not in IMAGE_SUFFIXES:
        hint = " (animations need --turntable N)" if suffix in ANIMATION_SUFFIXES else ""
        raise PrtkitError(f"{out}: unknown image format {suffix!r} (use {', '.join(IMAGE_SUFFIXES)}){hint}")
    width, height, yaw, pitch, dist, fov, exposure, fps, samples, rotate, rot = view_settings(args)

    if not specs:
        raise PrtkitError("render: give BAKED or --compare BAKE [BAKE ...]")
    compare = args.compare is not None
    if compare and suffix in (".exr", ".hdr"):
        raise PrtkitError(f"{out}: a --compare grid is a labelled display image; write .png")

    light_path = Path(args.light)
    # A light JSON holds SH coefficients and a wavelet light .npz its K terms: neither is a picture.
    light_is_env = light_path.suffix.lower() not in (".json", ".npz")
    background = background_of(args.background, light_is_env)

    # Load everything (and fail on mismatched orders) before any rendering.
    items: list[tuple] = []  # (bake, transfer set or None for a wavelet bake, label)
    lights: dict[int, np.ndarray] = {}
    wavelet_radiance = None
    # A kind built on the wavelet kind's transfer (a glossy wavelet bake) is view dependent: its row radiances
    # T_k . L are computed once and shaded toward the camera every frame (runtimes/gl/wavelet_glossy_gl.py).
    view_rows = not compare and kinds[0].derived_from == "wavelet"
    if not compare and (kinds[0].name == "wavelet" or view_rows):
        wb = kinds[0].load(Path(specs[0]))
        if args.set_name is not None:
            raise PrtkitError(f"--set applies to SH bakes only ({specs[0]} is {_a(kinds[0].label)})")
        # Wavelets do not rotate: the map is resampled rotated, projected once, relit on the CPU.
        if rotate is not None and light_path.suffix.lower() == ".npz":
            raise PrtkitError(
                f"--rotate-light: {light_path} is a wavelet light file, which cannot be rotated (wavelets "
                "do not rotate); rotate the map when projecting it ('prtkit light --rotate') or render from the map"
            )
        light = resolve_wavelet_light(light_path, wb, terms=args.terms, weighting=args.weighting, rotate=rotate)
        if view_rows:
            from ..kinds.wavelet_glossy.relight import wavelet_glossy_rows

            wavelet_radiance = finite_radiance(lambda: wavelet_glossy_rows(wb, light), specs[0], light_path)
        else:
            wavelet_radiance = finite_radiance(lambda: relight_wavelet_bake(wb, light), specs[0], light_path)
        label = f"{Path(specs[0]).name} {kinds[0].label} {wb.mode}, cube {wb.cube_size}"
        specs = []
        items.append((wb, None, label))
    if wavelet_radiance is None:
        for flag, val in (("--terms", args.terms), ("--weighting", args.weighting)):
            if val is not None:
                raise PrtkitError(f"{flag} applies to wavelet bakes only")
    for spec, kind in zip(specs, kinds):
        path, set_name = _split_set(spec, args.set_name)
        if kind.name not in ("sh", "texture"):  # a texture bake is drawn per pixel, an SH bake per vertex
            kind.refuse(path, "--compare draws SH and texture bakes")
        bake = kind.load(path)
        transfer = bake.transfer_set(set_name)
        if bake.order not in lights:
            lights[bake.order] = resolve_light(light_path, bake.order, rotate)
        label = f"{path.name} {set_name or bake.mode}, order {bake.order}, {bake.channels} ch"
        if np.ndim(transfer) == 4:
            mat = bake.meta["material"]
            label += f", {mat['lobe']}:{mat['exponent']:g}"
        items.append((bake, transfer, label))
    env = None
    if background == "env":
        env = load_environment(light_path)
        background = env

    def camera(positions, frame_yaw):
        return render.orbit_camera(positions, width, height, frame_yaw, pitch, dist, fov)

    yaws = render.turntable_yaws(turntable, yaw) if turntable is not None else [yaw]
    linear = suffix in (".exr", ".hdr")
    frames = []
    from .. import progress  # a bar over the turntable's frames on a terminal (a still draws one frame)

    bar = progress.progress(len(yaws), "frames", unit="frame", quiet=args.quiet or turntable is None)
    with bar, render.OffscreenRenderer(width, height, samples=samples) as r:
        meshes = [render.upload_any_bake(r, b, t) for b, t, _ in items]

        def shots_at(fy, linear):
            return [
                r.render(
                    m,
                    wavelet_radiance if t is None else lights[b.order],
                    camera(b.positions, fy),
                    exposure=exposure,
                    background=background,
                    env_rotation=rot,
                    linear=linear,
                )
                for m, (b, t, _) in zip(meshes, items)
            ]

        if not linear:  # tone mapping hides inf (white) and NaN: look at the first frame's radiance itself
            for shot, path in zip(shots_at(yaws[0], True), inputs, strict=True):
                check_finite_radiance(shot, path, light_path)
        for fy in yaws:
            shots = shots_at(fy, linear)
            frames.append(compare_grid(shots, [lab for _, _, lab in items]) if compare else shots[0])
            bar.update(1)
    if turntable is not None:
        write_animation(out, np.stack(frames), fps)
    else:
        if linear:  # radiance beyond float32 in the shader: the image would hold inf
            check_finite_radiance(frames[0], inputs[0], light_path)
        write_image(out, frames[0] if linear else frames[0].astype(np.float32) / 255.0, encoded=not linear)
    h, w = frames[0].shape[:2]
    note(args, outputs=[str(out)], width=w, height=h, frames=len(frames), bakes=len(items), light=light_path.name)
    if not args.quiet:
        what = f"{len(frames)} frames" if turntable is not None else f"{frames[0].shape[1]}x{frames[0].shape[0]}"
        print(
            f"wrote {out} ({what}, {len(items)} bake{'s' if len(items) > 1 else ''}, light {light_path.name})",
            file=sys.stderr,
        )
    return 0


def _a(label: str) -> str:
    return ("an " if label[:1] in "aeiou" else "a ") + label


def _fill(args, report: dict) -> None:
    """--json of an LDPRT render (cli/render_ldprt.py prints its own line): its numbers from the flags."""
    from ._args import parse_size

    if "frames" not in report:
        w, h = parse_size(args.size)
        frames = (48 if args.frames is None else int(args.frames)) if args.animate else 1
        report.update(width=w, height=h, frames=frames, bakes=1, light=Path(args.light).name)
