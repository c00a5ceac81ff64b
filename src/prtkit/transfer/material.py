"""The glossy material of a glossy bake: a diffuse colour plus a Phong or Blinn-Phong lobe.

Stored in a bake's ``meta["material"]`` (docs/glossy.md); its Funk-Hecke factors
are what the relighting shades with (prtkit.relight.glossy).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .. import sh
from ..errors import ParameterError
from .options import DEFAULT_LOBE

LOBES = ("phong", "blinn")
MAX_EXPONENT = 1e6


def _colour(value, name: str) -> tuple:
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.size == 1:
        a = np.repeat(a, 3)
    if a.size != 3 or not np.all(np.isfinite(a)) or np.any(a < 0) or np.any(a > 1):
        raise ValueError(f"{name}: expected 1 or 3 values in 0..1, got {value!r}")
    return tuple(float(x) for x in a)


def parse_lobe(text: str) -> tuple[str, float]:
    """``"phong:EXPONENT"`` or ``"blinn:EXPONENT"`` -> (kind, exponent); else a ParameterError (``lobe``).

    Examples
    --------
    >>> from prtkit.transfer.material import parse_lobe
    >>> parse_lobe("phong:16"), parse_lobe(" Blinn : 64 ")
    (('phong', 16.0), ('blinn', 64.0))
    """
    m = re.fullmatch(r"\s*([A-Za-z]+)\s*:\s*([^\s]+)\s*", text or "")
    kind, exp = (m.group(1).lower(), m.group(2)) if m else (None, None)
    try:
        e = float(exp) if exp is not None else float("nan")
    except ValueError:
        e = float("nan")
    if kind not in LOBES or not (0.0 <= e <= MAX_EXPONENT):
        raise ParameterError(
            "lobe", f"expected phong:EXPONENT or blinn:EXPONENT with EXPONENT in 0..{MAX_EXPONENT:g}, got {text!r}"
        )
    return kind, e


@dataclass(frozen=True)
class GlossyMaterial:
    """Diffuse + glossy material of a glossy bake (stored in the bake's ``meta["material"]``).

    lobe "phong": the normalised lobe (e + 1)/(2 pi) max(R.w, 0)^e about the
    reflected view direction R, integrating to 1 over the sphere.
    lobe "blinn": Blinn-Phong (n.h)^e, approximated by the Phong lobe of
    exponent e/4 about R (the half-angle relation; rotationally symmetric, so
    it convolves band by band).  ``diffuse`` D and ``specular`` S are linear
    RGB in 0..1 (D + S <= 1 conserves energy).

    Examples
    --------
    The lobe integrates to one (a_0 = 1); Blinn-Phong 64 is the Phong lobe of exponent 16.

    >>> from prtkit.transfer.material import GlossyMaterial
    >>> m = GlossyMaterial.parse("blinn:64", specular=0.3, diffuse=0.6)
    >>> m.phong_exponent, round(float(m.lobe_factors(3)[0]), 10), m.specular
    (16.0, 1.0, (0.3, 0.3, 0.3))
    >>> GlossyMaterial.from_meta(m.to_meta()) == m
    True
    """

    lobe: str = "phong"
    exponent: float = 16.0
    diffuse: tuple = (0.5, 0.5, 0.5)
    specular: tuple = (0.5, 0.5, 0.5)

    def __post_init__(self):
        if self.lobe not in LOBES:
            raise ValueError(f"lobe: expected one of {', '.join(LOBES)}, got {self.lobe!r}")
        if not (0.0 <= float(self.exponent) <= MAX_EXPONENT):
            raise ValueError(f"exponent: must be in 0..{MAX_EXPONENT:g}, got {self.exponent!r}")
        object.__setattr__(self, "exponent", float(self.exponent))
        object.__setattr__(self, "diffuse", _colour(self.diffuse, "diffuse"))
        object.__setattr__(self, "specular", _colour(self.specular, "specular"))

    @property
    def phong_exponent(self) -> float:
        """The exponent of the Phong lobe about R: ``exponent``, or a quarter of it for Blinn-Phong.

        Examples
        --------
        >>> GlossyMaterial("blinn", 64.0).phong_exponent, GlossyMaterial("phong", 64.0).phong_exponent
        (16.0, 64.0)
        """
        return self.exponent if self.lobe == "phong" else self.exponent / 4.0

    def lobe_factors(self, order: int) -> np.ndarray:
        """Funk-Hecke factors a_l (order,) of the normalised lobe (a_0 = 1): alpha_l G*_l of the seed.

        Exponent 0 is the uniform hemisphere 1 / (2 pi): a_l is the integral of P_l over 0..1 (1, 1/2, 0):

        >>> (GlossyMaterial("phong", 0.0).lobe_factors(3).round(12) + 0.0).tolist()
        [1.0, 0.5, 0.0]
        """
        e = self.phong_exponent
        if e <= 64:
            return sh.phong(order, e)
        # Sharp lobes: t^e is below 1e-17 for t < exp(-40/e), so integrate only there (sh.phong's exact rule
        # would need e/2 Gauss-Legendre nodes).
        return sh.funk_hecke(
            lambda t: (e + 1.0) / (2.0 * math.pi) * t**e, order, support=(math.exp(-40.0 / e), 1.0), n_points=256
        )

    @staticmethod
    def diffuse_factors(order: int) -> np.ndarray:
        """A_l / pi (order,): the clamped cosine with the Lambertian 1/pi.

        >>> (GlossyMaterial.diffuse_factors(3) * 12).round(12).tolist()  # A_l / pi = 1, 2/3, 1/4
        [12.0, 8.0, 3.0]
        """
        return sh.clamped_cosine(order) / math.pi

    def grey(self) -> GlossyMaterial:
        """Rec. 709 luminance of both colours (what a 1-channel bake's bounces use).

        >>> g = GlossyMaterial(diffuse=(1.0, 0.0, 0.0), specular=(0.0, 1.0, 0.0)).grey()
        >>> g.diffuse, g.specular
        ((0.2126, 0.2126, 0.2126), (0.7152, 0.7152, 0.7152))
        """
        w = np.array([0.2126, 0.7152, 0.0722])
        return GlossyMaterial(
            self.lobe, self.exponent, (float(np.dot(w, self.diffuse)),) * 3, (float(np.dot(w, self.specular)),) * 3
        )

    def to_meta(self) -> dict:
        """The bake's ``meta["material"]`` block (JSON types); :meth:`from_meta` reads it back.

        Examples
        --------
        >>> meta = GlossyMaterial("blinn", 64.0).to_meta()
        >>> meta["type"], meta["phong_exponent"], meta["diffuse"]
        ('glossy', 16.0, [0.5, 0.5, 0.5])
        """
        return {
            "type": "glossy",
            "lobe": self.lobe,
            "exponent": self.exponent,
            "diffuse": list(self.diffuse),
            "specular": list(self.specular),
            "phong_exponent": self.phong_exponent,
        }

    @classmethod
    def from_meta(cls, meta) -> GlossyMaterial:
        """The material of a ``meta["material"]`` block (:meth:`to_meta`); ValueError for any other block.

        Examples
        --------
        >>> GlossyMaterial.from_meta({"type": "lambert"})
        Traceback (most recent call last):
        ValueError: material: expected a glossy material block, got {'type': 'lambert'}
        """
        if not isinstance(meta, dict) or meta.get("type") != "glossy":
            raise ValueError(f"material: expected a glossy material block, got {meta!r}")
        try:
            return cls(str(meta["lobe"]), float(meta["exponent"]), meta["diffuse"], meta["specular"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"material: incomplete glossy material ({exc})") from None

    @classmethod
    def parse(cls, lobe: str = DEFAULT_LOBE, specular=0.5, diffuse=0.5) -> GlossyMaterial:
        """The material of a lobe string (``phong:E`` or ``blinn:E``) and colours (a grey level or RGB; None: 0.5).

        Examples
        --------
        >>> m = GlossyMaterial.parse("phong:8", specular=(0.1, 0.2, 0.3), diffuse=None)
        >>> m.exponent, m.specular, m.diffuse
        (8.0, (0.1, 0.2, 0.3), (0.5, 0.5, 0.5))
        """
        kind, e = parse_lobe(lobe)
        d = _colour(diffuse if diffuse is not None else 0.5, "diffuse")
        s = _colour(specular if specular is not None else 0.5, "specular")
        return cls(kind, e, d, s)
