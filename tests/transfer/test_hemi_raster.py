"""Hemispherical rasterisation (Kautz, Lehtinen & Aila 2004) against ray casting written here.

References, all independent of prtkit.transfer.hemi_raster: the cell centres
from Shirley & Chiu's concentric map and the equal-area lift written out
below; visibility by a brute-force Moeller-Trumbore ray-triangle test; SH
projections by fine quadrature (prtkit.sh.eval_basis, tested on its own);
closed forms for an open hemisphere and a spherical cap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from prtkit.errors import ParameterError
from prtkit.sh import eval_basis
from prtkit.transfer.hemi_grid import hemi_grid, unpack_bits
from prtkit.transfer.hemi_raster import local_frames, raster_masks, raster_transfer

N = 32


def concentric(u: float, v: float) -> np.ndarray:
    """Shirley & Chiu 1997, then Lambert's equal-area lift onto the hemisphere about +Y."""
    a, b = 2 * u - 1, 2 * v - 1
    if a * a > b * b:
        r, phi = a, math.pi / 4 * (b / a)
    else:
        r, phi = b, math.pi / 2 - math.pi / 4 * (a / b)
    x, z = r * math.cos(phi), r * math.sin(phi)
    s = math.sqrt(2 - r * r)
    return np.array([x * s, 1 - r * r, z * s])


def cell_dirs(n: int, sub: int = 1) -> np.ndarray:
    """(n*n, sub*sub, 3): sub x sub sample directions in each cell, cell c = i * n + j."""
    out = np.empty((n * n, sub * sub, 3))
    for i in range(n):
        for j in range(n):
            for si in range(sub):
                for sj in range(sub):
                    out[i * n + j, si * sub + sj] = concentric((i + (si + 0.5) / sub) / n, (j + (sj + 0.5) / sub) / n)
    return out


def ray_hits(o, dirs, tris) -> np.ndarray:
    """Moeller & Trumbore: (D,) whether each ray o + t d, t > 0, hits any triangle (T, 3, 3)."""
    hit = np.zeros(len(dirs), bool)
    for a, b, c in tris:
        e1, e2 = b - a, c - a
        p = np.cross(dirs, e2)
        det = p @ e1
        ok = np.abs(det) > 1e-14
        inv = np.where(ok, 1 / np.where(ok, det, 1), 0)
        s = o - a
        u = (p @ s) * inv
        q = np.cross(s, e1)
        v = (dirs @ q) * inv
        t = (q @ e2) * inv
        hit |= ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return hit


