"""``prtkit animate LDPRT.glb``: play a skinned LDPRT bake's skin animation on the CPU, each frame shaded by the
bake's rotated lobes (``--self-shadow lobes``, the default) or by its own pose's shadows rasterised per vertex
(``--self-shadow rasterize``, Kautz, Lehtinen & Aila 2004; docs/ldprt.md, "Animated self-shadow by
rasterisation").  cmd_animate.py hands a SCENE here when the registry names it an LDPRT bake (:func:`takes`)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import PrtkitError
from ._args import light_files, parse_size
from .ldprt_proxy import PROXY_FLAGS, add_raster_proxy_args, raster_proxy_of
from .render_ldprt import add_self_shadow_args
from .summary import note

#: What ``prtkit animate`` writes for an LDPRT scene (the viewer plays the .glb itself: prtkit view).
OUT_SUFFIXES = (".gif", ".mp4", ".npz")


def add_args(p) -> None:
    """``--self-shadow``, ``--raster-radius``, ``--raster-proxy`` and ``--proxy-faces`` of ``prtkit animate``."""
    add_self_shadow_args(
        p,
        "skinned LDPRT .glb: shade each frame with the bake's rotated lobes (default) or rasterise the "
        "posed triangles into each vertex's hemisphere (Kautz et al. 2004; docs/ldprt.md)",
    )
    add_raster_proxy_args(p)


def takes(args) -> bool:
    """Whether SCENE is an LDPRT bake, whose own skin animation :func:`run` plays (the registry decides);
    for any other scene ``--self-shadow`` and ``--raster-radius`` are refused in one line."""
    from ..kinds.registry import kind_of

    scene = Path(args.scene)
    if not scene.is_file():  # cmd_animate says "no such file"
        return False
    kind = None
    if scene.suffix.lower() in (".glb", ".npz"):
        try:
            kind = kind_of(scene)
        except PrtkitError:  # a plain glTF scene is no bake: the dynamic scene path takes it
            kind = None
    if kind is not None and kind.name == "ldprt" and kind.can("animate"):
        return True
    for flag, val in (("--self-shadow", "self_shadow"), ("--raster-radius", "raster_radius"), *PROXY_FLAGS):
        if getattr(args, val, None) is not None:
            raise PrtkitError(
                f"{flag} applies to skinned LDPRT .glb scenes only ({scene} is not one; fit one with "
                "prtkit ldprt BAKE --skin MESH -o X.glb)"
            )
    return False


def frame_times(duration: float, frames: int | None, fps: float):
    """Times (F,) in seconds: ``frames`` at ``fps`` or, by default, the whole animation (one frame if static)."""
    import numpy as np

    n = frames if frames is not None else max(1, int(np.floor(duration * fps + 1e-9)) + 1)
    return np.arange(n) / fps


def write_frames(out: Path, frames, size, exposure: float, quiet: bool, fps: float) -> None:
    """Write animated ``frames`` to ``out``: a .npz of ``radiance``, ``positions`` (float32), ``times`` and
    ``faces`` (int32), else the frames drawn at ``size`` and ``exposure`` as a .gif/.mp4 at ``fps``."""
    import numpy as np

    from ..io.animation import write_animation
    from ..io.atomic import atomic_write_bytes
    from ..io.npz import deterministic_npz
    from .render_ldprt import draw_frames

    if out.suffix.lower() == ".npz":
        data = {
            "radiance": frames.radiance,
            "positions": frames.positions.astype(np.float32),
            "times": frames.times,
            "faces": frames.faces.astype(np.int32),
        }
        atomic_write_bytes(out, deterministic_npz(data))
    else:
        write_animation(out, draw_frames(frames, size, exposure, quiet), fps=fps)


def _refuse_scene_flags(args) -> None:
    """The dynamic-scene flags that mean nothing for one skinned bake (its own order, lobes and transfer are used);
    a flag left at its default cannot be told from one not given and passes."""
    from ..kinds.dynamic.params import DEFAULT_SPHERES
    from ..transfer import BakeOptions

    d = BakeOptions()
    for flag, given in (
        ("--draw-spheres", getattr(args, "draw_spheres", None) is not None),
        ("--exact", getattr(args, "exact", False)),
        ("--method hybrid", getattr(args, "method", "ol") != "ol"),
        ("--shadows fields", getattr(args, "shadows", "spheres") != "spheres"),
        ("--basis wavelet", getattr(args, "basis", "sh") != "sh"),
        ("--cube-size", getattr(args, "cube_size", None) is not None),
        ("--terms", getattr(args, "terms", None) is not None),
        ("--field-terms", getattr(args, "field_terms", None) is not None),
        ("--no-local-lights", getattr(args, "no_local_lights", False)),
        ("--no-cache", getattr(args, "no_cache", False)),
        ("--order", getattr(args, "order", d.order) != d.order),
        ("--mode", getattr(args, "mode", d.mode) != d.mode),
        ("--rays", getattr(args, "rays", d.rays) != d.rays),
        ("--seed", getattr(args, "seed", d.seed) != d.seed),
        ("--spheres", getattr(args, "spheres", DEFAULT_SPHERES) != DEFAULT_SPHERES),
    ):
        if given:
            raise PrtkitError(f"{flag}: applies to dynamic scenes, not to LDPRT bakes ({args.scene} is one)")


def run(args) -> int:
    """Play the skin animation of the LDPRT bake ``args.scene`` under ``args.light`` into ``args.output``."""
    import numpy as np

    from ..io.animation import check_animation_writer
    from ..io.atomic import check_outputs
    from ..kinds.ldprt.animate_raster import animate_ldprt
    from ..kinds.ldprt.skin import load_animated_ldprt
    from ..kinds.sh.relight import resolve_light
    from ..relight.finite import finite_radiance
    from ._args import check_bake_and_light
    from .render_ldprt import check_raster_radius

    out = Path(args.output)
    suffix = out.suffix.lower()
    if suffix == ".glb":
        raise PrtkitError(f"{out}: prtkit view plays the LDPRT .glb itself; animate writes .gif, .mp4 or .npz for it")
    if suffix not in OUT_SUFFIXES:
        raise PrtkitError(f"{out}: unknown output format {out.suffix!r} (use {', '.join(OUT_SUFFIXES)})")
    _refuse_scene_flags(args)
    rasterize = check_raster_radius(args)
    proxy, proxy_faces = raster_proxy_of(args, rasterize)
    size = parse_size(getattr(args, "size", "320x240"))
    check_outputs([out], [args.scene, *light_files(args.light)])
    if suffix != ".npz":
        check_animation_writer(out)
    check_bake_and_light(light=args.light)
    anim = load_animated_ldprt(args.scene) if Path(args.scene).suffix.lower() == ".glb" else None
    if anim is None or anim.scene is None:
        raise PrtkitError(
            f"{args.scene}: has no skin animation to play (animate takes a skinned LDPRT .glb: prtkit ldprt -o X.glb)"
        )
    light = resolve_light(args.light, anim.bake.order)
    fps = float(getattr(args, "fps", 24.0))
    times = frame_times(anim.duration, getattr(args, "frames", None), fps)
    quiet = bool(getattr(args, "quiet", False))
    with np.errstate(over="ignore", invalid="ignore"):  # radiance beyond float32 is refused below, in one line
        frames = animate_ldprt(
            anim, light, times, self_shadow="rasterize" if rasterize else "lobes", radius=args.raster_radius,
            raster_proxy=proxy, proxy_faces=proxy_faces, quiet=quiet,
        )  # fmt: skip
    frames.radiance = finite_radiance(lambda: frames.radiance, args.scene, args.light)
    write_frames(out, frames, size, float(getattr(args, "exposure", 0.0)), quiet, fps)
    v = anim.bake.n_vertices
    note(args, outputs=[out], frames=len(times), vertices=v, objects=1)
    if not quiet:
        how = "rasterised self-shadow" if rasterize else f"LDPRT {anim.bake.lobes} lobe(s)"
        how += ", far proxy mesh" if proxy == "mesh" else ""
        print(f"{out}: {len(times)} frames, {v} vertices, skinned LDPRT bake, {how}", file=sys.stderr)
    return 0
