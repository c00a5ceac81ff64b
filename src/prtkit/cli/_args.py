"""Parsing helpers shared by the subcommands (each error names the option).

argparse types (:func:`floats`, :func:`positive_int`, :func:`seed`, :func:`real`)
fail at parse time, before any work; the
value parsers (:func:`number`, :func:`integer`, :func:`degrees_triple`,
:func:`parse_camera`, :func:`parse_size`) raise ValueError, which the CLI
reports as one line with exit status 2.
"""

from __future__ import annotations

import argparse
import math
import re
from typing import TYPE_CHECKING, NamedTuple

if TYPE_CHECKING:
    import numpy as np


def floats(n_allowed: tuple[int, ...], name: str, lo: float | None = None, hi: float | None = None):
    """argparse type: comma-separated finite floats, count in ``n_allowed``, each in lo..hi if given."""

    def parse(text: str):
        try:
            vals = [float(x) for x in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected comma-separated numbers, got {text!r}") from None
        if len(vals) not in n_allowed or not all(math.isfinite(x) for x in vals):
            want = " or ".join(str(n) for n in n_allowed)
            raise argparse.ArgumentTypeError(f"{name}: expected {want} finite numbers, got {text!r}")
        if (lo is not None and min(vals) < lo) or (hi is not None and max(vals) > hi):
            rng = (
                f"{lo:g}..{hi:g}"
                if lo is not None and hi is not None
                else f">= {lo:g}"
                if lo is not None
                else f"<= {hi:g}"
            )
            raise argparse.ArgumentTypeError(f"{name}: each value must be in {rng}, got {text!r}")
        return vals

    return parse


def positive_int(name: str, lo: int = 1, hi: int | None = None):
    def parse(text: str):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected an integer, got {text!r}") from None
        if v < lo or (hi is not None and v > hi):
            rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
            raise argparse.ArgumentTypeError(f"{name}: must be {rng}, got {v}")
        return v

    return parse


def seed(text: str) -> int:
    """argparse type of ``--seed``: an integer in 0..``transfer.options.MAX_SEED`` (refused at parse time otherwise)."""
    from ..transfer.options import MAX_SEED

    return positive_int("--seed", 0, MAX_SEED)(text)


def light_source(text: str) -> str:
    """``--light`` (and ``prtkit light INPUT``): a file as given, or a bundled HDRI by name when no such file is
    here: ``venice_sunset_512`` or a prefix of one name, ``venice_sunset`` (``prtkit info --data`` lists them).
    Anything else is returned as given, for the reader to refuse naming it."""
    from pathlib import Path

    from ..resources import bundled_hdris

    if not text or Path(text).exists() or Path(text).suffix or "/" in text:
        return text
    maps = bundled_hdris()
    hits = [p for stem, p in maps.items() if stem == text] or [p for stem, p in maps.items() if stem.startswith(text)]
    return str(hits[0]) if len(hits) == 1 else text


def mesh_source(text: str) -> str:
    """argparse type of a mesh argument (``prtkit bake MESH``, ``--blocker``, ``prtkit info FILE``): a file as
    given, or a bundled mesh by name when no such file is here: ``bunny_5k`` or a unique prefix of one name,
    ``bunny`` (``prtkit info --data`` lists them).  A path (a suffix or a folder in it) is returned as given,
    for the reader to refuse naming it; a bare name that is neither is refused now, in one line listing the
    bundled meshes (an InputError: ``prtkit: error: NAME: ...``, exit status 2)."""
    from pathlib import Path

    from ..errors import InputError
    from ..resources import bundled_meshes

    if not text or Path(text).exists() or Path(text).suffix or "/" in text or "\\" in text:
        return text
    meshes = bundled_meshes()
    hits = [name for name in meshes if name == text] or [name for name in meshes if name.startswith(text)]
    if len(hits) == 1:
        return str(meshes[hits[0]])
    names = ", ".join(hits) or ", ".join(meshes) or "none"
    what = "matches several bundled meshes" if hits else "nor the name of a bundled mesh"
    raise InputError(text, f"no such file, {what} ({names}; prtkit info --data)")


def real(name: str, lo: float | None = None, hi: float | None = None, *, above: float | None = None):
    """argparse type: one finite float in lo..hi (and > ``above``), refused at parse time naming ``name``."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        bad = not math.isfinite(v) or (lo is not None and v < lo) or (hi is not None and v > hi)
        if bad or (above is not None and not v > above):
            parts = ([f"> {above:g}"] if above is not None else []) + ([f">= {lo:g}"] if lo is not None else [])
            parts += [f"<= {hi:g}"] if hi is not None else []
            rng = f" ({', '.join(parts)})" if parts else ""
            raise argparse.ArgumentTypeError(f"{name}: expected a finite number{rng}, got {text!r}")
        return v

    return parse


def crease_angle(text: str) -> float:
    """argparse type of ``--crease-angle``: degrees, checked by their owner (``geometry.creases``) at parse time."""
    from ..errors import ParameterError
    from ..geometry.creases import check_crease_angle
    from ._params import flag_of

    try:
        return check_crease_angle(real("--crease-angle")(text))
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(f"{flag_of(exc.parameter)}: {exc.problem}") from None


def add_crease_angle_arg(p: argparse.ArgumentParser) -> None:
    """``--crease-angle DEG`` of ``prtkit bake`` (every path: per vertex, wavelet, texture, adaptive, batch)."""
    from ..geometry.params import CREASE_ANGLE_RANGE, DEFAULT_CREASE_ANGLE

    lo, hi = CREASE_ANGLE_RANGE
    p.add_argument(
        "--crease-angle",
        type=crease_angle,
        default=DEFAULT_CREASE_ANGLE,
        metavar="DEG",
        help=f"meshes without normals: split the computed normals where faces meet at more than DEG degrees, "
        f"{lo:g}..{hi:g} (default %(default)g; {hi:g}: smooth across every edge; docs/baking.md)",
    )


def number(text: str, name: str, lo: float | None = None, hi: float | None = None) -> float:
    """A finite float in lo..hi; ValueError naming the option."""
    try:
        v = float(text)
    except (TypeError, ValueError):
        v = float("nan")
    if not math.isfinite(v) or (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = f" in {lo:g}..{hi:g}" if lo is not None and hi is not None else ""
        raise ValueError(f"{name}: expected a finite number{rng}, got {text!r}")
    return v


def integer(text: str, name: str, lo: int, hi: int) -> int:
    """An int in lo..hi; ValueError naming the option."""
    try:
        v = int(text)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected an integer in {lo}..{hi}, got {text!r}") from None
    if not lo <= v <= hi:
        raise ValueError(f"{name}: expected an integer in {lo}..{hi}, got {v}")
    return v


def degrees_triple(text: str, name: str) -> list[float]:
    """1 to 3 comma-separated angles in degrees (yaw[,pitch[,roll]]); ValueError naming the option."""
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if not 1 <= len(vals) <= 3 or not all(math.isfinite(x) for x in vals):
        raise ValueError(f"{name}: expected 1 to 3 comma-separated degrees (yaw[,pitch[,roll]]), got {text!r}")
    return vals


def parse_camera(text: str) -> tuple[float, float, float | None]:
    """``"auto"`` or ``"YAW,PITCH[,DIST]"`` -> (yaw, pitch, dist or None); ValueError naming --camera."""
    from ..runtimes.gl.camera import AUTO_PITCH, AUTO_YAW  # the library loads only when a command needs it

    t = (text or "").strip().lower()
    if t == "auto":
        return AUTO_YAW, AUTO_PITCH, None
    try:
        vals = [float(v) for v in t.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"--camera: expected auto or YAW,PITCH[,DIST] (degrees, bounding radii), got {text!r}")
    if not -90.0 < vals[1] < 90.0:
        raise ValueError(f"--camera: pitch must be in (-90, 90) degrees, got {vals[1]:g}")
    if len(vals) == 3 and vals[2] <= 0:
        raise ValueError(f"--camera: DIST must be positive (units of the bounding radius), got {vals[2]:g}")
    return vals[0], vals[1], (vals[2] if len(vals) == 3 else None)


def parse_size(text: str, lo: int = 16, hi: int = 8192) -> tuple[int, int]:
    """``"WxH"`` or ``"N"`` (square) -> (width, height), each in lo..hi and W * H within the limit
    ``render_pixels`` (docs/limits.md); ValueError naming --size."""
    m = re.fullmatch(r"\s*(\d+)\s*(?:[xX]\s*(\d+))?\s*", text or "")
    if m:
        w = int(m.group(1))
        h = int(m.group(2)) if m.group(2) else w
        if lo <= w <= hi and lo <= h <= hi:
            from ..errors import PrtkitError
            from ..limits import check_limit

            try:  # the framebuffers of W x H pixels are made later, by the OpenGL driver
                check_limit("render_pixels", w * h, f"{w} x {h}")
            except PrtkitError as exc:
                raise ValueError(f"--size: {exc}") from None
            return w, h
    raise ValueError(f"--size: expected WxH with W and H in {lo}..{hi}, got {text!r}")


def light_files(spec) -> list[str]:
    """The files a ``--light`` (or ``prtkit light`` INPUT) may read: for :func:`prtkit.io.atomic.check_outputs`.

    A file is itself; a ``{face}`` pattern is its six faces (px, nx, py, ny,
    pz, nz); a folder of faces is passed as the folder (every file in it
    counts as an input).
    """
    if spec is None:
        return []
    from ..lights import FACE_NAMES

    text = str(spec)
    if "{face}" in text:
        return [text.replace("{face}", n) for n in FACE_NAMES]
    return [text]


def add_wavelet_light_args(p: argparse.ArgumentParser) -> None:
    """``--terms K`` and ``--weighting W``: how a wavelet bake's light is cut (relight, render)."""
    from ..kinds.wavelet.params import DEFAULT_TERMS

    p.add_argument(
        "--terms",
        type=int,
        metavar="K",
        help=f"wavelet bake: light terms kept, 1..6 N^2 (default {DEFAULT_TERMS} from a map; "
        "a light file: all it holds)",
    )
    p.add_argument(
        "--weighting",
        choices=("area", "none", "transport"),
        help="wavelet bake: how the K terms are ranked (default area; transport: by this bake's transfer)",
    )


class ViewSettings(NamedTuple):
    """The view options of ``prtkit render`` (both its SH/wavelet and its LDPRT paths), parsed."""

    width: int
    height: int
    yaw: float
    pitch: float
    dist: float | None
    fov: float
    exposure: float
    fps: float
    samples: int
    rotate: list[float] | None  # --rotate-light degrees (yaw, pitch[, roll]), or None
    rot: np.ndarray | None  # its rotation matrix, or None


def view_settings(args) -> ViewSettings:
    """``--size``, ``--camera``, ``--fov``, ``--exposure``, ``--fps``, ``--samples`` and ``--rotate-light``
    of ``prtkit render``, checked in that order; ValueError naming the first bad option."""
    from ..lights import rotation_from

    width, height = parse_size(args.size)
    yaw, pitch, dist = parse_camera(args.camera)
    fov = number(args.fov, "--fov", 1.0, 170.0)
    exposure = number(args.exposure, "--exposure", -64.0, 64.0)
    fps = number(args.fps, "--fps", 0.1, 100.0)
    samples = integer(args.samples, "--samples", 1, 64)
    rotate = None if args.rotate_light is None else degrees_triple(args.rotate_light, "--rotate-light")
    rot = None if rotate is None else rotation_from(rotate)
    return ViewSettings(width, height, yaw, pitch, dist, fov, exposure, fps, samples, rotate, rot)


def check_bake_and_light(baked=None, light=None) -> None:
    """One-line refusals, before any loader guesses: a light given where a bake goes (``baked``), and an
    ``.npz`` ``--light`` that is not a wavelet light (it would be read as a picture: "cannot decode image")."""
    from pathlib import Path

    from ..errors import InputError
    from ..kinds.registry import light_kind

    if baked is not None:
        b = Path(baked)
        if b.suffix.lower() == ".json" and b.is_file():
            raise InputError(b, "is a light JSON, not a bake; give it as --light")
        if light_kind(b) == "wavelet":
            raise InputError(b, "is a wavelet light, not a bake; give it as --light")
    if light is not None:
        p = Path(light)
        if p.suffix.lower() == ".npz" and p.is_file() and light_kind(p) != "wavelet":
            raise InputError(
                p, "is not a light (--light takes a light JSON, an environment map or a wavelet light .npz)"
            )
