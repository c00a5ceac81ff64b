"""Local lights in SH with their spatial gradients (Annen, Kautz, Durand, Seidel 2004).

"Spherical harmonic gradients for mid-range illumination" (EGSR 2004): the
incident radiance of a nearby light changes across an object, so one SH
vector at the object's centre is not enough.  Its first-order Taylor
expansion

    L(p)  ~  L(c) + (p - c) . grad L(c)           (Annen et al. eq. 5)

with the 3 x n^2 gradient evaluated once per object (per colour channel)
extrapolates it to every vertex p; the error falls as |p - c|^2 instead of
|p - c| without the gradient.

Both lights here are analytic, and so are their gradients:

* **point light** of intensity I (W/sr per channel) at q: a delta of
  irradiance I / d^2 from the direction w = (q - p) / d, so
  L_k(p) = I Y_k(w) / d^2.  An optional spot cone (KHR_lights_punctual:
  inner/outer half-angles, attenuation t^2 with t the smoothstep-free linear
  ramp between their cosines) multiplies I.
* **sphere light** of radius R and uniform radiance L_e centred at q: the cap
  of angular radius alpha = asin(R / d) around w, whose zonal coefficients
  are z_l = 2 pi N_l integral_{cos alpha}^1 P_l, so
  L_lm(p) = L_e sqrt(4 pi / (2l+1)) z_l Y_lm(w).

The gradient of Y_k(w(p)) is -(1/d) (I - w w^T) grad_S Y_k(w): the
tangential gradient grad_S Y_k is computed by differentiating the same
associated-Legendre recurrence that :func:`prtkit.sh.eval_basis` uses (exact,
no finite differences).  Positions are in one world frame (metres or any
unit); radiance coefficients are (order**2, 3) per point as everywhere in
prtkit (docs/conventions.md).
"""

from __future__ import annotations

import math

import numpy as np

from .. import sh


