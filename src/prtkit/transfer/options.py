"""Bake options and the raw result of a transfer pass (arrays only; :class:`prtkit.kinds.sh.Bake` is the bake).

:class:`BakeOptions` are the flags every baker shares (the CLI's flags of the same
names); :class:`TransferResult` is what a baker returns: the transfer of the
requested mode, every set computed on the way, and statistics.  It holds no
mesh and no file metadata: :func:`prtkit.kinds.sh.bake_mesh` turns it into a Bake.

Every default, range and choice of the transfer stage's options is held here, once (the glossy
order, the lobe, the wavelet cube and bits, the separable BRDF's terms), with no numerical import:
the command line's parsers read them and build ``prtkit --help`` without numpy (issue 30).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..errors import ParameterError
from ..limits import check_limit

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True)
class Range:
    """An integer option's default and inclusive bounds, held once by the stage that uses the option
    (docs/architecture.md, rule 3): library checks, argparse defaults and help texts all read it.

    Examples
    --------
    >>> from prtkit.transfer.options import ORDER
    >>> ORDER.default, ORDER.check(6)
    (4, 6)
    >>> ORDER.check(11)
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: order: must be 1..10, got 11
    """

    parameter: str
    default: int
    lo: int
    hi: int

    def check(self, value: object) -> int:
        """``value`` as an int; ParameterError ``"<parameter>: must be lo..hi, got X"`` otherwise.

        >>> ORDER.check(3)
        3
        >>> ORDER.check(11)
        Traceback (most recent call last):
        prtkit.errors.ParameterError: order: must be 1..10, got 11
        """
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not self.lo <= int(value) <= self.hi:
            raise ParameterError(self.parameter, f"must be {self.lo}..{self.hi}, got {value!r}")
        return int(value)


MODES = ("unshadowed", "shadowed", "interreflected", "subsurface")
#: The SH order of a (diffuse) bake: bands 0..order-1, order**2 coefficients per channel.
ORDER = Range("order", default=4, lo=1, hi=10)
MAX_BAKE_ORDER = ORDER.hi
#: Transfer channels a bake may have: grey or RGB.
CHANNELS = (1, 3)
#: Largest --seed (32 bits, what scikit-learn's k-means accepts downstream).
MAX_SEED = 2**32 - 1
#: The BakeOptions fields that change a bake's result (``threads`` and ``quiet`` do not): what a cache
#: or a checkpoint of a bake must key on (:func:`result_fields`).
RESULT_FIELDS = ("mode", "order", "rays", "bounces", "channels", "seed", "max_distance", "device")
#: The SH order of a glossy bake: its default and range (order**4 floats per vertex per channel: 625 at
#: order 5, 10,000 = 40 KB at order 10; the bake checks its memory first, docs/glossy.md).
GLOSSY_ORDER = Range("order", default=5, lo=3, hi=10)
#: The lobe of a glossy material when none is given (``GlossyMaterial.parse``, ``prtkit bake --lobe``).
DEFAULT_LOBE = "phong:16"
#: Cube face size N of a wavelet bake (and of the wavelet light it is relit by) when none is given.
DEFAULT_CUBE_SIZE = 16
#: Quantisation bits per coefficient of a wavelet bake when none are given (one of ``wavelet.BITS``).
DEFAULT_BITS = 8
#: BRDF terms K of a glossy wavelet bake when none are given (``prtkit bake --brdf-terms``).
DEFAULT_BRDF_TERMS = 8
MAX_BRDF_TERMS = 64
#: Paraboloid map size M (per side) of the factorisation when none is given (``--brdf-resolution``).
DEFAULT_RESOLUTION = 32
MAX_RESOLUTION = 64


@dataclass
class BakeOptions:
    """Options of the bakers (``bake_diffuse``, ``bake_glossy``, ``bake_subsurface``); the CLI's flags.

    Examples
    --------
    >>> from prtkit.transfer.options import BakeOptions
    >>> BakeOptions(order=3, rays=64).check().mode
    'shadowed'
    >>> BakeOptions(mode="glossy").check()
    Traceback (most recent call last):
    ...
    ValueError: mode: unknown mode 'glossy' (expected one of unshadowed, shadowed, interreflected, subsurface)
    """

    mode: str = "shadowed"
    order: int = ORDER.default
    rays: int = 256
    bounces: int = 1
    channels: int = 1
    seed: int = 0
    threads: int | None = None
    max_distance: float | None = None
    quiet: bool = True
    #: The ray tracer: "cpu" (Embree), "cuda" / "cuda:N" (NVIDIA Warp on a GPU), "warp-cpu" (Warp, tests).
    device: str = "cpu"

    def check(self) -> BakeOptions:
        """``self`` if every option is valid; else a ValueError (ParameterError for the order) naming it.

        Examples
        --------
        >>> BakeOptions(order=3).check().order
        3
        >>> BakeOptions(mode="sideways").check()
        Traceback (most recent call last):
        ValueError: mode: unknown mode 'sideways' (expected one of unshadowed, shadowed, interreflected, subsurface)
        """
        from ..geometry.warp_raycast import check_device  # numpy: loaded by a bake, not by the parsers

        if self.mode not in MODES:
            raise ValueError(f"mode: unknown mode {self.mode!r} (expected one of {', '.join(MODES)})")
        ORDER.check(self.order)
        if not isinstance(self.rays, numbers.Integral) or self.rays < 1:
            raise ValueError(f"rays: must be a positive integer, got {self.rays!r}")
        check_limit("rays", int(self.rays), f"rays: {self.rays}")
        # The bakers seed numpy with [seed, ...] and compress's k-means takes 32-bit seeds.
        if not isinstance(self.seed, numbers.Integral) or not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed: must be an integer 0..{MAX_SEED}, got {self.seed!r}")
        if not isinstance(self.bounces, numbers.Integral) or self.bounces < 0:
            raise ValueError(f"bounces: must be an integer >= 0, got {self.bounces!r}")
        if self.channels not in CHANNELS:
            raise ValueError(f"channels: must be 1 or 3, got {self.channels!r}")
        if self.threads is not None and self.threads < 1:
            raise ValueError(f"threads: must be >= 1, got {self.threads!r}")
        if self.max_distance is not None and not (self.max_distance > 0):
            raise ValueError(f"max_distance: must be > 0, got {self.max_distance!r}")
        check_device(self.device)
        return self


def result_fields(options: BakeOptions) -> dict:
    """The :data:`RESULT_FIELDS` of ``options`` by name: two options with equal fields bake the same inputs
    into the same result (a cache key's options part, a checkpoint's fingerprint).

    Examples
    --------
    Threads and verbosity do not change a bake, so they are not part of the key.

    >>> from prtkit.transfer.options import BakeOptions, result_fields
    >>> result_fields(BakeOptions(threads=1)) == result_fields(BakeOptions(threads=8, quiet=False))
    True
    >>> result_fields(BakeOptions())["order"]
    4
    """
    return {name: getattr(options, name) for name in RESULT_FIELDS}


@dataclass
class TransferResult:
    """transfer: (V, C, order**2) float32 for the requested mode; ``sets`` holds every
    set computed on the way (unshadowed, shadowed, interreflected) by name.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.transfer.options import BakeOptions, TransferResult
    >>> t = np.zeros((2, 1, 16), np.float32)
    >>> r = TransferResult(t, {"shadowed": t}, BakeOptions())
    >>> r.transfer.shape, list(r.sets), r.stats
    ((2, 1, 16), ['shadowed'], {})
    """

    transfer: np.ndarray
    sets: dict
    options: BakeOptions
    stats: dict = field(default_factory=dict)
