"""prtkit animate: play an animated glTF scene with moving occluders (SH exponentiation) and local lights."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import PrtkitError
from ._args import check_bake_and_light, light_files, light_source, parse_size, positive_int, real, seed
from .animate_ldprt import add_args as add_ldprt_args
from .animate_ldprt import frame_times, write_frames
from .animate_ldprt import run as run_ldprt
from .animate_ldprt import takes as takes_ldprt
from .summary import add_summary_args, note, reported

OUT_SUFFIXES = (".gif", ".mp4", ".npz", ".glb")


def register(sub) -> None:
    from ..geometry.params import MAX_SPHERES
    from ..kinds.dynamic.params import DEFAULT_SPHERES
    from ..transfer import BakeOptions

    defaults = BakeOptions()  # the library owns every default (docs/architecture.md, rule 3)
    p = sub.add_parser(
        "animate",
        help="shade an animated glTF scene: soft shadows between moving objects, local lights",
        description=(
            "Shade every frame of an animated glTF SCENE: each mesh's own bake, the other objects' sphere sets "
            "as blockers by SH exponentiation (Ren et al. 2006), the scene's point/spot lights by SH gradients "
            "(Annen et al. 2004).  Bakes and spheres are cached in SCENE.dynamic.npz.  See docs/dynamic.md."
        ),
    )
    p.add_argument("scene", metavar="SCENE", help="a .glb or .gltf with meshes and node animations")
    p.add_argument(
        "--light",
        required=True,
        type=light_source,
        metavar="LIGHT",
        help="distant light: light.json, an environment map or a bundled HDRI's name",
    )
    p.add_argument(
        "--order",
        type=positive_int("--order", 1, 8),
        default=defaults.order,
        metavar="N",
        help="SH order 1..8 (default %(default)s)",
    )
    p.add_argument(
        "--spheres",
        type=positive_int("--spheres", 1, MAX_SPHERES),
        default=DEFAULT_SPHERES,
        metavar="K",
        help=f"spheres per object 1..{MAX_SPHERES} (default %(default)s)",
    )
    p.add_argument(
        "--frames",
        type=positive_int("--frames", 1, 100000),
        metavar="F",
        help="frames (default: the animation at --fps)",
    )
    p.add_argument(
        "--fps",
        type=real("--fps", above=0.0, hi=1000.0),
        default=24.0,
        metavar="R",
        help="frames per second (default 24)",
    )
    p.add_argument("--method", choices=("ol", "hybrid"), default="ol", help="SH exponentiation method (default ol)")
    p.add_argument("--exact", action="store_true", help="the exact chain of SH triple products (slower reference)")
    p.add_argument(
        "--shadows",
        choices=("spheres", "fields"),
        default="spheres",
        help="moving blockers as sphere sets (SH exponentiation, Ren 2006; default) or precomputed shadow fields "
        "(Zhou et al. 2005: any shape, thin plates too; cached in SCENE.fields.npz)",
    )
    add_wavelet_field_args(p)
    p.add_argument(
        "--no-local-lights",
        action="store_true",
        help="ignore the scene's local lights: KHR_lights_punctual lights and emissive meshes (source radiance "
        "fields, Zhou et al. 2005; cached in SCENE.sources.npz)",
    )
    p.add_argument(
        "--mode",
        choices=("unshadowed", "shadowed", "interreflected"),
        default=defaults.mode,
        help="bake mode (default %(default)s)",
    )
    p.add_argument(
        "--rays",
        type=positive_int("--rays", 1, 1 << 20),
        default=defaults.rays,
        metavar="N",
        help="bake rays per vertex (default %(default)s)",
    )
    p.add_argument(
        "--seed",
        type=seed,
        default=defaults.seed,
        metavar="S",
        help="seed of bakes and sphere fits (default %(default)s)",
    )
    p.add_argument("--no-cache", action="store_true", help="neither read nor write SCENE.dynamic.npz")
    p.add_argument("--size", default="320x240", metavar="WxH", help="image size of .gif/.mp4 (default 320x240)")
    p.add_argument(
        "--exposure",
        type=real("--exposure", -64.0, 64.0),
        default=0.0,
        metavar="EV",
        help="image exposure: radiance x 2^EV, EV in -64..64 (default 0)",
    )
    p.add_argument(
        "--draw-spheres", metavar="OUT.glb", help="also write the sphere sets at the first frame, to inspect"
    )
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="OUT.gif, OUT.mp4, OUT.npz, or OUT.glb: the scene for prtkit view, shaded live in the page",
    )
    add_ldprt_args(p)  # --self-shadow, --raster-radius: a skinned LDPRT .glb (cli/animate_ldprt.py)
    add_summary_args(p, "no progress bars, no summary line")
    p.set_defaults(func=reported("animate", run))


def add_wavelet_field_args(p) -> None:
    """``--basis``, ``--cube-size``, ``--terms``, ``--field-terms``: the wavelet shadow fields (docs/dynamic.md)."""
    from ..kinds.dynamic.wavelet_params import (
        BASES,
        DEFAULT_FIELD_TERMS,
        DEFAULT_LIGHT_TERMS,
        DEFAULT_WAVELET_CUBE_SIZE,
    )

    p.add_argument(
        "--basis",
        choices=BASES,
        default=BASES[0],
        help="basis of --shadows fields: sh (default) or wavelet (Haar on the cube: a sun's sharp shadows; "
        "the light an environment map or a wavelet light; cached in SCENE.wfields.npz)",
    )
    p.add_argument(
        "--cube-size",
        type=positive_int("--cube-size", 2, 64),
        metavar="N",
        help=f"--basis wavelet: cube face size, a power of two (default {DEFAULT_WAVELET_CUBE_SIZE})",
    )
    p.add_argument(
        "--terms",
        type=positive_int("--terms", 1, 6 * 64 * 64),
        metavar="K",
        help=f"--basis wavelet: light terms kept, 1..6 N^2 (default {DEFAULT_LIGHT_TERMS})",
    )
    p.add_argument(
        "--field-terms",
        type=positive_int("--field-terms", 1, 6 * 64 * 64),
        metavar="K",
        help=f"--basis wavelet: Haar terms kept per field sample, 1..6 N^2 (default {DEFAULT_FIELD_TERMS})",
    )


def check_wavelet_args(args, out: Path):
    """None for ``--basis sh``; for ``--basis wavelet`` (the field options, the light terms), after one-line
    refusals of what it cannot do; its flags without it are refused too."""
    if args.basis != "wavelet":
        for flag, value in (
            ("--cube-size", args.cube_size),
            ("--terms", args.terms),
            ("--field-terms", args.field_terms),
        ):
            if value is not None:
                raise PrtkitError(f"{flag}: applies to --basis wavelet")
        return None
    if args.shadows != "fields":
        raise PrtkitError("--basis wavelet: applies to --shadows fields (sphere sets shadow in SH)")
    from ..transfer import BakeOptions

    defaults = BakeOptions()  # SH-only flags given with --basis wavelet would have no effect: refused
    for flag, given in (("--order", args.order != defaults.order), ("--rays", args.rays != defaults.rays)):
        if given:
            raise PrtkitError(
                f"{flag}: applies to --basis sh (the wavelet receivers are baked on the cube, 12 N^2 rays a vertex)"
            )
    from ..kinds.dynamic.wavelet_fields import default_options
    from ..kinds.dynamic.wavelet_params import DEFAULT_LIGHT_TERMS

    opt = default_options(args.cube_size, args.field_terms)
    m = 6 * opt.cube_size**2
    terms = min(DEFAULT_LIGHT_TERMS, m) if args.terms is None else args.terms
    if terms > m:
        raise PrtkitError(f"--terms: must be 1..{m} (6 N^2 at cube size {opt.cube_size}), got {terms}")
    return opt, terms


def refuse_local_lights(args, prepared) -> None:
    """``--basis wavelet`` shades a distant light only: a scene with point or spot lights needs --no-local-lights."""
    if prepared.scene.lights and not args.no_local_lights:
        raise PrtkitError(
            f"{args.scene}: has {len(prepared.scene.lights)} point or spot lights; --basis wavelet shades a distant "
            "light only (add --no-local-lights)"
        )


def warn_unlit_sources(args, emission) -> None:
    """One line of warning when the page will not shade the scene's emissive meshes' light (with --shadows
    fields only); ``emission`` the run's (:func:`~prtkit.kinds.dynamic.sources.scene_emission`, None without
    local lights)."""
    if emission is not None and any(e is not None for e in emission):
        warning = "emissive meshes light the page with --shadows fields only"
        print(f"prtkit: warning: {args.scene}: {warning}", file=sys.stderr)


def wavelet_frames(args, prepared, times, wave, cube, emission):
    """The frames of ``--basis wavelet``: the scene's wavelet fields and transfers under the light ``cube``, plus
    the lamps' light when ``emission`` (the run's) is given."""
    from ..kinds.dynamic.wavelet_fields import animate_wavelet_fields, prepare_wavelet_fields

    opt, terms = wave
    ws = prepare_wavelet_fields(prepared, opt, args.mode, not args.no_cache, args.seed, quiet=args.quiet)
    frames = animate_wavelet_fields(prepared, ws, cube, times, terms, lights=[], quiet=args.quiet)
    if emission is not None:  # emissive meshes light the others by their wavelet radiance fields
        from ..kinds.dynamic.wavelet_sources import animate_wavelet_sources, prepare_wavelet_sources

        sources = prepare_wavelet_sources(prepared, opt, cache=not args.no_cache, quiet=args.quiet, emission=emission)
        frames.radiance = frames.radiance + animate_wavelet_sources(prepared, ws, sources, times, quiet=args.quiet)
    return frames


def run(args) -> int:
    import numpy as np

    from ..io.animation import check_animation_writer
    from ..io.atomic import atomic_write_bytes, check_outputs
    from ..kinds.dynamic.animate_glb import MAX_VIEW_ORDER
    from ..kinds.dynamic.scene import animate_scene, prepare_scene, spheres_glb
    from ..kinds.dynamic.sources import scene_emission
    from ..kinds.sh.relight import resolve_light
    from ..relight.finite import finite_radiance
    from ..transfer import BakeOptions

    if takes_ldprt(args):  # an LDPRT bake plays its own skin animation (docs/ldprt.md)
        return run_ldprt(args)
    size = parse_size(args.size)
    out = Path(args.output)
    suffix = out.suffix.lower()
    if suffix not in OUT_SUFFIXES:
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use {', '.join(OUT_SUFFIXES)})")
    outputs = [out] if args.draw_spheres is None else [out, Path(args.draw_spheres)]
    if args.draw_spheres is not None and Path(args.draw_spheres).suffix.lower() != ".glb":
        raise PrtkitError(f"{args.draw_spheres}: --draw-spheres writes a .glb")
    check_outputs(outputs, [args.scene, *light_files(args.light)])
    if args.shadows == "fields":
        for flag, given in (
            ("--exact", args.exact),
            ("--method hybrid", args.method != "ol"),
            ("--draw-spheres", args.draw_spheres is not None),
        ):
            if given:
                raise PrtkitError(f"{flag}: applies to --shadows spheres (shadow fields combine by triple products)")
    wave = check_wavelet_args(args, out)  # None, or --basis wavelet's (field options, light terms)
    if suffix == ".glb" and (args.exact or args.method != "ol"):
        raise PrtkitError(f"{out}: the viewer shades with --method ol only (no --exact, no hybrid)")
    if suffix == ".glb" and args.order > MAX_VIEW_ORDER:
        raise PrtkitError(f"{out}: the viewer shades orders up to {MAX_VIEW_ORDER}, not {args.order}")
    if suffix not in (".npz", ".glb"):
        check_animation_writer(out)
    if not Path(args.scene).exists():
        raise PrtkitError(f"{args.scene}: no such file")
    if Path(args.scene).suffix.lower() not in (".glb", ".gltf"):
        raise PrtkitError(f"{args.scene}: not a glTF scene (expected a .glb or .gltf with meshes and node animations)")
    check_bake_and_light(light=args.light)
    wavelets = wave is not None
    if wavelets:
        from ..kinds.dynamic.wavelet_fields import light_cube

        light = light_cube(args.light, wave[0].cube_size)
    else:
        light = resolve_light(args.light, args.order)
    options = BakeOptions(mode=args.mode, order=args.order, rays=args.rays, seed=args.seed, quiet=args.quiet)
    if wavelets:  # the objects' meshes and which casts: their SH bakes are not used
        options = BakeOptions(mode="unshadowed", order=1, seed=args.seed, quiet=args.quiet)
    # With wavelets the scene's cheap order-1 bake is not cached: SCENE.dynamic.npz keeps the SH bakes.
    prepared = prepare_scene(
        args.scene, options, spheres=args.spheres, seed=args.seed, cache=not (args.no_cache or wavelets),
        quiet=args.quiet,
    )  # fmt: skip
    if wavelets:
        refuse_local_lights(args, prepared)
    # The emissive meshes' light, read once a run (an emissive texture decoded once) for the sources, the
    # warning and the self-light; None without local lights (nothing reads it then).
    emission = None if args.no_local_lights else scene_emission(prepared)
    if suffix == ".glb" and wavelets:  # the page shades the wavelet fields on the GPU (docs/dynamic.md)
        from ..kinds.dynamic.wavelet_fields import prepare_wavelet_fields
        from ..kinds.dynamic.wavelet_fields_glb import wavelet_scene_glb

        ws = prepare_wavelet_fields(prepared, wave[0], args.mode, not args.no_cache, args.seed, quiet=args.quiet)
        lamps = own = None
        if emission is not None:  # the page shades the lamps' wavelet source fields and adds their glow
            from ..kinds.dynamic.self_light import scene_self_light
            from ..kinds.dynamic.wavelet_sources import prepare_wavelet_sources

            lamps = prepare_wavelet_sources(
                prepared, wave[0], cache=not args.no_cache, quiet=args.quiet, emission=emission
            )
            own = scene_self_light(prepared, emission=emission)
        atomic_write_bytes(out, wavelet_scene_glb(prepared, ws, wave[1], lamps, self_light=own))
        note(args, outputs=outputs, frames=0, vertices=prepared.n_vertices, objects=len(prepared.objects))
        return 0
    if suffix == ".glb":
        from ..kinds.dynamic.animate_glb import dynamic_scene_glb
        from ..kinds.dynamic.sources import prepare_sources

        fields = sources = None
        if args.shadows == "fields":  # the page shadows with the fields themselves (docs/dynamic.md)
            from ..kinds.dynamic.fields import prepare_fields

            fields = prepare_fields(prepared, cache=not args.no_cache, quiet=args.quiet)
            if emission is not None:  # the emissive meshes light the others in the page by their fields
                sources = prepare_sources(prepared, cache=not args.no_cache, quiet=args.quiet, emission=emission)
        else:
            warn_unlit_sources(args, emission)
        own = None
        if emission is not None:  # each source's glow and its own emitters' light, added by the page
            from ..kinds.dynamic.self_light import scene_self_light

            own = scene_self_light(prepared, emission=emission)
        atomic_write_bytes(out, dynamic_scene_glb(prepared, fields, sources, self_light=own))
        if args.draw_spheres is not None:
            atomic_write_bytes(args.draw_spheres, spheres_glb(prepared, 0.0))
        note(args, outputs=outputs, frames=0, vertices=prepared.n_vertices, objects=len(prepared.objects))
        if not args.quiet:
            print(
                f"{out}: {len(prepared.objects)} objects, {prepared.n_vertices} vertices, for prtkit view",
                file=sys.stderr,
            )
        return 0
    times = frame_times(prepared.scene.duration, args.frames, args.fps)
    drawn = spheres_glb(prepared, float(times[0])) if args.draw_spheres is not None else None
    local: list | None = [] if args.no_local_lights else None
    with np.errstate(over="ignore", invalid="ignore"):  # radiance beyond float32 is refused below, in one line
        fields = None
        if wavelets:
            frames = wavelet_frames(args, prepared, times, wave, light, emission)
        elif args.shadows == "fields":
            from ..kinds.dynamic.fields import animate_fields, prepare_fields

            fields = prepare_fields(prepared, cache=not args.no_cache, quiet=args.quiet)
            frames = animate_fields(prepared, fields, light, times, lights=local, quiet=args.quiet)
        else:
            frames = animate_scene(prepared, light, times, args.method, args.exact, lights=local, quiet=args.quiet)
        if emission is not None and not wavelets:  # emissive meshes light the others by their radiance fields
            from ..kinds.dynamic.sources import animate_sources, prepare_sources

            sources = prepare_sources(prepared, cache=not args.no_cache, quiet=args.quiet, emission=emission)
            frames.radiance = frames.radiance + animate_sources(prepared, fields, sources, times, quiet=args.quiet)
        if emission is not None:  # each source's glow and its own emitters' light on the rest of it
            from ..kinds.dynamic.self_light import scene_self_light

            frames.radiance = frames.radiance + scene_self_light(prepared, emission=emission)[None]
    frames.radiance = finite_radiance(lambda: frames.radiance, args.scene, args.light)
    write_frames(out, frames, size, args.exposure, args.quiet, args.fps)
    if drawn is not None:
        atomic_write_bytes(args.draw_spheres, drawn)
    n_blockers = sum(len(o.spheres) for o in prepared.objects if o.spheres is not None)
    note(
        args, outputs=outputs, frames=len(times), vertices=prepared.n_vertices, objects=len(prepared.objects),
        spheres=n_blockers, cache=prepared.stats["cache"],
    )  # fmt: skip
    if args.quiet:
        return 0
    how = "shadow fields" if args.shadows == "fields" else ("product chain" if args.exact else args.method)
    how = "wavelet shadow fields" if wavelets else how
    print(
        f"{out}: {len(times)} frames, {prepared.n_vertices} vertices, {len(prepared.objects)} objects, "
        f"{n_blockers} spheres, {how} (cache {prepared.stats['cache']})",
        file=sys.stderr,
    )
    return 0
