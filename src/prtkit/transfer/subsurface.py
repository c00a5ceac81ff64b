"""Subsurface-scattering transfer with the dipole diffusion model.

Jensen, Marschner, Levoy & Hanrahan 2001, "A Practical Model for Subsurface
Light Transport" (SIGGRAPH 2001), as used for PRT by Sloan, Kautz & Snyder
2002 (section 7) and D3DX's PRT engine:

* the diffuse reflectance of the dipole at distance r (Jensen 2001 eq. 5):

      R_d(r) = alpha'/(4 pi) [ z_r (s_tr d_r + 1) e^{-s_tr d_r} / d_r^3
                             + z_v (s_tr d_v + 1) e^{-s_tr d_v} / d_v^3 ]

  with s_t' = s_a + s_s', alpha' = s_s'/s_t', s_tr = sqrt(3 s_a s_t'),
  z_r = 1/s_t', z_v = z_r (1 + 4A/3), A = (1 + F_dr)/(1 - F_dr),
  F_dr = -1.440/eta^2 + 0.710/eta + 0.668 + 0.0636 eta, d = sqrt(r^2 + z^2);
* its integral over a disk of radius rho, in closed form (substituting d):

      F(rho) = integral_0^rho R_d(r) 2 pi r dr
             = alpha'/2 [ e^{-s_tr z_r} - z_r e^{-s_tr d_r(rho)}/d_r(rho)
                        + e^{-s_tr z_v} - z_v e^{-s_tr d_v(rho)}/d_v(rho) ]

  whose limit is the total diffuse reflectance (Jensen 2001 eq. 6);
* the transfer of vertex i, per colour channel:

      T_i = sum_j R_d(|x_i - x_j|) a_j T^sh_j

  where T^sh is the shadowed (albedo 1) diffuse transfer, i.e. incident
  irradiance / pi, and a_j the vertex's share of the surface area.  Exit
  radiance is then B = T . L like any diffuse transfer.  The Fresnel
  transmittance factors at entry and exit are left out (for eta = 1.3 they
  are within a few percent of 1 except at grazing angles), so with no
  absorption a large flat object reflects exactly like a white diffuse one.

Speed: pairs beyond the cut-off radius where the remaining tail of R_d is
below ``tolerance`` of its total are skipped; pairs closer than a near radius
are summed exactly (KD-tree), the rest through cell aggregates of a uniform
grid (a one-level version of Jensen & Buhler 2002's hierarchy), so cost
grows close to linearly with the vertex count.  The vertex's own patch uses
the closed-form disk integral F instead of a point sample, and the exact near
field is renormalised to the closed-form energy of the disk it covers, so a
mesh coarser than the mean free path still conserves energy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .diffuse import bake_diffuse, interreflect
from .options import BakeOptions, TransferResult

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
    """Dipole parameters per colour channel.  sigma_a, sigma_s_prime in 1/mm (3,), eta > 1."""

    sigma_a: np.ndarray
    sigma_s_prime: np.ndarray
    eta: float = PRESET_ETA

    @staticmethod
    def make(sigma_a, sigma_s_prime, eta: float = PRESET_ETA) -> Dipole:
        sa = np.broadcast_to(np.asarray(sigma_a, dtype=float), (3,)).copy()
        ss = np.broadcast_to(np.asarray(sigma_s_prime, dtype=float), (3,)).copy()
        if not np.all(np.isfinite(sa)) or np.any(sa < 0):
            raise ValueError(f"sigma_a: absorption must be finite and >= 0 (1/mm), got {sigma_a!r}")
        if not np.all(np.isfinite(ss)) or np.any(ss <= 0):
            raise ValueError(f"sigma_s_prime: reduced scattering must be finite and > 0 (1/mm), got {sigma_s_prime!r}")
        if not np.isfinite(eta) or eta <= 1.0:
            raise ValueError(
                f"eta: the relative index of refraction must be > 1 (the F_dr fit of Jensen 2001 "
                f"holds for eta > 1), got {eta!r}"
            )
        return Dipole(sa, ss, float(eta))

    @staticmethod
    def preset(name: str) -> Dipole:
        key = name.lower()
        if key not in PRESETS:
            raise ValueError(f"material_preset: unknown {name!r} (known: {', '.join(PRESETS)})")
        ss, sa = PRESETS[key]
        return Dipole.make(sa, ss, PRESET_ETA)

    # derived quantities, (3,)
    @property
    def sigma_t_prime(self):
        return self.sigma_a + self.sigma_s_prime

    @property
    def alpha_prime(self):
        return self.sigma_s_prime / self.sigma_t_prime

    @property
    def sigma_tr(self):
        return np.sqrt(3.0 * self.sigma_a * self.sigma_t_prime)

    @property
    def fdr(self) -> float:
        e = self.eta
        return -1.440 / e**2 + 0.710 / e + 0.668 + 0.0636 * e

    @property
    def zr(self):
        return 1.0 / self.sigma_t_prime

    @property
    def zv(self):
        a = (1 + self.fdr) / (1 - self.fdr)
        return self.zr * (1.0 + 4.0 * a / 3.0)

    def rd(self, r) -> np.ndarray:
        """R_d(r) (..., 3) in 1/mm^2 for distances r (...) in mm (Jensen 2001 eq. 5)."""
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
        """F(rho) = integral_0^rho R_d(r) 2 pi r dr (..., 3), closed form (see the module docstring)."""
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
        """R_d integrated over the plane (3,): Jensen 2001 eq. 6, the diffuse albedo of a flat slab."""
        a = self.alpha_prime
        s = np.sqrt(3 * (1 - a))
        big_a = (1 + self.fdr) / (1 - self.fdr)
        return a / 2 * (1 + np.exp(-4.0 / 3.0 * big_a * s)) * np.exp(-s)

    def cutoff_radius(self, tolerance: float = 1e-3) -> float:
        """Smallest r (mm) with 1 - F(r)/F(inf) <= tolerance in every channel (bisection on the closed form)."""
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


def vertex_areas(positions, faces) -> np.ndarray:
    """Each vertex's share (one third) of its triangles' areas (V,)."""
    p = positions[faces]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    out = np.zeros(len(positions))
    for c in range(3):
        out += np.bincount(faces[:, c], weights=area / 3.0, minlength=len(positions))
    return out


class _Level:
    """One level of the implicit octree: non-empty cells, their area-weighted centroids and aggregates."""

    def __init__(self, keys, area, x, flat_t, h):
        uniq, self.cell_of = np.unique(keys, axis=0, return_inverse=True)
        self.cell_of = self.cell_of.ravel()
        self.keys = uniq
        self.h = h
        n = len(uniq)
        from scipy import sparse

        agg = sparse.csr_matrix((area, (self.cell_of, np.arange(len(area)))), shape=(n, len(area)))
        self.area = np.asarray(agg.sum(axis=1)).ravel()
        self.centroid = (agg @ x) / np.maximum(self.area, 1e-300)[:, None]
        self.t = agg @ flat_t  # sum of a_j T_j per cell
        # Members of each cell (vertices), grouped: order + offsets.
        self.order = np.argsort(self.cell_of, kind="stable")
        self.start = np.concatenate([[0], np.cumsum(np.bincount(self.cell_of, minlength=n))])


def _expand(starts, order, parents):
    """For each parent index p (array), all members order[starts[p]:starts[p+1]]; returns (owner_pos, member)."""
    counts = starts[parents + 1] - starts[parents]
    owner = np.repeat(np.arange(len(parents)), counts)
    offs = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, order[np.repeat(starts[parents], counts) + offs]


def scatter_transfer(
    positions,
    faces,
    shadowed,
    dipole: Dipole,
    length_scale: float = 1.0,
    *,
    tolerance: float = 1e-3,
    opening: float = 3.0,
    leaf_vertices: float = 4.0,
    chunk: int = 1024,
) -> tuple[np.ndarray, dict]:
    """Spread shadowed transfer through the surface with R_d: (V, 3, n^2) float64 and stats.

    positions (V, 3) in mesh units; ``length_scale`` = millimetres per mesh
    unit (the material coefficients are per mm).  shadowed : (V, 1|3, n^2)
    diffuse shadowed transfer with albedo 1.  ``tolerance`` sets the cut-off
    radius (the fraction of R_d's energy ignored beyond it).

    Barnes-Hut on an implicit octree: a cell of size h whose centroid is
    farther than ``opening`` * h from the receiving vertex contributes as one
    aggregate (sum of a_j T_j at its centroid); nearer cells open into their
    children, and at the finest level (about ``leaf_vertices`` vertices per
    cell) into exact vertex pairs.  Cells wholly beyond the cut-off are dropped.
    """
    from scipy import sparse

    if not (np.isfinite(length_scale) and length_scale > 0):
        raise ValueError(f"length_scale: must be > 0 (millimetres per mesh unit), got {length_scale!r}")
    if not 0 < tolerance < 1:
        raise ValueError(f"tolerance: must be in (0, 1), got {tolerance!r}")
    x = np.asarray(positions, dtype=float) * length_scale  # mm
    t = np.asarray(shadowed, dtype=float)
    v, c_in, n2 = t.shape
    area = vertex_areas(x, np.asarray(faces))
    r_cut = dipole.cutoff_radius(tolerance)
    lo = x.min(0)
    # Finest cell size from the surface density: ~leaf_vertices vertices per cell.
    total_area = max(float(area.sum()), 1e-300)
    h0 = max(math.sqrt(total_area * leaf_vertices / v), 1e-9)
    extent = float((x.max(0) - lo).max())
    n_levels = max(1, int(math.ceil(math.log2(max(extent / h0, 1.0)))) + 1)
    flat_t = t.reshape(v, c_in * n2)
    levels = []
    for L in range(n_levels):  # L = 0 finest
        h = h0 * 2**L
        levels.append(_Level(np.floor((x - lo) / h).astype(np.int64), area, x, flat_t, h))
    # Parent links: the cell at level L+1 containing each cell of level L.
    child_start, child_order = [], []
    for L in range(n_levels - 1):
        fine, coarse = levels[L], levels[L + 1]
        # A fine cell's parent is the coarse cell of any of its vertices.
        parent = coarse.cell_of[fine.order[fine.start[:-1]]]
        child_order.append(np.argsort(parent, kind="stable"))
        child_start.append(np.concatenate([[0], np.cumsum(np.bincount(parent, minlength=len(coarse.keys)))]))

    out = np.zeros((v, 3, n2))
    self_w = dipole.disk_integral(np.sqrt(area / math.pi))  # own patch, exact disk integral (V, 3)
    counts = {"aggregate_pairs": 0, "exact_pairs": 0}
    top = levels[-1]
    for s in range(0, v, chunk):
        idx = np.arange(s, min(s + chunk, v))
        nb = len(idx)
        acc = np.zeros((nb, 3, c_in * n2))
        # Candidate (receiver position in chunk, cell) pairs, starting with every top-level cell.
        rec = np.repeat(np.arange(nb), len(top.keys))
        cel = np.tile(np.arange(len(top.keys)), nb)
        for L in range(n_levels - 1, -1, -1):
            lev = levels[L]
            d = np.linalg.norm(x[idx[rec]] - lev.centroid[cel], axis=1)
            half_diag = lev.h * math.sqrt(3) / 2
            alive = d - half_diag <= r_cut
            rec, cel, d = rec[alive], cel[alive], d[alive]
            accept = d > opening * lev.h
            if np.any(accept):
                w = dipole.rd(d[accept])
                for ch in range(3):
                    acc[:, ch] += (
                        sparse.csr_matrix((w[:, ch], (rec[accept], cel[accept])), shape=(nb, len(lev.keys))) @ lev.t
                    )
                counts["aggregate_pairs"] += int(accept.sum())
            rec, cel = rec[~accept], cel[~accept]
            if L > 0:
                owner, child = _expand(child_start[L - 1], child_order[L - 1], cel)
                rec, cel = rec[owner], child
        # Finest cells that were opened: exact vertex pairs.
        owner, j = _expand(levels[0].start, levels[0].order, cel)
        r_i = rec[owner]
        keep = idx[r_i] != j
        r_i, j = r_i[keep], j[keep]
        d = np.linalg.norm(x[idx[r_i]] - x[j], axis=1)
        w = dipole.rd(d) * area[j, None]
        # Point samples of R_d under-count its sharp core (width ~ the mean free path) when vertices
        # are spaced wider than that.  Renormalise each receiver's near field so it carries the exact
        # energy of the disk it covers: F(R_eff) - F(rho_i), pi R_eff^2 = own area + near area.
        a_near = np.bincount(r_i, weights=area[j], minlength=nb)
        rho = np.sqrt(area[idx] / math.pi)
        target = dipole.disk_integral(np.sqrt(rho * rho + a_near / math.pi)) - dipole.disk_integral(rho)
        got = np.stack([np.bincount(r_i, weights=w[:, ch], minlength=nb) for ch in range(3)], 1)
        scale = np.where(got > 0, target / np.where(got > 0, got, 1.0), 1.0)
        w = w * scale[r_i]
        for ch in range(3):
            acc[:, ch] += sparse.csr_matrix((w[:, ch], (r_i, j)), shape=(nb, v)) @ flat_t
        counts["exact_pairs"] += len(j)
        acc += self_w[idx, :, None] * flat_t[idx][:, None, :]
        # With 1-channel shadowed transfer every colour spreads the same grey input.
        if c_in == 1:
            out[idx] = acc[:, :, :n2]
        else:
            out[idx] = np.stack([acc[:, ch, ch * n2 : (ch + 1) * n2] for ch in range(3)], 1)
    stats = {
        "cutoff_mm": r_cut,
        "tolerance": tolerance,
        "finest_cell_mm": h0,
        "levels": n_levels,
        "opening": opening,
        **counts,
        "total_reflectance": [float(a) for a in dipole.total_reflectance()],
    }
    return out, stats


def bake_subsurface(mesh, dipole: Dipole, length_scale: float, options=None, *, blockers=(), tolerance: float = 1e-3):
    """Subsurface transfer (V, 3, n^2) float32 for ``mesh`` made of ``dipole``'s material.

    1. shadowed incident transfer with albedo 1, one channel (rays per ``options``);
    2. spread with R_d (:func:`scatter_transfer`), giving three channels;
    3. ``options.bounces`` > 0 adds diffuse interreflection on top
       (:func:`prtkit.transfer.interreflect`), the material's total diffuse
       reflectance standing in as the albedo of the gathered bounces.
    Returns a :class:`prtkit.transfer.TransferResult` whose sets hold "shadowed" and "subsurface".
    """
    opt = options or BakeOptions()
    base = BakeOptions(**{**opt.__dict__, "mode": "shadowed", "channels": 1})
    shadow = bake_diffuse(mesh, base, blockers=blockers, albedo=[1.0, 1.0, 1.0])
    t, stats = scatter_transfer(mesh.positions, mesh.faces, shadow.transfer, dipole, length_scale, tolerance=tolerance)
    if opt.bounces and opt.mode == "subsurface":
        t = interreflect(
            mesh,
            t.astype(np.float32),
            opt.bounces,
            rays=opt.rays,
            seed=opt.seed,
            threads=opt.threads,
            albedo=np.clip(dipole.total_reflectance(), 0, 1),
            max_distance=opt.max_distance,
            quiet=opt.quiet,
        )
    t = t.astype(np.float32)
    return TransferResult(t, {"shadowed": shadow.transfer, "subsurface": t}, opt, {**shadow.stats, **stats})
