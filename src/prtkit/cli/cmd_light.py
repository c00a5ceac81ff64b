"""``prtkit light``: turn an environment map and/or analytic lights into an SH light JSON.

    prtkit light INPUT -o light.json [--order N] [--rotate Y,P,R] [--window KIND[:WIDTH]]
                 [--exposure EV] [--preview out.png]
    prtkit light --sun X,Y,Z --intensity I [--sun-radius DEG] --sky R,G,B[:R,G,B]
                 --constant R,G,B -o light.json

Every source given is summed (a map plus a sun is fine); then the whole
light is rotated, windowed and exposed, in that order.  Outputs (the JSON,
docs/format-light.md, and the optional preview PNG) are computed first and
written atomically, so a failed run leaves no file behind.
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

from ..errors import OutputError, PrtkitError
from ._args import light_files, light_source, positive_int, real
from .summary import add_summary_args, note, reported

#: Exposure range of ``--exposure`` (stops), the same as ``prtkit render`` and ``relight``.
MAX_EXPOSURE = 64.0

#: The suffixes ``-o`` takes, by ``--format`` (cmgen's sh.txt for Filament; C# or JSON for Unity).
OUTPUT_SUFFIXES = {
    "prtkit": (".json",),
    "three": (".json",),
    "filament": (".txt",),
    "filament-radiance": (".txt",),
    "unity": (".json", ".cs"),
}


def register(subparsers) -> None:
    from ..kinds.wavelet.params import DEFAULT_TERMS
    from ..lights.params import DEFAULT_LIGHT_ORDER, LAYOUTS, MAX_LIGHT_ORDER, MAX_PREVIEW_HEIGHT
    from ..runtimes.engines.params import EXPORT_FORMATS
    from ..transfer.options import DEFAULT_CUBE_SIZE

    p = subparsers.add_parser(
        "light",
        help="project an environment map / analytic lights onto SH (light JSON)",
        description="Project an HDR environment map (equirect, cross or six faces) and/or analytic "
        "lights onto SH radiance coefficients and write them as a prtkit light JSON.",
    )
    p.add_argument(
        "input",
        nargs="?",
        type=light_source,
        metavar="INPUT",
        help="environment map: .hdr/.exr/.png/.jpg (equirect 2:1, cross 4:3 or 3:4), a bundled HDRI by name "
        "(venice_sunset), a "
        "directory of six faces px/nx/py/ny/pz/nz, or a path with '{face}' in it",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="LIGHT.json",
        help="light JSON to write (LIGHT.npz with --basis wavelet; or an engine file: --format)",
    )
    p.add_argument(
        "--format",
        choices=("prtkit", *EXPORT_FORMATS),
        default="prtkit",
        help="what -o holds: prtkit (the light JSON, default); three (LightProbe.toJSON, for ObjectLoader); "
        "filament (cmgen sh.txt, pre-scaled irradiance); filament-radiance (cmgen sh.txt, radiance); "
        "unity (SphericalHarmonicsL2 JSON, or C# when -o ends in .cs). The engines hold SH order 3: "
        "higher bands are dropped (docs/engine-exports.md)",
    )
    p.add_argument(
        "--order",
        type=int,
        default=None,
        metavar="N",
        help=f"SH order 1..{MAX_LIGHT_ORDER} (N bands, N^2 coefficients; default {DEFAULT_LIGHT_ORDER})",
    )
    p.add_argument(
        "--basis",
        choices=("sh", "wavelet"),
        default="sh",
        help="sh: the light JSON (default); wavelet: the K largest Haar-wavelet terms of INPUT on a cube "
        "map, written as light.npz (docs/wavelet.md)",
    )
    p.add_argument(
        "--cube-size",
        type=int,
        metavar="N",
        help=f"wavelet: cube face size, a power of two (default {DEFAULT_CUBE_SIZE})",
    )
    p.add_argument(
        "--terms",
        type=int,
        metavar="K",
        help=f"wavelet: terms kept, 1..6 N^2 (default {DEFAULT_TERMS}, at most 6 N^2)",
    )
    p.add_argument(
        "--weighting",
        choices=("area", "none"),
        help="wavelet: rank terms by magnitude x support area (default) or magnitude alone "
        "('transport' needs a bake: give it to prtkit relight)",
    )
    p.add_argument("--layout", choices=LAYOUTS, default="auto", help="layout of INPUT (default: from the aspect ratio)")
    p.add_argument("--rotate", metavar="Y,P,R", help="rotate the light: yaw,pitch,roll degrees (R = Ry Rx Rz)")
    p.add_argument(
        "--window",
        metavar="KIND[:WIDTH]",
        help="band window against ringing: hanning, lanczos or none, width in bands (default: order)",
    )
    p.add_argument(
        "--exposure",
        type=real("--exposure", -MAX_EXPOSURE, MAX_EXPOSURE),
        default=0.0,
        metavar="EV",
        help=f"scale the light by 2^EV, EV in -{MAX_EXPOSURE:g}..{MAX_EXPOSURE:g}",
    )
    p.add_argument("--sun", metavar="X,Y,Z", help="add a directional light toward X,Y,Z (glTF frame, +Y up)")
    p.add_argument(
        "--intensity", metavar="I|R,G,B", help="sun intensity >= 0: white diffuse facing it reflects I (default 1)"
    )
    p.add_argument(
        "--sun-radius",
        type=real("--sun-radius", hi=90.0, above=0.0),
        metavar="DEG",
        help="make the sun a disc of this angular radius, in (0, 90] degrees (same normalisation)",
    )
    p.add_argument(
        "--sky",
        metavar="R,G,B[:R,G,B]",
        help="add a hemisphere light: sky radiance (>= 0) above the horizon, optional ground radiance below",
    )
    p.add_argument("--constant", metavar="R,G,B", help="add a uniform radiance (>= 0) from all directions")
    p.add_argument(
        "--preview", metavar="OUT.png", help="write a picture: original map, SH reconstruction, diffuse response"
    )
    p.add_argument(
        "--preview-height",
        type=positive_int("--preview-height", 8, MAX_PREVIEW_HEIGHT),
        default=256,
        metavar="H",
        help=f"preview panel height 8..{MAX_PREVIEW_HEIGHT} (default 256)",
    )
    add_summary_args(p)
    p.set_defaults(func=reported("light", run))


def _numbers(text: str | None, option: str, counts=(3,)) -> np.ndarray:
    import numpy as np

    parts = [t for t in str(text).replace(" ", "").split(",")]
    try:
        vals = np.array([float(t) for t in parts])
    except ValueError:
        raise PrtkitError(
            f"{option}: expected {' or '.join(map(str, counts))} comma-separated numbers, got {text!r}"
        ) from None
    if vals.size not in counts:
        raise PrtkitError(
            f"{option}: expected {' or '.join(map(str, counts))} comma-separated numbers, got {vals.size} in {text!r}"
        )
    if not np.all(np.isfinite(vals)):
        raise PrtkitError(f"{option}: values must be finite, got {text!r}")
    return vals


def _colour(text: str, option: str) -> np.ndarray:
    """1 or 3 numbers >= 0 (a light emits; negative radiance is refused as in :mod:`prtkit.lights.analytic`)."""
    import numpy as np

    v = _numbers(text, option, (1, 3))
    if np.any(v < 0):
        raise PrtkitError(f"{option}: values must be >= 0 (a light emits, it cannot absorb), got {text!r}")
    return np.full(3, v[0]) if v.size == 1 else v


def run(args) -> int:
    import numpy as np

    from ..io.atomic import check_outputs
    from ..lights import DEFAULT_LIGHT_ORDER, analytic, envmap, ops, preview, projection
    from ..runtimes.engines import exports

    if args.basis == "wavelet":
        return _run_wavelet(args)
    for flag in ("cube_size", "terms", "weighting"):
        if getattr(args, flag) is not None:
            raise PrtkitError(f"--{flag.replace('_', '-')} applies to --basis wavelet only")
    order = DEFAULT_LIGHT_ORDER if args.order is None else args.order
    if not 1 <= order <= projection.MAX_LIGHT_ORDER:
        raise PrtkitError(f"--order: must be 1..{projection.MAX_LIGHT_ORDER}, got {order}")
    if not args.output and not args.preview:
        raise PrtkitError("nothing to write: give -o LIGHT.json and/or --preview OUT.png")
    if args.format != "prtkit" and not args.output:
        raise PrtkitError(f"--format {args.format}: give -o FILE to write it to")
    if args.format == "prtkit" and args.output and Path(args.output).suffix.lower() == ".npz":
        # Every reader takes a .npz light for a wavelet light: JSON text there could never be read back.
        raise PrtkitError(
            f"-o {args.output}: an SH light is written as LIGHT.json (a .npz light is a wavelet light: --basis wavelet)"
        )
    analytic_given = any(v is not None for v in (args.sun, args.sky, args.constant))
    if args.input is None and not analytic_given:
        raise PrtkitError("no light given: pass an environment map INPUT, or --sun / --sky / --constant")
    if args.sun is None and (args.intensity is not None or args.sun_radius is not None):
        raise PrtkitError("--intensity and --sun-radius need --sun X,Y,Z")
    if args.preview and Path(args.preview).suffix.lower() != ".png":
        raise PrtkitError(f"{args.preview}: the preview is a display picture; write a .png")
    rotation = None
    if args.rotate is not None:
        rotation = ops.rotation_from(_numbers(args.rotate, "--rotate", (1, 2, 3)))
    window = ops.parse_window(args.window) if args.window is not None else None
    check_outputs([args.output, args.preview], light_files(args.input))
    suffixes = OUTPUT_SUFFIXES[args.format]
    if args.output and Path(args.output).suffix.lower() not in suffixes:
        # A light is read back by its suffix (.json: an SH light): JSON under another name is never found again.
        raise PrtkitError(
            f"-o {args.output}: unknown suffix {Path(args.output).suffix!r} for --format {args.format} "
            f"(write {' or '.join('NAME' + x for x in suffixes)})"
        )

    coeffs = np.zeros((order * order, 3))
    env = None
    sources = {}
    if args.input is not None:
        env = envmap.load_environment(args.input, args.layout)
        coeffs += projection.project_environment(env, order)
        sources["environment"] = {"path": str(args.input), "layout": env.layout, "size": list(env.pixels.shape[:-1])}
    if args.sun is not None:
        d = _numbers(args.sun, "--sun")
        if not np.any(d):
            raise PrtkitError("--sun: direction must not be 0,0,0")
        inten = _colour(args.intensity, "--intensity") if args.intensity is not None else np.ones(3)
        if args.sun_radius is None:
            coeffs += analytic.directional(d, inten, order)
        else:
            coeffs += analytic.sphere_light(d, args.sun_radius, inten, order)
        sources["sun"] = {
            "direction": d.tolist(),
            "intensity": inten.tolist(),
            **({"radius_deg": args.sun_radius} if args.sun_radius is not None else {}),
        }
    if args.sky is not None:
        sky_text, _, ground_text = args.sky.partition(":")
        sky = _colour(sky_text, "--sky")
        ground = _colour(ground_text, "--sky (ground)") if ground_text else np.zeros(3)
        coeffs += analytic.hemisphere(sky, ground, order)
        sources["sky"] = {"sky": sky.tolist(), "ground": ground.tolist()}
    if args.constant is not None:
        const = _colour(args.constant, "--constant")
        coeffs += analytic.constant(const, order)
        sources["constant"] = const.tolist()

    if rotation is not None:
        coeffs = ops.rotate_light(coeffs, rotation)
        sources["rotate"] = args.rotate
    if window is not None:
        coeffs = ops.window_light(coeffs, *window)
        sources["window"] = args.window
    if args.exposure:
        coeffs = ops.expose(coeffs, args.exposure)
        sources["exposure_ev"] = args.exposure

    # Compute everything before writing anything.
    export = None
    if args.output and args.format != "prtkit":
        export = exports.export_text(coeffs, args.format, Path(args.output).suffix).encode("utf-8")
    picture = None
    if args.preview:
        picture = preview.preview_image(
            coeffs, env, args.preview_height, rotation=rotation, env_scale=2.0**args.exposure
        )
    _write(args.output, coeffs, sources, args.preview, picture, export)
    note(
        args, outputs=[p for p in (args.output, args.preview) if p], basis="sh", format=args.format, order=order,
        coefficients=order * order, sources=[k for k in sources if k in ("environment", "sun", "sky", "constant")],
        clamped_pixels=int(env.n_clamped) if env is not None else 0,
        dropped_bands=export is not None and bool(exports.dropped_bands(coeffs)),
    )  # fmt: skip

    if not args.quiet:
        if env is not None and env.n_clamped:
            print(
                f"prtkit: note: {env.n_clamped} negative pixel values in {args.input} were clamped to 0 "
                f"(lossy EXR compression rings around bright spots)",
                file=sys.stderr,
            )
        if export is not None and exports.dropped_bands(coeffs):
            print(
                f"prtkit: note: --format {args.format} holds SH order 3: bands 3..{order - 1} of the "
                f"order-{order} light were dropped",
                file=sys.stderr,
            )
        wrote = " and ".join(p for p in (args.output, args.preview) if p)
        print(
            f"wrote {wrote}: order {order} ({order * order} coefficients), "
            f"{', '.join(k for k in sources if k in ('environment', 'sun', 'sky', 'constant'))}"
        )
    return 0


def _run_wavelet(args) -> int:
    """``--basis wavelet``: an environment map resampled to the cube, transformed, its K best terms saved."""
    from ..io.atomic import check_outputs
    from ..kinds.wavelet.relight import default_terms
    from ..lights import envmap, ops
    from ..lights.wavelet import project_wavelet, save_wavelet_light
    from ..transfer.wavelet import DEFAULT_CUBE_SIZE
    from ..wavelet import check_cube_size, check_terms

    if args.order is not None:
        raise PrtkitError("--order applies to --basis sh only (a wavelet light takes --cube-size and --terms)")
    for flag, val in (
        ("--window", args.window),
        ("--preview", args.preview),
        ("--sun", args.sun),
        ("--sky", args.sky),
        ("--constant", args.constant),
        ("--intensity", args.intensity),
        ("--sun-radius", args.sun_radius),
    ):
        if val is not None:
            raise PrtkitError(f"{flag} applies to --basis sh only (a wavelet light is projected from a map INPUT)")
    if args.format != "prtkit":
        raise PrtkitError(f"--format {args.format}: the engines take SH lights; use --basis sh")
    if args.input is None:
        raise PrtkitError("--basis wavelet: give an environment map INPUT")
    if not args.output or Path(args.output).suffix.lower() != ".npz":
        raise PrtkitError(f"-o {args.output}: a wavelet light is written as LIGHT.npz")
    try:
        n = check_cube_size(DEFAULT_CUBE_SIZE if args.cube_size is None else args.cube_size, "cube-size")
        k = default_terms(n) if args.terms is None else check_terms(args.terms, n)
    except ValueError as exc:
        raise PrtkitError(f"--{exc}") from None
    weighting = args.weighting or "area"
    rotation = None if args.rotate is None else ops.rotation_from(_numbers(args.rotate, "--rotate", (1, 2, 3)))
    check_outputs([args.output], light_files(args.input))
    env = envmap.load_environment(args.input, args.layout)
    light = project_wavelet(env, n, rotation)
    if args.exposure:
        light = type(light)(n, light.coeffs * 2.0**args.exposure)
    terms = light.terms(k, weighting)
    shape = list(env.pixels.shape[:-1])
    sources: dict = {"environment": {"path": str(args.input), "layout": env.layout, "size": shape}}
    if args.rotate is not None:
        sources["rotate"] = args.rotate
    if args.exposure:
        sources["exposure_ev"] = args.exposure
    with _named(args.output):
        save_wavelet_light(args.output, terms, sources)
    note(
        args, outputs=[args.output], basis="wavelet", cube_size=n, coefficients=6 * n * n, terms=k, weighting=weighting
    )
    if not args.quiet:
        print(f"wrote {args.output}: wavelet light, cube {n} ({6 * n * n} coefficients), {k} terms ({weighting})")
    return 0


def _write(json_path, coeffs, sources, preview_path, picture, export: bytes | None = None) -> None:
    """Write the light JSON (or the engine export's bytes) and the preview together: both, or neither.

    Each goes to its temporary file first; the renames come only after both
    writes succeeded, so a failing preview (a full disk) cannot leave the JSON
    behind.  (Only a failure of the final rename itself, after the check that
    both folders are writable, could leave the complete preview without the JSON.)
    """
    from ..io.atomic import atomic_path
    from ..io.images import write_image
    from ..lights import io as light_io

    with contextlib.ExitStack() as stack:
        tmp_json = stack.enter_context(atomic_path(json_path)) if json_path else None
        tmp_prev = stack.enter_context(atomic_path(preview_path)) if picture is not None else None
        if tmp_json is not None:
            with _named(json_path):
                if export is not None:
                    tmp_json.write_bytes(export)
                else:
                    light_io.save_light(tmp_json, coeffs, sources)
        if tmp_prev is not None:
            with _named(preview_path):
                write_image(tmp_prev, picture, encoded=True)


@contextlib.contextmanager
def _named(path):
    """Name the user's file in a write error, not the temporary file it was written to."""
    try:
        yield
    except OutputError as exc:
        raise OutputError(path, exc.problem, exc.errno) from None
