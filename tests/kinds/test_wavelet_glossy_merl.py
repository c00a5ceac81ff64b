"""Measured BRDFs (MERL ``.binary``) for glossy wavelet bakes, against analytic BRDFs written in MERL form here.

The test writes its own MERL files (no download): header (90, 90, 180) int32, then the red, green and blue
blocks of float64 divided by the format's scales, each cell holding an analytic f_r at the cell's centre in
the format's (non-linear in theta_h) index space.  The half/difference angles of the checks are computed here
another way than the reader does: the difference vector's azimuth from an explicit frame about h (its axes
R_z(phi_h) R_y(theta_h) x and R_z(phi_h) y), not by rotating wi.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from prtkit.cli import main
from prtkit.errors import InputError
from prtkit.transfer.merl import MERL_SCALE, MerlLobe, read_merl
from prtkit.transfer.separable_brdf import Lobe, factor_brdf, paraboloid_grid, parse_separable_lobe

E = 8.0


def cell_angles():
    """theta_h (90,), theta_d (90,), phi_d (180,) at the cell centres in index space."""
    th = ((np.arange(90) + 0.5) / 90) ** 2 * (math.pi / 2)
    td = (np.arange(90) + 0.5) / 90 * (math.pi / 2)
    pd = (np.arange(180) + 0.5) / 180 * math.pi
    return th, td, pd


def write_merl(path, f):
    """A MERL file of ``f(theta_h, theta_d, phi_d) -> (3, ...)`` f_r per channel, sampled at the cell centres."""
    th, td, pd = np.meshgrid(*cell_angles(), indexing="ij")
    vals = np.asarray(f(th, td, pd), dtype=np.float64) / np.asarray(MERL_SCALE).reshape(3, 1, 1, 1)
    path.write_bytes(np.array([90, 90, 180], "<i4").tobytes() + vals.astype("<f8").tobytes())
    return path


def blinn(th, td, pd):
    v = (E + 8) / (8 * math.pi) * np.cos(th) ** E
    return np.stack([v, v, v])


def coloured(th, td, pd):
    """Depends on all three angles, differently per channel (so a layout slip shows)."""
    return np.stack([0.2 + np.cos(th) ** 4, 0.1 + 0.05 * np.cos(2 * pd), 0.3 + 0.2 * np.sin(td)])


def angles(wo, wi):
    """theta_h, theta_d, phi_d (A,) of paired unit directions, from an explicit frame about h."""
    h = wo + wi
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    th, ph = np.arccos(np.clip(h[:, 2], -1, 1)), np.arctan2(h[:, 1], h[:, 0])
    ex = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], 1)
    ey = np.stack([-np.sin(ph), np.cos(ph), np.zeros_like(ph)], 1)
    td = np.arccos(np.clip(np.sum(wi * h, 1), -1, 1))
    pd = np.arctan2(np.sum(wi * ey, 1), np.sum(wi * ex, 1)) % math.pi
    return th, td, pd


def hemisphere(rng, n):
    d = rng.normal(size=(n, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.05
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("merl")
    lam = write_merl(d / "lambert.binary", lambda th, td, pd: np.broadcast_to(
        np.array([0.6, 0.5, 0.4]).reshape(3, 1, 1, 1) / math.pi, (3, *th.shape)))  # fmt: skip
    return {"lambert": lam, "blinn": write_merl(d / "blinn.binary", blinn),
            "coloured": write_merl(d / "coloured.binary", coloured)}  # fmt: skip


def test_lookup_matches_the_cells(files):
    lobe = MerlLobe.read(files["coloured"])
    rng = np.random.default_rng(3)
    wo, wi = hemisphere(rng, 300), hemisphere(rng, 300)
    got = lobe.rgb(wo, wi).reshape(3, -1)  # every pair (a, b), row-major
    th, td, pd = angles(np.repeat(wo, len(wi), 0), np.tile(wi, (len(wo), 1)))
    # The cell of each pair, by the format's index rule (floor; theta_h on a square-root scale).
    ih = np.clip(np.floor(np.sqrt(th / (math.pi / 2)) * 90), 0, 89).astype(int)
    idd = np.clip(np.floor(td / (math.pi / 2) * 90), 0, 89).astype(int)
    ip = np.clip(np.floor(pd / math.pi * 180), 0, 179).astype(int)
    cth, ctd, cpd = cell_angles()
    want = coloured(cth[ih], ctd[idd], cpd[ip])
    same = np.all(np.isclose(got, want, rtol=1e-12, atol=1e-15), axis=0)
    assert same.mean() > 0.99, same.mean()  # pairs on a cell boundary may round to the neighbour
    # And close to the analytic BRDF itself (within a cell's width).
    np.testing.assert_allclose(got, coloured(th, td, pd), atol=0.06)


def test_lambertian_factorises_exactly(files):
    lobe = parse_separable_lobe(f"merl:{files['lambert']}")
    assert isinstance(lobe, MerlLobe) and lobe.to_meta() == {"lobe": "merl", "file": "lambert.binary"}
    b = factor_brdf(lobe, terms=2, resolution=16)
    d, _, inside = paraboloid_grid(16)
    s = d[inside]
    rho = np.mean([0.6, 0.5, 0.4]) / math.pi
    want = rho * np.broadcast_to(s[None, :, 2], (len(s), len(s)))
    np.testing.assert_allclose(b.evaluate(s, s, 1), want, rtol=1e-5, atol=1e-7)
    assert b.frobenius_error(1) < 1e-6


def test_blinn_factorisation_agrees_with_the_analytic_lobe(files):
    """An isotropic lobe's singular values come in equal pairs (cos and sin of each azimuthal frequency), so
    K is taken where no pair is split (1, 3, 5): there the rank-K approximation is unique and must agree."""
    d, _, inside = paraboloid_grid(16)
    s = d[inside]
    lobe = MerlLobe.read(files["blinn"])
    for k in (1, 3, 5):
        merl, ana = factor_brdf(lobe, terms=k, resolution=16), factor_brdf(Lobe("halfway", E), terms=k, resolution=16)
        a, m = ana.evaluate(s, s), merl.evaluate(s, s)
        rel = float(np.linalg.norm(m - a) / np.linalg.norm(a))
        print(f"\nrank-{k} Blinn E={E:g}: MERL-sampled vs analytic, relative Frobenius difference {rel:.4f}")
        assert rel < 0.02, (k, rel)
    np.testing.assert_allclose(merl.sigma[:8], ana.sigma[:8], rtol=0.03)


def test_bad_files_are_one_line_errors(files, tmp_path, capsys):
    good = files["blinn"].read_bytes()
    nan = bytearray(good)
    nan[12 + 8 * 1000 : 12 + 8 * 1001] = np.array([np.nan], "<f8").tobytes()
    cases = {
        "truncated.binary": (good[:-8], "needs"),
        "dims.binary": (np.array([90, 90, 360], "<i4").tobytes() + good[12:], "dimensions"),
        "nan.binary": (bytes(nan), "NaN"),
        "short.binary": (good[:5], "int32"),
    }
    for name, (data, word) in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        with pytest.raises(InputError, match=word) as e:
            read_merl(p)
        assert name in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(InputError, match="missing.binary"):
        read_merl(tmp_path / "missing.binary")
    import trimesh

    trimesh.creation.icosphere(1).export(tmp_path / "ico.obj")
    base = ["bake", str(tmp_path / "ico.obj"), "--basis", "wavelet", "--cube-size", "4", "--material", "glossy",
            "--brdf-terms", "2", "--brdf-resolution", "8", "--mode", "unshadowed", "--quiet"]  # fmt: skip
    capsys.readouterr()
    assert main([*base, "--lobe", f"merl:{tmp_path / 'truncated.binary'}", "-o", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "truncated.binary" in err[0], err
    assert not (tmp_path / "x.npz").exists()
    out = tmp_path / "m.npz"
    assert main([*base, "--lobe", f"merl:{files['blinn']}", "-o", str(out)]) == 0
    from prtkit.kinds.registry import load_any

    bake = load_any(out)
    assert bake.meta["material"]["lobe"] == "merl" and bake.rows_per_vertex == 2  # no diffuse row by default
