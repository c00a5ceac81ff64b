"""Fresnel transmittance and the single-scattering term of a translucent material.

Jensen, Marschner, Levoy & Hanrahan 2001 ("A Practical Model for Subsurface
Light Transport") write the BSSRDF as S = S_d + S^(1):

* the diffusion term S_d = (1/pi) F_t(eta, w_i) R_d(r) F_t(eta, w_o) (their
  eq. 4): the dipole's R_d (:mod:`prtkit.transfer.multipole`) times the Fresnel
  transmittance at entry and at exit.  F_t is the exact dielectric formula for
  unpolarised light (:func:`fresnel_transmittance`, cosine of the outside angle;
  by reciprocity a ray and its reverse are transmitted alike, so the same F_t
  serves at exit).  A diffuse (view-independent) transfer can carry only the
  exit factor's cosine-weighted hemispherical mean, 1 - F_dr,ext(eta)
  (:func:`diffuse_fresnel_reflectance`), the one that keeps the exitant flux.
  The entry factor is exact per ray (the shadowed pass weights each ray).
* the single-scattering term S^(1) (their section 2.3, L^(1)) for a flat
  semi-infinite medium with an isotropic phase function p = 1/(4 pi):  light
  refracted into cosine mu_i' decays as e^{-s_t z / mu_i'}, scatters once
  (albedo alpha = s_s / s_t) and leaves through cosine mu_o'; the depth
  integral is alpha p / (mu_i' + mu_o') (Hanrahan & Krueger 1993), so

      L_o = F_t(mu_i) F_t(mu_o) alpha p E_i / (eta^2 (mu_i' + mu_o'))

  (1/eta^2: radiance leaving the denser medium).  Its directional albedo (the
  fraction of light from cosine mu_i that leaves by single scattering, over the
  whole outgoing hemisphere) is, with mu' dmu' = mu dmu / eta^2,

      a_1(mu_i) = alpha/2 F_t(mu_i) integral_0^1 F_t(mu_o) mu_o / (eta^2 (mu_i' + mu_o')) dmu_o

  (for eta = 1: alpha/2 (1 - mu_i ln(1 + 1/mu_i))).  A diffuse transfer carries
  it as an albedo per incident ray, exiting uniformly (the view-averaged form).
  Its spatial spread (about one mean free path) is ignored: it acts at the
  vertex where the light arrives, and thin slabs get the semi-infinite value
  (an upper bound; single scattering through the slab is not modelled).

  Assumption: the presets give only the reduced coefficients (Jensen 2001
  Figure 5: s_s' = s_s (1 - g)), not g, so the phase function is isotropic with
  s_s = s_s' (g = 0), alpha = alpha'.
* Sharing the energy.  The dipole's total already counts every scattering
  order (R_d -> 1 as s_a -> 0), so adding S^(1) on top would count the first
  scattering twice.  The diffusion term is scaled by
  k_d = max(0, 1 - R_1 / ((1 - F_dr,ext)^2 R_d,tot)) per channel, R_1 the
  single-scattering total under constant light, so a semi-infinite slab under
  constant light returns max((1 - F_dr,ext)^2 R_d,tot, R_1) <= alpha' (1 - F_dr,ext):
  at most the albedo times the light that got in (see docs/subsurface.md).
"""

from __future__ import annotations

import numpy as np

#: Gauss-Legendre nodes for the hemispherical integrals in mu (the integrands are smooth for eta > 1).
QUADRATURE_NODES = 96


def _gauss(n: int = QUADRATURE_NODES) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1), 0.5 * w  # nodes and weights on (0, 1)


def refracted_cosine(eta: float, cos_i) -> np.ndarray:
    """Cosine inside the medium of a ray entering at outside cosine ``cos_i`` (Snell: sin_t = sin_i / eta).

    Examples
    --------
    Head-on rays go straight in; grazing ones refract to the critical angle, cos = sqrt(1 - 1/eta^2).

    >>> import numpy as np
    >>> from prtkit.transfer.fresnel import refracted_cosine
    >>> np.round(refracted_cosine(1.5, [1.0, 0.0]), 4).tolist()
    [1.0, 0.7454]
    """
    c = np.clip(np.asarray(cos_i, dtype=float), 0.0, 1.0)
    return np.sqrt(1.0 - (1.0 - c * c) / (eta * eta))


def fresnel_transmittance(eta: float, cos_i) -> np.ndarray:
    """F_t = 1 - (r_s^2 + r_p^2)/2 for unpolarised light entering a dielectric of relative index ``eta`` > 1
    at outside cosine ``cos_i`` (...); 0 at grazing incidence and for cos_i <= 0.

    Examples
    --------
    At normal incidence F_t = 1 - ((eta - 1) / (eta + 1))^2 = 0.96 for glass; nothing enters at grazing incidence.

    >>> import numpy as np
    >>> from prtkit.transfer.fresnel import fresnel_transmittance
    >>> np.round(fresnel_transmittance(1.5, [1.0, 0.0, -0.5]), 6).tolist()
    [0.96, 0.0, 0.0]
    """
    c = np.clip(np.asarray(cos_i, dtype=float), 0.0, 1.0)
    ct = refracted_cosine(eta, c)
    with np.errstate(invalid="ignore", divide="ignore"):
        rs = (c - eta * ct) / (c + eta * ct)
        rp = (eta * c - ct) / (eta * c + ct)
    return np.where(c > 0, 1.0 - 0.5 * (rs * rs + rp * rp), 0.0)


