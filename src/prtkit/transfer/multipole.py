"""The diffusion profiles of a translucent material: the dipole and the multipole.

* Semi-infinite medium: the dipole of Jensen, Marschner, Levoy & Hanrahan 2001
  ("A Practical Model for Subsurface Light Transport"), R_d(r) (their eq. 5),
  its disk integral F(rho) in closed form and its total (eq. 6); see
  :mod:`prtkit.transfer.subsurface`.
* Slab of thickness d: the multipole of Donner & Jensen 2005 ("Light Diffusion
  in Multi-Layered Translucent Materials", section 3, the reflectance and
  transmittance profiles of a thin slab).  The dipole is mirrored about both
  extrapolated boundaries z = -z_b and z = d + z_b (z_b = 2 A D, D = 1/(3 s_t')),
  giving 2N + 1 dipole pairs, i = -N..N:

      z_r,i = 2 i (d + 2 z_b) + l,      z_v,i = 2 i (d + 2 z_b) - l - 2 z_b

      R(r) = alpha'/(4 pi) sum_i [ z_r,i (1 + s_tr d_r,i) e^{-s_tr d_r,i} / d_r,i^3
                                 - z_v,i (1 + s_tr d_v,i) e^{-s_tr d_v,i} / d_v,i^3 ],  d_x,i = sqrt(r^2 + z_x,i^2)
      T(r) = the same with z replaced by d - z (distances to the far face).

  N = 0 is exactly Jensen's dipole (z_v = -z_v,0).  Each term's disk integral
  is alpha'/2 [sign(z) e^{-s_tr |z|} - z e^{-s_tr d(rho)} / d(rho)] (substitute
  d = sqrt(r^2 + z^2)), so the profiles integrate in closed form like F.

  The image series converges slowly when absorption is weak (each pair carries
  about alpha'/2 of flux of alternating sign), but its totals are geometric
  series, summed here in closed form for N = infinity (q = e^{-2 s_tr (d + 2 z_b)},
  Q = q / (1 - q) = 1 / expm1(2 s_tr (d + 2 z_b))):

      R_tot = alpha'/2 [ e^{-s_tr l} + e^{-s_tr (l + 2 z_b)} - 2 Q (sinh(s_tr l) + sinh(s_tr (l + 2 z_b))) ]
      T_tot = alpha'/2 [ e^{-s_tr a} - e^{-s_tr b} + 2 Q (sinh(s_tr b) - sinh(s_tr a)) ],  a = d - l, b = d + l + 2 z_b

  (with no absorption R_tot = alpha' (d + z_b - l)/(d + 2 z_b), T_tot = alpha' (l + z_b)/(d + 2 z_b):
  R_tot + T_tot = alpha', the energy bound).  The baked profiles are the
  series truncated at N = ``SLAB_IMAGES`` for their shape, rescaled so that
  their plane integrals are these exact totals; so energy is exact whatever N.
  Slabs thinner than two mean free paths put the source at mid-depth
  (l = min(1/s_t', d/2)): a source beyond the far face is outside the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

#: Image pairs on each side of the real dipole in the truncated multipole (the shape; energy is exact).
SLAB_IMAGES = 10

#: Jensen et al. 2001, Figure 5: measured reduced scattering s_s' and absorption s_a in 1/mm (R, G, B),
#: all with relative index of refraction 1.3.
PRESETS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "apple": ((2.29, 2.39, 1.97), (0.0030, 0.0034, 0.046)),
    "chicken1": ((0.15, 0.21, 0.38), (0.015, 0.077, 0.19)),
    "chicken2": ((0.19, 0.25, 0.32), (0.018, 0.088, 0.20)),
    "cream": ((7.38, 5.47, 3.15), (0.0002, 0.0028, 0.0163)),
    "ketchup": ((0.18, 0.07, 0.03), (0.061, 0.97, 1.45)),
    "marble": ((2.19, 2.62, 3.00), (0.0021, 0.0041, 0.0071)),
    "potato": ((0.68, 0.70, 0.55), (0.0024, 0.0090, 0.12)),
    "skimmilk": ((0.70, 1.22, 1.90), (0.0014, 0.0025, 0.0142)),
    "skin1": ((0.74, 0.88, 1.01), (0.032, 0.17, 0.48)),
    "skin2": ((1.09, 1.59, 1.79), (0.013, 0.070, 0.145)),
    "wholemilk": ((2.55, 3.21, 3.77), (0.0011, 0.0024, 0.014)),
}
PRESET_ETA = 1.3


@dataclass(frozen=True)
class Dipole:
    """Dipole parameters per colour channel.  sigma_a, sigma_s_prime in 1/mm (3,), eta > 1.

    Examples
    --------
    The reduced albedo is sigma_s' / (sigma_s' + sigma_a); the real source sits one
    mean free path 1 / sigma_t' deep.

    >>> import numpy as np
    >>> from prtkit.transfer.multipole import Dipole
    >>> d = Dipole.make([0.1, 0.1, 0.1], [0.9, 1.9, 3.9], eta=1.3)
    >>> np.round(d.alpha_prime, 4).tolist(), np.round(d.zr, 4).tolist()
    ([0.9, 0.95, 0.975], [1.0, 0.5, 0.25])
    >>> Dipole.preset("marble").eta
    1.3
    """

    sigma_a: np.ndarray
    sigma_s_prime: np.ndarray
    eta: float = PRESET_ETA

    @staticmethod
    def make(sigma_a, sigma_s_prime, eta: float = PRESET_ETA) -> Dipole:
        """A Dipole of absorption ``sigma_a`` and reduced scattering ``sigma_s_prime`` (1/mm, one value or (3,)).

        Each is broadcast to R, G, B; ParameterError naming the one out of range (eta must be > 1).

        >>> Dipole.make(0.1, [0.9, 1.9, 3.9]).sigma_a.tolist()
        [0.1, 0.1, 0.1]
        >>> Dipole.make(-1, 1)
        Traceback (most recent call last):
        ...
        prtkit.errors.ParameterError: sigma_a: absorption must be finite and >= 0 (1/mm), got -1
        """
        sa = np.broadcast_to(np.asarray(sigma_a, dtype=float), (3,)).copy()
        ss = np.broadcast_to(np.asarray(sigma_s_prime, dtype=float), (3,)).copy()
        if not np.all(np.isfinite(sa)) or np.any(sa < 0):
            raise ParameterError("sigma_a", f"absorption must be finite and >= 0 (1/mm), got {sigma_a!r}")
        if not np.all(np.isfinite(ss)) or np.any(ss <= 0):
            raise ParameterError(
                "sigma_s_prime", f"reduced scattering must be finite and > 0 (1/mm), got {sigma_s_prime!r}"
            )
        if not np.isfinite(eta) or eta <= 1.0:
            raise ParameterError(
                "eta",
                f"the relative index of refraction must be > 1 (the F_dr fit of Jensen 2001 "
                f"holds for eta > 1), got {eta!r}",
            )
        return Dipole(sa, ss, float(eta))

    @staticmethod
    def preset(name: str) -> Dipole:
        """One of the measured materials of Jensen et al. 2001 (:data:`PRESETS`, any case), eta 1.3.

        >>> d = Dipole.preset("Marble")
        >>> d.sigma_s_prime.tolist(), d.sigma_a.tolist(), d.eta
        ([2.19, 2.62, 3.0], [0.0021, 0.0041, 0.0071], 1.3)
        """
        key = name.lower()
        if key not in PRESETS:
            raise ParameterError("preset", f"unknown {name!r} (known: {', '.join(PRESETS)})")
        ss, sa = PRESETS[key]
        return Dipole.make(sa, ss, PRESET_ETA)

    # derived quantities, (3,)
    @property
    def sigma_t_prime(self):
        """The reduced extinction sigma_t' = sigma_a + sigma_s' (3,) in 1/mm.

        >>> Dipole.make(0.1, [0.9, 1.9, 3.9]).sigma_t_prime.tolist()
        [1.0, 2.0, 4.0]
        """
        return self.sigma_a + self.sigma_s_prime

    @property
    def alpha_prime(self):
        """The reduced albedo alpha' = sigma_s' / sigma_t' (3,).

        >>> Dipole.make(0.0, 2.0).alpha_prime.tolist()  # no absorption: every scattering event survives
        [1.0, 1.0, 1.0]
        """
        return self.sigma_s_prime / self.sigma_t_prime

    @property
    def sigma_tr(self):
        """The effective transport coefficient sigma_tr = sqrt(3 sigma_a sigma_t') (3,) in 1/mm.

        >>> np.round(Dipole.make(1 / 3, 2 / 3).sigma_tr, 12).tolist()  # sqrt(3 (1/3) 1)
        [1.0, 1.0, 1.0]
        """
        return np.sqrt(3.0 * self.sigma_a * self.sigma_t_prime)

    @property
    def fdr(self) -> float:
        """The diffuse Fresnel reflectance F_dr of the boundary for index eta (Jensen 2001's fit).

        >>> e = 1.3
        >>> Dipole.make(0.1, 1.0, eta=e).fdr == -1.440 / e**2 + 0.710 / e + 0.668 + 0.0636 * e
        True
        """
        e = self.eta
        return -1.440 / e**2 + 0.710 / e + 0.668 + 0.0636 * e

    @property
    def zr(self):
        """Depth of the real source, one mean free path z_r = 1 / sigma_t' (3,) in mm.

        >>> Dipole.make(0.5, [0.5, 1.5, 3.5]).zr.tolist()
        [1.0, 0.5, 0.25]
        """
        return 1.0 / self.sigma_t_prime

    @property
    def zv(self):
        """Height of the virtual source above the surface, z_v = z_r (1 + 4 A / 3), A = (1 + F_dr) / (1 - F_dr).

        >>> d = Dipole.preset("marble")
        >>> a = (1 + d.fdr) / (1 - d.fdr)
        >>> bool(np.allclose(d.zv, d.zr * (1 + 4 * a / 3)))
        True
        """
        a = (1 + self.fdr) / (1 - self.fdr)
        return self.zr * (1.0 + 4.0 * a / 3.0)

    def rd(self, r) -> np.ndarray:
        """R_d(r) (..., 3) in 1/mm^2 for distances r (...) in mm (Jensen 2001 eq. 5).

        Its integral over a disk, by the trapezoid rule, is :meth:`disk_integral`'s closed form:

        >>> d, r = Dipole.preset("marble"), np.linspace(0.0, 20.0, 4001)
        >>> quad = np.trapezoid(d.rd(r) * 2 * np.pi * r[:, None], r, axis=0)
        >>> bool(np.allclose(quad, d.disk_integral(20.0), rtol=1e-4))
        True
        """
        r2 = np.asarray(r, dtype=float)[..., None] ** 2
        st, zr, zv = self.sigma_tr, self.zr, self.zv
        dr = np.sqrt(r2 + zr * zr)
        dv = np.sqrt(r2 + zv * zv)
        return (
            self.alpha_prime
            / (4 * math.pi)
            * (zr * (st * dr + 1) * np.exp(-st * dr) / dr**3 + zv * (st * dv + 1) * np.exp(-st * dv) / dv**3)
        )

    def disk_integral(self, rho) -> np.ndarray:
        """F(rho) = integral_0^rho R_d(r) 2 pi r dr (..., 3), closed form (see the module docstring).

        Zero at rho = 0; over the whole plane it is the total diffuse reflectance:

        >>> d = Dipole.preset("marble")
        >>> bool(np.allclose(d.disk_integral(0.0), 0)), bool(np.allclose(d.disk_integral(1e6), d.total_reflectance()))
        (True, True)
        """
        r2 = np.asarray(rho, dtype=float)[..., None] ** 2
        st, zr, zv = self.sigma_tr, self.zr, self.zv
        dr = np.sqrt(r2 + zr * zr)
        dv = np.sqrt(r2 + zv * zv)
        return (
            self.alpha_prime
            / 2
            * (np.exp(-st * zr) - zr * np.exp(-st * dr) / dr + np.exp(-st * zv) - zv * np.exp(-st * dv) / dv)
        )

    def total_reflectance(self) -> np.ndarray:
        """R_d integrated over the plane (3,): Jensen 2001 eq. 6, the diffuse albedo of a flat slab.

        Without absorption all the light comes back out; marble keeps 13 to 20 percent of it:

        >>> Dipole.make(0.0, 1.0).total_reflectance().tolist()
        [1.0, 1.0, 1.0]
        >>> np.round(Dipole.preset("marble").total_reflectance(), 3).tolist()
        [0.867, 0.834, 0.801]
        """
        a = self.alpha_prime
        s = np.sqrt(3 * (1 - a))
        big_a = (1 + self.fdr) / (1 - self.fdr)
        return a / 2 * (1 + np.exp(-4.0 / 3.0 * big_a * s)) * np.exp(-s)

    def cutoff_radius(self, tolerance: float = 1e-3) -> float:
        """Smallest r (mm) with 1 - F(r)/F(inf) <= tolerance in every channel (bisection on the closed form).

        >>> d = Dipole.preset("marble")
        >>> r = d.cutoff_radius(1e-3)
        >>> bool(np.all(1 - d.disk_integral(r) / d.total_reflectance() <= 1e-3)), round(r, 1)
        (True, 32.2)
        """
        total = self.total_reflectance()
        lo, hi = 0.0, 1.0
        while np.any(1 - self.disk_integral(hi) / total > tolerance):
            hi *= 2
            if hi > 1e9:
                break
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if np.any(1 - self.disk_integral(mid) / total > tolerance):
                lo = mid
            else:
                hi = mid
        return hi

    # -- the multipole (Donner & Jensen 2005) for a slab of thickness d (mm) ------------------------

    @property
    def zb(self):
        """Extrapolation distance z_b = 2 A D (3,), D = 1/(3 s_t') (Donner & Jensen 2005).

        >>> d = Dipole.preset("marble")
        >>> bool(np.allclose(d.zb, 2 * (1 + d.fdr) / (1 - d.fdr) / (3 * d.sigma_t_prime)))
        True
        """
        a = (1 + self.fdr) / (1 - self.fdr)
        return 2.0 * a / (3.0 * self.sigma_t_prime)

    def _slab(self, d):
        """(d (P, 1), source depth l (P, 3), period d + 2 z_b (P, 3)) for thicknesses d (P,) mm."""
        dd = np.asarray(d, dtype=float).reshape(-1, 1)
        return dd, np.minimum(self.zr, dd / 2), dd + 2 * self.zb

    def _terms(self, r, d, kind: str, n_images: int):
        """Per-term (signed weight z, distance of the term's source) for profile ``kind`` 'R' or 'T'."""
        dd, l, period = self._slab(d)
        for i in range(-n_images, n_images + 1):
            for z, sign in ((2 * i * period + l, 1.0), (2 * i * period - l - 2 * self.zb, -1.0)):
                h = z if kind == "R" else dd - z
                yield sign, h

    def slab_totals(self, d) -> tuple[np.ndarray, np.ndarray]:
        """Exact (N = infinity) total reflectance and transmittance (P, 3) of slabs d (P,) mm (module docstring).

        A very thick slab reflects as the half-space and transmits nothing; a thin one lets light through:

        >>> d = Dipole.preset("marble")
        >>> r, t = d.slab_totals(np.array([1e3, 5.0]))
        >>> bool(np.allclose(r[0], d.total_reflectance())), bool(np.allclose(t[0], 0)), bool(np.all(t[1] > 0.1))
        (True, True, True)
        """
        dd, l, period = self._slab(d)
        st = np.maximum(self.sigma_tr, 1e-150)
        inf = ~np.isfinite(dd)
        dd_f = np.where(inf, 1.0, dd)
        period = np.where(inf, 1.0, period)
        y = 2 * st * period

        def q_sinh(x):
            # Q sinh(x) = sinh(x) / expm1(y), without overflow for large y (x < y here).
            with np.errstate(over="ignore", invalid="ignore"):
                small = np.sinh(np.minimum(x, 700)) / np.expm1(np.minimum(y, 700))
                big = (np.exp(x - y) - np.exp(-x - y)) / (-2 * np.expm1(-y))
                sinh_ratio = np.where(y < 1, small, big)
            return np.where(inf, 0.0, sinh_ratio)

        zb = self.zb
        r_tot = np.exp(-st * l) + np.exp(-st * (l + 2 * zb)) - 2 * (q_sinh(st * l) + q_sinh(st * (l + 2 * zb)))
        a, b = dd_f - l, dd_f + l + 2 * zb
        t_tot = np.exp(-st * a) - np.exp(-st * b) + 2 * (q_sinh(st * b) - q_sinh(st * a))
        t_tot = np.where(inf, 0.0, t_tot)
        return self.alpha_prime / 2 * r_tot, self.alpha_prime / 2 * t_tot

    def _truncated_total(self, d, kind: str, n_images: int) -> np.ndarray:
        st = self.sigma_tr
        out = 0.0
        for sign, h in self._terms(0.0, d, kind, n_images):
            out = out + sign * np.sign(h) * np.exp(-st * np.abs(h))
        return self.alpha_prime / 2 * out

    def _scale(self, d, kind: str, n_images: int) -> np.ndarray:
        exact = self.slab_totals(d)[0 if kind == "R" else 1]
        trunc = self._truncated_total(d, kind, n_images)
        return np.where(np.abs(trunc) > 1e-12, exact / np.where(np.abs(trunc) > 1e-12, trunc, 1.0), 0.0)

    def slab_profile(self, r, d, kind: str, n_images: int = SLAB_IMAGES) -> np.ndarray:
        """Multipole R(r) (kind 'R', same face) or T(r) (kind 'T', lateral distance r to the far face)
        (P, 3) in 1/mm^2 for r (P,) mm and slab thicknesses d (P,) mm, rescaled to the exact totals.

        Its disk integral, by the trapezoid rule, is :meth:`slab_disk_integral`'s closed form:

        >>> d, r = Dipole.preset("marble"), np.linspace(0.0, 20.0, 4001)
        >>> p = d.slab_profile(r, np.full(r.size, 2.0), "T")
        >>> quad = np.trapezoid(p * 2 * np.pi * r[:, None], r, axis=0)
        >>> bool(np.allclose(quad, d.slab_disk_integral([20.0], [2.0], "T"), rtol=1e-5))
        True
        """
        r2 = np.asarray(r, dtype=float).reshape(-1, 1) ** 2
        st = self.sigma_tr
        out = 0.0
        for sign, h in self._terms(r, d, kind, n_images):
            dist = np.sqrt(r2 + h * h)
            out = out + sign * h * (st * dist + 1) * np.exp(-st * dist) / dist**3
        return self.alpha_prime / (4 * math.pi) * out * self._scale(d, kind, n_images)

    def slab_disk_integral(self, rho, d, kind: str, n_images: int = SLAB_IMAGES) -> np.ndarray:
        """integral_0^rho profile(r) 2 pi r dr (P, 3) in closed form (module docstring), rescaled like the profile.

        Over the whole plane it gives the slab's exact totals:

        >>> d = Dipole.preset("marble")
        >>> r, t = d.slab_totals([5.0])
        >>> whole = [d.slab_disk_integral([1e6], [5.0], kind) for kind in ("R", "T")]
        >>> bool(np.allclose(whole[0], r)), bool(np.allclose(whole[1], t))
        (True, True)
        """
        r2 = np.asarray(rho, dtype=float).reshape(-1, 1) ** 2
        st = self.sigma_tr
        out = 0.0
        for sign, h in self._terms(rho, d, kind, n_images):
            dist = np.sqrt(r2 + h * h)
            out = out + sign * (np.sign(h) * np.exp(-st * np.abs(h)) - h * np.exp(-st * dist) / dist)
        return self.alpha_prime / 2 * out * self._scale(d, kind, n_images)

    def thin_limit(self, tolerance: float = 1e-3) -> float:
        """Thickness (mm) beyond which a slab is semi-infinite to within ``tolerance`` of R_d's energy:
        |R_tot(d) - F(inf)| and T_tot(d) both below tolerance * F(inf) in every channel (bisection).

        >>> d = Dipole.preset("marble")
        >>> r, t = d.slab_totals([d.thin_limit(1e-3)])
        >>> total = d.total_reflectance()
        >>> bool(np.all(np.abs(r[0] - total) <= 1e-3 * total + 1e-12)), bool(np.all(t[0] <= 1e-3 * total + 1e-12))
        (True, True)
        """
        total = self.total_reflectance()

        def thin(d: float) -> bool:
            r, t = self.slab_totals(np.array([d]))
            return bool(np.any(np.abs(r[0] - total) > tolerance * total) or np.any(t[0] > tolerance * total))

        lo, hi = 0.0, float(self.zr.max())
        while thin(hi):
            hi *= 2
            if hi > 1e9:
                return math.inf
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if thin(mid) else (lo, mid)
        return hi