def basis_and_gradient(dirs, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Real SH Y (N, order**2) at unit ``dirs`` (N, 3) and their tangential gradients (N, 3, order**2).

    The gradient is the surface gradient on the unit sphere (orthogonal to
    the direction), in the glTF frame; Y matches :func:`prtkit.sh.eval_basis`.

    Examples
    --------
    Y matches :func:`prtkit.sh.eval_basis`; the gradient is tangent to the sphere.
    Y_2 = 0.488603 y has tangential gradient 0.488603 (0, 1, 0) at +X.

    >>> import numpy as np
    >>> from prtkit.lights import basis_and_gradient
    >>> from prtkit.sh import eval_basis
    >>> d = np.array([[1.0, 0.0, 0.0], [0.0, 0.6, 0.8]])
    >>> y, g = basis_and_gradient(d, 3)
    >>> y.shape, g.shape, bool(np.allclose(y, eval_basis(d, 3)))
    ((2, 9), (2, 3, 9), True)
    >>> bool(np.allclose(np.einsum("nc,nck->nk", d, g), 0)), np.round(g[0, :, 2], 6).tolist()
    (True, [0.0, 0.488603, 0.0])
    """
    d = np.asarray(dirs, dtype=float).reshape(-1, 3)
    n = d.shape[0]
    # Math frame with polar axis glTF +Y: (xm, ym, zm) = (z, x, y).
    xm, ym, zm = d[:, 2], d[:, 0], d[:, 1]
    y = np.empty((n, order * order))
    g = np.empty((n, 3, order * order))  # derivatives w.r.t. (xm, ym, zm) of the extension
    cm, sm = np.ones(n), np.zeros(n)
    cm_prev, sm_prev = np.zeros(n), np.zeros(n)
    qmm = math.sqrt(1.0 / (4.0 * math.pi))
    for m in range(order):
        if m > 0:
            qmm *= math.sqrt((2 * m + 1) / (2.0 * m))
            cm_prev, sm_prev = cm, sm
            cm, sm = xm * cm - ym * sm, xm * sm + ym * cm
        # d/dx (x + iy)^m = m (x + iy)^(m-1); d/dy = i m (x + iy)^(m-1).
        dc = (m * cm_prev, -m * sm_prev)  # (d cm/dxm, d cm/dym)
        ds = (m * sm_prev, m * cm_prev)
        q2 = q1 = np.full(n, qmm)
        dq2 = dq1 = np.zeros(n)
        for l in range(m, order):
            if l == m:
                q, dq = np.full(n, qmm), np.zeros(n)
            elif l == m + 1:
                q, dq = math.sqrt(2 * m + 3) * zm * qmm, np.full(n, math.sqrt(2 * m + 3) * qmm)
            else:
                a = math.sqrt((4.0 * l * l - 1.0) / (l * l - m * m))
                b = math.sqrt(((l - 1.0) ** 2 - m * m) / (4.0 * (l - 1.0) ** 2 - 1.0))
                q, dq = a * (zm * q1 - b * q2), a * (q1 + zm * dq1 - b * dq2)
            if l > m:
                q2, q1, dq2, dq1 = q1, q, dq1, dq
            base = l * (l + 1)
            if m == 0:
                y[:, base] = q
                g[:, 0, base], g[:, 1, base], g[:, 2, base] = 0.0, 0.0, dq
            else:
                r2 = math.sqrt(2.0)
                y[:, base + m] = r2 * q * cm
                y[:, base - m] = r2 * q * sm
                g[:, 0, base + m], g[:, 1, base + m], g[:, 2, base + m] = r2 * q * dc[0], r2 * q * dc[1], r2 * dq * cm
                g[:, 0, base - m], g[:, 1, base - m], g[:, 2, base - m] = r2 * q * ds[0], r2 * q * ds[1], r2 * dq * sm
    grad = np.stack([g[:, 1], g[:, 2], g[:, 0]], axis=1)  # back to glTF (x, y, z) = (ym, zm, xm)
    # Project out the radial part: only the tangential gradient belongs to the sphere.
    grad -= d[:, :, None] * np.einsum("nc,nck->nk", d, grad)[:, None, :]
    return y, grad


def _points(points) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
        raise ValueError(f"points: expected finite (V, 3) positions, got shape {p.shape}")
    return p


def _color(value, name: str) -> np.ndarray:
    c = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise ValueError(f"{name}: expected a finite colour >= 0, got {c.tolist()}")
    return c


def _geometry(position, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = _points(points)
    v = np.asarray(position, dtype=float)[None, :] - p
    d = np.linalg.norm(v, axis=1)
    if np.any(d <= 0):
        raise ValueError("points: a receiver point coincides with the light")
    w = v / d[:, None]
    # dw/dp = -(I - w w^T) / d: the tangential projector, scaled.
    proj = (np.eye(3)[None] - w[:, :, None] * w[:, None, :]) / d[:, None, None]
    return w, d, proj


def _spot_factor(w, proj, spot) -> tuple[np.ndarray, np.ndarray]:
    """KHR_lights_punctual spot attenuation t^2 (V,) and its gradient (V, 3) in p."""
    axis, inner, outer = spot
    s = np.asarray(axis, dtype=float)
    s = s / np.linalg.norm(s)
    ci, co = math.cos(inner), math.cos(outer)
    if not ci > co:
        raise ValueError("spot: the inner cone angle must be smaller than the outer one")
    cos_t = -(w @ s)  # the light shines along s, toward the point at -w
    t = (cos_t - co) / (ci - co)
    inside = (t > 0) & (t < 1)
    t = np.clip(t, 0.0, 1.0)
    dcos = np.einsum("vij,j->vi", proj, s)  # d(-w.s)/dp = s^T (I - w w^T) / d
    grad = np.where(inside[:, None], 2.0 * t[:, None] * dcos / (ci - co), 0.0)
    return t * t, grad


def point_light(position, intensity, points, order: int, spot=None) -> tuple[np.ndarray, np.ndarray]:
    """SH of a point light at ``points`` and its gradient.

    position : (3,); intensity : colour (3,) in W/sr (or candela-like units);
    points : (V, 3); spot : None or (axis (3,), inner, outer) half-angles in
    radians.  Returns L (V, order**2, 3) and dL/dp (V, 3, order**2, 3).

    Examples
    --------
    A light of intensity 1 at distance 2 gives L_k = Y_k(w) / 4, and the
    gradient matches a finite difference.

    >>> import numpy as np
    >>> from prtkit.lights import point_light
    >>> from prtkit.sh import eval_basis
    >>> p = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    >>> L, dL = point_light([0.0, 2.0, 0.0], 1.0, p, 2)
    >>> L.shape, dL.shape, bool(np.allclose(L[0, :, 0], eval_basis([0.0, 1.0, 0.0], 2) / 4))
    ((2, 4, 3), (2, 3, 4, 3), True)
    >>> h = 1e-6
    >>> Lh, _ = point_light([0.0, 2.0, 0.0], 1.0, p + [h, 0.0, 0.0], 2)
    >>> bool(np.allclose((Lh - L)[..., 0] / h, dL[:, 0, :, 0], atol=1e-5))
    True
    """
    order = sh.check_order(order, "order", sh.MAX_ORDER)
    col = _color(intensity, "intensity")
    w, d, proj = _geometry(position, points)
    y, gy = basis_and_gradient(w, order)
    # grad_p Y(w) = (dw/dp)^T grad_S Y = -proj grad_S Y.
    dy = -np.einsum("vij,vik->vjk", proj, gy)
    amp = 1.0 / d**2
    damp = 2.0 * w / d[:, None] ** 3  # grad_p d^-2 = 2 (q - p) / d^4
    f = amp[:, None] * y
    df = damp[:, :, None] * y[:, None, :] + amp[:, None, None] * dy
    if spot is not None:
        sf, dsf = _spot_factor(w, proj, spot)
        df = sf[:, None, None] * df + dsf[:, :, None] * f[:, None, :]
        f = sf[:, None] * f
    return f[:, :, None] * col, df[..., None] * col


def sphere_light_local(center, radius: float, radiance, points, order: int) -> tuple[np.ndarray, np.ndarray]:
    """SH of a uniform sphere light (radius ``radius``, ``radiance`` (3,)) at ``points`` and its gradient.

    Every point must be outside the sphere.  Returns L (V, order**2, 3) and
    dL/dp (V, 3, order**2, 3).

    Examples
    --------
    Far away, a sphere of radiance L_e and radius R looks like a point light of
    intensity L_e pi R^2.

    >>> import numpy as np
    >>> from prtkit.lights import point_light, sphere_light_local
    >>> p = np.zeros((1, 3))
    >>> L, dL = sphere_light_local([0.0, 100.0, 0.0], 0.5, 1.0, p, 2)
    >>> P, _ = point_light([0.0, 100.0, 0.0], np.pi * 0.25, p, 2)
    >>> dL.shape, bool(np.allclose(L, P, rtol=1e-4))
    ((1, 3, 4, 3), True)
    """
    from scipy.special import eval_legendre  # here: importing scipy at the top slows every CLI start

    order = sh.check_order(order, "order", sh.MAX_ORDER)
    col = _color(radiance, "radiance")
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius: expected a finite radius > 0, got {radius}")
    w, d, proj = _geometry(center, points)
    if np.any(d <= radius):
        raise ValueError("points: a receiver point is inside the sphere light")
    y, gy = basis_and_gradient(w, order)
    dy = -np.einsum("vij,vik->vjk", proj, gy)
    c = np.sqrt(1.0 - (radius / d) ** 2)
    l = np.repeat(np.arange(order), 2 * np.arange(order) + 1)
    norm = 2.0 * math.pi  # 2 pi N_l from z_l times sqrt(4 pi / (2l+1)) from the rotation
    zl = np.empty((d.size, order))
    pl = np.empty((d.size, order))
    for band in range(order):
        pl[:, band] = eval_legendre(band, c)
        lo = eval_legendre(band - 1, c) if band > 0 else np.ones_like(c)  # integral_c^1 P_0 = 1 - c
        zl[:, band] = (lo - eval_legendre(band + 1, c)) / (2 * band + 1)
    # d z_l / dc = -P_l(c); dc/dd = R^2 / (d^3 c); dd/dp = -w.
    dz = (-pl)[:, None, :] * (radius**2 / (d**3 * c))[:, None, None] * (-w)[:, :, None]
    zk = norm * zl[:, l]
    f = zk * y
    df = norm * dz[:, :, l] * y[:, None, :] + zk[:, None, :] * dy
    return f[:, :, None] * col, df[..., None] * col


def extrapolate(light, gradient, center, points) -> np.ndarray:
    """First-order extrapolation L(c) + (p - c) . grad L(c) of one object's light to its points.

    light : (order**2, 3) at ``center`` (3,); gradient : (3, order**2, 3);
    points : (V, 3).  Returns (V, order**2, 3) (Annen et al. 2004, eq. 5).

    Examples
    --------
    At the centre it is the light itself; elsewhere light + offset . gradient.

    >>> import numpy as np
    >>> from prtkit.lights import extrapolate, point_light
    >>> c = np.zeros(3)
    >>> L, dL = point_light([0.0, 2.0, 0.0], 1.0, c[None], 2)
    >>> pts = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]])
    >>> E = extrapolate(L[0], dL[0], c, pts)
    >>> E.shape, bool(np.allclose(E[0], L[0]))
    ((2, 4, 3), True)
    >>> exact, _ = point_light([0.0, 2.0, 0.0], 1.0, pts, 2)
    >>> bool(np.abs(E[1] - exact[1]).max() < 1e-4)  # second-order error in the offset
    True
    """
    off = _points(points) - np.asarray(center, dtype=float)[None, :]
    return np.asarray(light)[None] + np.einsum("vc,ckj->vkj", off, np.asarray(gradient))


__all__ = ["basis_and_gradient", "extrapolate", "point_light", "sphere_light_local"]