def diffuse_fresnel_reflectance(eta: float) -> float:
    """F_dr,ext = 2 integral_0^1 (1 - F_t(eta, mu)) mu dmu: light from outside, cosine-weighted over the hemisphere.

    1 - F_dr,ext is the hemispherical mean of the entry and exit factors.  It relates to the internal
    diffuse reflectance F_dr of the dipole's boundary (Jensen 2001's fit) by 1 - F_dr = (1 - F_dr,ext) / eta^2.

    Examples
    --------
    No interface (eta = 1) reflects nothing; glass reflects about 9.2 % of diffuse light.

    >>> from prtkit.transfer.fresnel import diffuse_fresnel_reflectance
    >>> round(diffuse_fresnel_reflectance(1.0), 6), round(diffuse_fresnel_reflectance(1.5), 3)
    (0.0, 0.092)
    """
    x, w = _gauss()
    return float(1.0 - 2.0 * np.sum(w * fresnel_transmittance(eta, x) * x))


def single_scatter_albedo(alpha, eta: float, cos_i) -> np.ndarray:
    """a_1(mu_i) (..., C): the fraction of light arriving at outside cosine ``cos_i`` (...) that leaves a
    semi-infinite medium of single-scattering albedo ``alpha`` (C,) after exactly one isotropic scattering,
    Fresnel transmittance at entry and exit included (module docstring).

    Examples
    --------
    Linear in the albedo, zero for a black medium and at grazing incidence.

    >>> import numpy as np
    >>> from prtkit.transfer.fresnel import single_scatter_albedo
    >>> a = single_scatter_albedo([0.0, 0.5, 1.0], 1.3, [1.0, 0.5, 0.0])
    >>> a.shape, bool(np.allclose(a[:, 0], 0)), bool(np.allclose(a[:, 2], 2 * a[:, 1])), bool(np.allclose(a[2], 0))
    ((3, 3), True, True, True)
    """
    a = np.atleast_1d(np.asarray(alpha, dtype=float))
    c = np.asarray(cos_i, dtype=float)
    x, w = _gauss()
    mi = refracted_cosine(eta, c)[..., None]
    g = np.sum(w * fresnel_transmittance(eta, x) * x / (eta * eta * (mi + refracted_cosine(eta, x))), axis=-1)
    return 0.5 * (fresnel_transmittance(eta, c) * g)[..., None] * a


def single_scatter_total(alpha, eta: float) -> np.ndarray:
    """R_1 (C,): the single-scattering share of a flat semi-infinite medium under constant light,
    2 integral_0^1 a_1(mu) mu dmu (outgoing flux over incident flux).

    Examples
    --------
    Part of the light only: below the albedo, and proportional to it.

    >>> import numpy as np
    >>> from prtkit.transfer.fresnel import single_scatter_total
    >>> r = single_scatter_total([0.4, 0.8], 1.3)
    >>> r.shape, bool(0 < r[0] < 0.4), bool(np.isclose(r[1], 2 * r[0]))
    ((2,), True, True)
    """
    x, w = _gauss()
    return 2.0 * np.sum((w * x)[:, None] * single_scatter_albedo(alpha, eta, x), axis=0)


def energy_split(dipole) -> dict[str, np.ndarray | float]:
    """The factors that combine the diffusion and single-scattering terms of ``dipole``'s material:
    exit (1 - F_dr,ext, the exit factor's hemispherical mean), diffusion_scale k_d (C,), single_total R_1 (C,),
    and total (C,): the result under constant light on a flat semi-infinite slab,
    k_d (1 - F_dr,ext)^2 R_d,tot + R_1.

    Examples
    --------
    The flat-slab total stays below the reduced albedo (some light is absorbed or reflected away).

    >>> import numpy as np
    >>> from prtkit.transfer.fresnel import energy_split
    >>> from prtkit.transfer.multipole import Dipole
    >>> d = Dipole.preset("skin1")
    >>> s = energy_split(d)
    >>> sorted(s), bool(np.all(s["total"] > 0)), bool(np.all(s["total"] < d.alpha_prime))
    (['diffusion_scale', 'exit', 'single_total', 'total'], True, True)
    """
    exit_mean = 1.0 - diffuse_fresnel_reflectance(dipole.eta)
    rd = exit_mean * exit_mean * dipole.total_reflectance()
    r1 = single_scatter_total(dipole.alpha_prime, dipole.eta)
    k = np.maximum(0.0, 1.0 - r1 / np.maximum(rd, 1e-300))
    return {"exit": exit_mean, "diffusion_scale": k, "single_total": r1, "total": k * rd + r1}