@pytest.fixture(scope="module")
def soup():
    """12 receivers with random normals among 40 random triangles; the receivers are in no triangle."""
    rng = np.random.default_rng(5)
    tris = rng.uniform(-1, 1, (40, 1, 3)) + rng.normal(0, 0.35, (40, 3, 3))
    recv = rng.uniform(-0.5, 0.5, (12, 3))
    normals = rng.normal(size=(12, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    positions = np.concatenate([recv, tris.reshape(-1, 3)])
    all_normals = np.concatenate([normals, np.tile([0.0, 1, 0], (120, 1))])
    faces = 12 + np.arange(120).reshape(40, 3)
    diag = np.linalg.norm(positions.max(0) - positions.min(0))
    origins = recv + 1e-4 * diag * normals
    return positions, all_normals, faces, origins, normals, tris


def test_cell_centres_are_the_concentric_equal_area_map():
    g = hemi_grid(N, 3)
    np.testing.assert_allclose(g.directions, cell_dirs(N)[:, 0], atol=1e-12)
    # Equal area: the SH table's DC column (integral of Y00 cos / pi per cell) over the open hemisphere is Y00.
    assert g.sh_table[:, 0].sum() == pytest.approx(0.5 / math.sqrt(math.pi), rel=2e-4)


def test_frames_carry_up_to_the_normal(soup):
    _, _, _, _, normals, _ = soup
    f = local_frames(normals)
    np.testing.assert_allclose(f @ [0.0, 1, 0], normals, atol=1e-12)
    np.testing.assert_allclose(f @ np.swapaxes(f, 1, 2), np.tile(np.eye(3), (len(f), 1, 1)), atol=1e-12)


def test_masks_equal_ray_casting_except_at_cell_edges(soup):
    positions, all_normals, faces, origins, normals, tris = soup
    masks, _ = raster_masks(positions, all_normals, faces, grid=hemi_grid(N, 3))
    bits = unpack_bits(masks[:12])
    local = cell_dirs(N)[:, 0]
    frames = local_frames(normals)
    # A 128 x 128 octahedral LUT turns an edge plane by at most 1.89 degrees (measured over 2e6 normals).
    tol = math.sin(math.radians(1.9))
    total_diff = total_edge = 0
    for v in range(12):
        dirs = local @ frames[v].T
        ref = ray_hits(origins[v], dirs, tris)
        edge = np.zeros(len(dirs), bool)
        for tri in tris - origins[v]:
            unit = tri / np.linalg.norm(tri, axis=1, keepdims=True)
            planes = np.cross(unit, np.roll(unit, -1, axis=0))
            planes /= np.linalg.norm(planes, axis=1, keepdims=True)
            near = np.abs(dirs @ planes.T) < tol  # (cells, 3): near each edge's great circle
            for e in range(3):
                a, b = unit[e], unit[(e + 1) % 3]
                along = (np.cross(a, dirs) @ planes[e] >= 0) & (np.cross(dirs, b) @ planes[e] >= 0)
                # on the arc, or near two edges' circles: a corner, which two turned planes move the most
                edge |= near[:, e] & (along | near[:, (e + 1) % 3] | near[:, (e + 2) % 3])
        diff = bits[v] != ref
        assert not np.any(diff & ~edge), f"vertex {v}: cells away from any edge differ"
        total_diff += diff.sum()
        total_edge += edge.sum()
    assert total_diff < 0.2 * total_edge, (total_diff, total_edge)


def test_mask_projection_matches_direct_quadrature(soup):
    positions, all_normals, faces, _, _, _ = soup
    masks, local_t = raster_masks(positions, all_normals, faces, grid=hemi_grid(N, 3), transfer=True)
    fine = cell_dirs(N, sub=8)  # the projection of the very same mask, by 64 samples per cell
    weight = eval_basis(fine.reshape(-1, 3), 3) * fine.reshape(-1, 3)[:, 1:2] * (2 * math.pi / (N * N * 64) / math.pi)
    per_cell = weight.reshape(N * N, 64, 9).sum(1)
    bits = unpack_bits(masks[:12])
    ref = (~bits).astype(float) @ per_cell
    np.testing.assert_allclose(local_t[:12], ref, atol=2e-4)


def test_transfer_matches_ray_cast_projection(soup):
    positions, all_normals, faces, origins, normals, tris = soup
    got = raster_transfer(positions, all_normals, faces, 3)[:12, 0].astype(float)
    fine = cell_dirs(N, sub=4).reshape(-1, 3)
    dw = 2 * math.pi / len(fine)
    frames = local_frames(normals)
    ref = np.empty((12, 9))
    for v in range(12):
        dirs = fine @ frames[v].T
        seen = ~ray_hits(origins[v], dirs, tris)
        ref[v] = (eval_basis(dirs, 3) * (seen * fine[:, 1])[:, None]).sum(0) * dw / math.pi
    err = np.sqrt(np.mean((got - ref) ** 2))
    assert err < 4e-3 and np.abs(got - ref).max() < 0.015, err  # measured: rms 1.65e-3, max 6.0e-3
    unshadowed = raster_transfer(positions[:12], normals, np.zeros((0, 3), int), 3)[:, 0]
    assert np.abs(unshadowed - ref).max() > 0.05  # the soup does shadow the receivers


def test_open_hemisphere_and_sphere_cap_closed_forms():
    # One vertex, normal +Y; a proxy sphere straight above it at distance 2, radius 1: a cap of half-angle 30 deg.
    # Unblocked cosine-weighted DC: (1/pi) int_(hemisphere - cap) cos = 1 - sin^2(alpha), times Y00.
    p, n, none = np.zeros((1, 3)), np.array([[0.0, 1, 0]]), np.zeros((0, 3), int)
    open_t = raster_transfer(p, n, none, 2)[0, 0]
    np.testing.assert_allclose(
        open_t, [0.5 / math.sqrt(math.pi), 0, math.sqrt(3 / (4 * math.pi)) * 2 / 3, 0], atol=2e-4
    )
    capped = raster_transfer(p, n, none, 2, radius=0.5, proxy=(np.array([[0.0, 2, 0]]), np.array([1.0])))[0, 0]
    assert capped[0] == pytest.approx(0.5 / math.sqrt(math.pi) * (1 - 0.25), abs=5e-3)  # measured 3.2e-3: cell steps
    # A sphere within the radius is left to the triangles; a roof beyond the radius is dropped.
    near = raster_transfer(p, n, none, 2, radius=5.0, proxy=(np.array([[0.0, 2, 0]]), np.array([1.0])))[0, 0]
    np.testing.assert_array_equal(near, open_t)
    roof = np.array([[-9.0, 3, -9], [9, 3, -9], [0, 3, 18]])
    pos = np.concatenate([p, roof])
    nn = np.concatenate([n, np.tile(n, (3, 1))])
    covered = raster_transfer(pos, nn, np.array([[1, 2, 3]]), 2)[0, 0]
    assert covered[0] < 0.5 * open_t[0]
    dropped = raster_transfer(pos, nn, np.array([[1, 2, 3]]), 2, radius=1.0)[0, 0]
    np.testing.assert_array_equal(dropped, open_t)


def test_same_bytes_on_any_thread_count(soup):
    numba = pytest.importorskip("numba")
    positions, all_normals, faces, _, _, _ = soup
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = raster_transfer(positions, all_normals, faces, 3)
        numba.set_num_threads(max(2, before))
        many = raster_transfer(positions, all_normals, faces, 3)
    finally:
        numba.set_num_threads(before)
    assert one.tobytes() == many.tobytes()


@pytest.mark.parametrize(
    "change, message",
    [
        ({"size": 30}, "size: expected one of 8, 16, 32, 64"),
        ({"lut_size": 100}, "lut_size: expected one of"),
        ({"radius": -1.0}, "radius: expected a distance > 0"),
        ({"proxy": (np.zeros((1, 3)), np.ones(1))}, "proxy: stands in for geometry beyond radius"),
        ({"albedo": 2.0}, "albedo: expected 1 or 3 values"),
        ({"normals": np.zeros((3, 3))}, "normals: a normal has zero length"),
        ({"faces": np.array([[0, 1, 7]])}, "faces: a vertex index is outside 0..2"),
        ({"order": 9}, "order: expected one of"),
    ],
)
def test_bad_input_is_refused_in_one_line(change, message):
    args = {"positions": np.eye(3), "normals": np.tile([0.0, 1, 0], (3, 1)), "faces": np.array([[0, 1, 2]])}
    args.update(change)
    with pytest.raises(ParameterError) as e:
        raster_transfer(**args)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_a_coarse_proxy_mesh_stands_in_beyond_the_radius():
    # A roof 3 above the vertex, beyond radius 1: dropped alone, back as a proxy mesh, as if within the radius.
    p, n = np.zeros((1, 3)), np.array([[0.0, 1, 0]])
    roof = np.array([[-9.0, 3, -9], [9, 3, -9], [0, 3, 18]])
    pos = np.concatenate([p, roof])
    nn = np.tile(n, (4, 1))
    whole = raster_transfer(pos, nn, np.array([[1, 2, 3]]), 2)[0]
    proxied = raster_transfer(pos, nn, np.array([[1, 2, 3]]), 2, radius=1.0, proxy_mesh=(roof, np.array([[0, 1, 2]])))
    np.testing.assert_array_equal(proxied[0], whole)
    near_roof = raster_transfer(
        pos, nn, np.zeros((0, 3), int), 2, radius=20.0, proxy_mesh=(roof, np.array([[0, 1, 2]]))
    )  # within the radius a proxy triangle is the fine mesh's job
    np.testing.assert_array_equal(near_roof[0], raster_transfer(p, n, np.zeros((0, 3), int), 2)[0])
    with pytest.raises(ParameterError, match="proxy_mesh: stands in for geometry beyond radius"):
        raster_transfer(pos, nn, np.array([[1, 2, 3]]), 2, proxy_mesh=(roof, np.array([[0, 1, 2]])))
