"""``prtkit relight`` of a texture bake: radiance per texel (.npz) or a lightmap (.exr/.png/.ktx2)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

from ..errors import PrtkitError

TEXTURE_OUT_SUFFIXES = (".npz", ".exr", ".png", ".ktx2")


def relight_texture(args, bake) -> int:
    """Relight ``bake`` (a :class:`prtkit.kinds.texture.TextureBake`) under ``args.light`` into ``args.output``.

    .npz: ``radiance`` (N, 3) float32 per valid texel with ``texel_index`` (N, 2)
    and ``texture_size``; .exr: the linear lightmap (H, W, 3), float32, gutters
    dilated; .png: the same, exposed by ``--exposure`` and sRGB-encoded; .ktx2: the linear lightmap as
    KTX 2.0 RGBA16F (VK_FORMAT_R16G16B16A16_SFLOAT, alpha 1, rows top first), what engines load as a
    texture (:mod:`prtkit.kinds.texture.ktx2`).
    """
    import numpy as np

    from ..io.atomic import atomic_path
    from ..io.images import write_image
    from ..io.npz import deterministic_npz
    from ..kinds.sh.relight import resolve_light
    from ..kinds.texture.model import lightmap, relight_texture_bake
    from ..relight.finite import finite_radiance

    out = Path(args.output)
    suffix = out.suffix.lower()
    if suffix not in TEXTURE_OUT_SUFFIXES:
        raise PrtkitError(f"{out}: a texture bake relights to {', '.join(TEXTURE_OUT_SUFFIXES)}, not {suffix!r}")
    for flag, val in (("--view", args.view), ("--set", args.set_name), ("--terms", args.terms)):
        if val is not None:
            raise PrtkitError(f"{flag} does not apply to a texture bake ({args.baked})")
    light = resolve_light(args.light, bake.order, args.rotate)
    radiance = finite_radiance(lambda: relight_texture_bake(bake, light), args.baked, args.light)
    if suffix == ".npz":
        data = deterministic_npz(
            {
                "radiance": radiance.astype(np.float32),
                "texel_index": bake.texel_index.astype(np.int32),
                "texture_size": np.array(bake.texture_size, np.int32),
            }
        )
        with atomic_path(out) as tmp:
            tmp.write_bytes(data)
    elif suffix == ".exr":
        write_image(out, lightmap(bake, radiance))
    elif suffix == ".ktx2":
        _write_ktx2(out, lightmap(bake, radiance), args.baked)
    else:
        write_image(out, lightmap(bake, radiance) * 2.0**args.exposure)
    w, h = bake.texture_size
    if not getattr(args, "quiet", False):
        print(
            f"wrote {out} ({bake.n_texels} texels of {w}x{h}, "
            f"mean radiance {', '.join(f'{x:.3g}' for x in radiance.mean(0))})",
            file=sys.stderr,
        )
    return 0


def _write_ktx2(out: Path, rgb: np.ndarray, baked) -> None:
    """The (H, W, 3) lightmap as a KTX 2.0 RGBA16F file, atomically; one line when half floats cannot hold it."""
    import numpy as np

    from .. import __version__
    from ..io.atomic import atomic_path
    from ..kinds.texture.ktx2 import ktx2_rgba16f

    rgba = np.concatenate([rgb, np.ones(rgb.shape[:2] + (1,), np.float32)], axis=2)
    try:
        data = ktx2_rgba16f(rgba, f"prtkit {__version__}")
    except ValueError as exc:
        raise PrtkitError(f"{out}: the lightmap of {baked} does not fit RGBA16F: {exc}; write .exr instead") from None
    with atomic_path(out) as tmp:
        tmp.write_bytes(data)


def run_texture(args, bake) -> int:
    """``prtkit relight`` of a texture bake (the registry said so): radiance per texel or a lightmap."""
    from ..io.atomic import check_output
    from ._args import light_files

    check_output(Path(args.output), [args.baked, *light_files(args.light)])
    if getattr(args, "weighting", None) is not None:
        raise PrtkitError(f"--weighting does not apply to a texture bake ({args.baked})")
    return relight_texture(args, bake)
