"""``prtkit bake --format pifu`` (issue 24, the research workflow): PIFu's bounce/bounce0.txt and face.npy.

PIFu's own SH basis, its sampling and its estimator are rewritten here from its source
(shunsukesaito/PIFu, apps/prt_util.py; its renderer's lib/renderer/gl/data/prt.fs), as an independent
reference: nothing of PIFu's side goes through prtkit's SH code.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import trimesh

from prtkit.cli import main
from prtkit.errors import ParameterError
from prtkit.geometry import load_mesh
from prtkit.kinds.sh.build import bake_mesh
from prtkit.kinds.sh.pifu import PIFU_FROM_PRTKIT, light_to_pifu, save_pifu, to_pifu
from prtkit.kinds.sh.relight import relight_bake
from prtkit.lights.analytic import cone
from prtkit.scale.batch import bake_batch
from prtkit.sh import eval_basis, gauss_legendre, rotate
from prtkit.transfer import BakeOptions

# --- PIFu's apps/prt_util.py, rewritten -----------------------------------------------------------------


def _factratio(n: int, d: int) -> float:
    if n >= d:
        return float(math.prod(range(d + 1, n + 1)))
    return 1.0 / math.prod(range(n + 1, d + 1))


def _kval(m: int, l: int) -> float:
    return math.sqrt((2 * l + 1) / (4 * math.pi) * _factratio(l - m, l + m))


def _legendre(m: int, l: int, x: np.ndarray) -> np.ndarray:
    """PIFu's AssociatedLegendre: with the Condon-Shortley phase (``pmm = -pmm * fact * somx2``)."""
    pmm = np.ones_like(x)
    if m > 0:
        somx2 = np.sqrt((1.0 + x) * (1.0 - x))
        fact = 1.0
        for _ in range(m):
            pmm = -pmm * fact * somx2
            fact += 2.0
    if l == m:
        return pmm
    pmmp1 = x * (2 * m + 1) * pmm
    if l == m + 1:
        return pmmp1
    for i in range(m + 2, l + 1):
        pll = (x * (2 * i - 1) * pmmp1 - (i + m - 1) * pmm) / (i - m)
        pmm, pmmp1 = pmmp1, pll
    return pmmp1


def pifu_sh(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """PIFu's getSHCoeffs(2, phi, theta): (N, 9), SphericalHarmonic(m, l) for l = 0..2, m = -l..l."""
    cols = []
    for l in range(3):
        for m in range(-l, l + 1):
            if m > 0:
                s = math.sqrt(2.0) * _kval(m, l) * np.cos(m * phi) * _legendre(m, l, np.cos(theta))
            elif m < 0:
                s = math.sqrt(2.0) * _kval(-m, l) * np.sin(-m * phi) * _legendre(-m, l, np.cos(theta))
            else:
                s = _kval(0, l) * _legendre(0, l, np.cos(theta))
            cols.append(s)
    return np.stack(cols, 1)


def pifu_directions(n: int, seed: int):
    """PIFu's sampleSphericalDirections(n) (np.random seeded): directions (n*n, 3), phi, theta."""
    rs = np.random.RandomState(seed)
    xv, yv = rs.rand(n, n), rs.rand(n, n)
    theta = np.arccos(1 - 2 * xv).reshape(-1)
    phi = (2.0 * math.pi * yv).reshape(-1)
    dirs = np.stack([-np.sin(theta) * np.cos(phi), -np.sin(theta) * np.sin(phi), np.cos(theta)], 1)
    return dirs, phi, theta


def pifu_sh_at(dirs: np.ndarray) -> np.ndarray:
    """PIFu's nine functions at unit directions (the angles that sampleSphericalDirections maps to them)."""
    theta = np.arccos(np.clip(dirs[:, 2], -1.0, 1.0))
    phi = np.arctan2(-dirs[:, 1], -dirs[:, 0])
    return pifu_sh(theta, phi)


def pifu_compute_prt(mesh: trimesh.Trimesh, n: int, seed: int) -> np.ndarray:
    """PIFu's computePRT(mesh, n, 2): uniform directions on the sphere, front-facing and unblocked ones
    weighted by n.w, rays from ``1e-3 * min(extents)`` along the normal, times 4 pi / n^2."""
    dirs, phi, theta = pifu_directions(n, seed)
    sh = pifu_sh(theta, phi)
    origins, normals = np.asarray(mesh.vertices), np.asarray(mesh.vertex_normals)
    v = len(origins)
    delta = 1e-3 * min(mesh.bounding_box.extents)
    out = np.zeros((v, 9))
    for i in range(n):
        d = np.repeat(dirs[None, i * n : (i + 1) * n], v, 0).reshape(-1, 3)
        o = np.repeat(origins[:, None], n, 1).reshape(-1, 3)
        nrm = np.repeat(normals[:, None], n, 1).reshape(-1, 3)
        dots = (d * nrm).sum(1)
        hits = mesh.ray.intersects_any(o + delta * nrm, d)
        w = (np.logical_and(dots > 0.0, ~hits) * dots).reshape(v, n)
        out += w @ sh[i * n : (i + 1) * n]
    return 4.0 * math.pi / (n * n) * out


def pifu_project(values: np.ndarray, dirs: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """A light's coefficients in PIFu's basis by quadrature: (9, C)."""
    return pifu_sh_at(dirs).T @ (weights[:, None] * values)


# --- scenes -----------------------------------------------------------------------------------------------


def write_scene(path) -> None:
    """Two spheres on a plane, as an OBJ of only v and f lines (shadows, a crease-free smooth mesh)."""
    ball = trimesh.creation.icosphere(2, radius=0.5).apply_translation([0, 0.5, 0])
    small = trimesh.creation.icosphere(1, radius=0.3).apply_translation([0.8, 0.3, 0.1])
    n = 8
    t = np.linspace(-1.5, 1.5, n + 1)
    x, z = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    plane = trimesh.Trimesh(v, np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)]), process=False)
    m = trimesh.util.concatenate([ball, small, plane])
    lines = [f"v {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}" for p in m.vertices]
    lines += [f"f {q[0]} {q[1]} {q[2]}" for q in np.asarray(m.faces) + 1]
    path.write_text("\n".join(lines) + "\n")


def run(args, capsys):
    rc = main([str(a) for a in args])
    _, err = capsys.readouterr()
    return rc, [line for line in err.splitlines() if line.strip()]


@pytest.fixture
def scene(tmp_path):
    p = tmp_path / "scene.obj"
    write_scene(p)
    return p


def library_bake(path, rays=64, crease_angle=180.0):
    """What ``prtkit bake PATH --format pifu --rays R --crease-angle A`` bakes (the same seed and options)."""
    return bake_mesh(load_mesh(path, crease_angle), BakeOptions(order=3, rays=rays), albedo=1.0)


# --- the basis --------------------------------------------------------------------------------------------


def test_pifu_basis_is_prtkits_through_the_map():
    dirs, phi, theta = pifu_directions(12, seed=3)
    ours = eval_basis(dirs, 3) @ PIFU_FROM_PRTKIT.T
    assert np.allclose(pifu_sh(theta, phi), ours, atol=1e-12)
    assert np.allclose(PIFU_FROM_PRTKIT @ PIFU_FROM_PRTKIT.T, np.eye(9), atol=1e-15)
    # PIFu's renderer (prt.fs evaluateH) shades irradiance with A_l times the same nine functions of n.
    c1, c2, c3, c4, c5 = 0.429043, 0.511664, 0.743125, 0.886227, 0.247708
    x, y, z = dirs.T
    h = np.stack(
        [np.full_like(x, c4), 2 * c2 * y, 2 * c2 * z, 2 * c2 * x]
        + [2 * c1 * x * y, 2 * c1 * y * z, c3 * z * z - c5, 2 * c1 * z * x, c1 * (x * x - y * y)],
        1,
    )
    a = np.array([math.pi] + [2 * math.pi / 3] * 3 + [math.pi / 4] * 5)
    assert np.allclose(h, a * pifu_sh(theta, phi), atol=2e-6)


def test_bake_agrees_with_pifus_compute_prt(scene):
    """The same integral as PIFu's estimator, on a scene with shadows: PIFu's Monte Carlo (4096 uniform
    directions, one pattern for every vertex) against prtkit's 4096 cosine-distributed rays."""
    ours = to_pifu(library_bake(scene, rays=4096).transfer)
    theirs = pifu_compute_prt(trimesh.load(scene, process=False), 64, seed=0)
    diff = ours - theirs
    assert np.sqrt((diff**2).mean(0)).max() < 0.06  # a wrong axis or sign: 0.5 and more; a missing pi: 0.6
    assert np.abs(diff.mean(0)).max() < 0.04
    assert np.abs(diff).max() < 0.2
    occluded = theirs[:, 0] < 0.8  # band 0 of an open vertex is pi / (2 sqrt(pi)) = 0.886
    assert occluded.sum() > 20 and np.allclose(ours[occluded, 0], theirs[occluded, 0], atol=0.08)


def test_relight_pifus_way_equals_prtkits(scene, tmp_path, capsys, rng):
    out = tmp_path / "subject"
    assert (
        run(["bake", scene, "--format", "pifu", "-o", out, "--rays", "64", "--crease-angle", "180", "-q"], capsys)[0]
        == 0
    )
    rows = np.loadtxt(out / "bounce" / "bounce0.txt")
    bake = library_bake(scene)
    lights = []
    # A random SH light turned by a random rotation; PIFu's coefficients projected from its radiance.
    c = rng.normal(size=(9, 3))
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    r = q * np.sign(np.linalg.det(q))
    quad = gauss_legendre(8)
    radiance = eval_basis(quad.dirs @ r, 3) @ c  # L'(w) = L(R^T w)
    lights.append((rotate(c, r), pifu_project(radiance, quad.dirs, quad.weights)))
    # An analytic light: a cone of 40 degrees, in prtkit's closed form and by an exact quadrature of the cap.
    d = np.array([0.3, 0.8, -0.5]) / np.linalg.norm([0.3, 0.8, -0.5])
    e1 = np.cross(d, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    ca = math.cos(math.radians(40.0))
    xg, wg = np.polynomial.legendre.leggauss(6)
    t = ca + (1 - ca) * (xg + 1) / 2
    ph = (np.arange(12) + 0.5) * 2 * math.pi / 12
    tt, pp = np.meshgrid(t, ph, indexing="ij")
    s = np.sqrt(1 - tt**2)
    dirs = (tt[..., None] * d + s[..., None] * (np.cos(pp)[..., None] * e1 + np.sin(pp)[..., None] * e2)).reshape(-1, 3)
    w = np.repeat(wg * (1 - ca) / 2, 12) * (2 * math.pi / 12)
    rgb = np.array([1.0, 0.7, 0.2])
    lights.append((cone(d, 40.0, rgb, order=3), pifu_project(np.tile(rgb, (len(w), 1)), dirs, w)))
    for light, pifu_light in lights:
        assert np.allclose(light_to_pifu(light), pifu_light, atol=1e-12)
        shade_pifu = rows @ pifu_light  # prt.fs: sum_k PRT_k * SHCoeffs[k]
        shade_prtkit = math.pi * relight_bake(bake, light)  # PIFu's shading is irradiance: no 1/pi
        scale = np.abs(shade_pifu).max()
        assert np.allclose(shade_pifu, shade_prtkit, rtol=1e-5, atol=1e-6 * scale)


# --- the files ---------------------------------------------------------------------------------------------


_ROW = re.compile(r"^-?\d+\.\d{8}( -?\d+\.\d{8}){8}$")


def test_files_are_pifus_savetxt_and_faces(tmp_path, capsys):
    """bounce0.txt is np.savetxt(fmt='%.8f') of the rows, byte for byte; face.npy the faces that index them
    (a box without normals: its corners split at creases, 24 rows, faces re-indexed)."""
    box = tmp_path / "box.ply"
    trimesh.creation.box().export(box)
    out = tmp_path / "box"
    rc, lines = run(["bake", box, "--format", "pifu", "-o", out, "--rays", "32"], capsys)
    assert rc == 0 and lines[-1] == f"wrote {out / 'bounce' / 'bounce0.txt'} and {out / 'bounce' / 'face.npy'}"
    assert sorted(p.name for p in (out / "bounce").iterdir()) == ["bounce0.txt", "face.npy"]  # no temp file
    text = (out / "bounce" / "bounce0.txt").read_text()
    rows = text.split("\n")
    assert rows[-1] == "" and all(_ROW.match(r) for r in rows[:-1]) and len(rows) - 1 == 24
    mesh = load_mesh(box)
    bake = bake_mesh(mesh, BakeOptions(order=3, rays=32), albedo=1.0)
    ref = tmp_path / "ref.txt"
    np.savetxt(ref, to_pifu(bake.transfer), fmt="%.8f")
    assert text == ref.read_text()
    faces = np.load(out / "bounce" / "face.npy")
    assert faces.dtype == np.int64 and np.array_equal(faces, mesh.faces) and faces.max() == 23
    # PIFu's own reading: prt[face_prt] per corner.
    prt = np.loadtxt(out / "bounce" / "bounce0.txt")
    assert prt[faces].shape == (12, 3, 9)


def test_batch_writes_one_bounce_folder_per_mesh(scene, tmp_path, capsys):
    box = tmp_path / "box.ply"
    trimesh.creation.box().export(box)
    single = tmp_path / "single"
    assert run(["bake", box, "--format", "pifu", "-o", single, "--rays", "32", "-q"], capsys)[0] == 0
    out = tmp_path / "out"
    out.mkdir()
    rc, lines = run(["bake", scene, box, "--format", "pifu", "--out-dir", out, "--rays", "32"], capsys)
    assert rc == 0 and lines[-1].startswith("baked 2 of 2 meshes")
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == [
        "box",
        "box/bounce",
        "box/bounce/bounce0.txt",
        "box/bounce/face.npy",
        "scene",
        "scene/bounce",
        "scene/bounce/bounce0.txt",
        "scene/bounce/face.npy",
    ]
    for name in ("bounce0.txt", "face.npy"):  # as the single bake, byte for byte
        assert (out / "box" / "bounce" / name).read_bytes() == (single / "bounce" / name).read_bytes()
    before = (out / "box" / "bounce" / "bounce0.txt").stat().st_mtime_ns
    rc, lines = run(["bake", scene, box, "--format", "pifu", "--out-dir", out, "--skip-existing"], capsys)
    assert rc == 0 and lines[-1].startswith("baked 0 of 2 meshes in") and "(2 skipped, 0 failed)" in lines[-1]
    assert (out / "box" / "bounce" / "bounce0.txt").stat().st_mtime_ns == before
    # The library: bake_batch(..., fmt="pifu") bakes with albedo 1 by itself.
    lib = tmp_path / "lib"
    lib.mkdir()
    results = bake_batch([box], lib, BakeOptions(order=3, rays=32), "pifu")
    assert [r.status for r in results] == ["baked"] and results[0].output == lib / "box"
    assert (lib / "box" / "bounce" / "face.npy").read_bytes() == (single / "bounce" / "face.npy").read_bytes()


@pytest.mark.parametrize(
    "extra, expect",
    [
        (["--order", "4"], "--order: PIFu's bounce0.txt holds SH order 3 (9 values), got 4"),
        (["--channels", "3"], "--channels: PIFu's bounce0.txt holds one channel, got 3"),
        (["--mode", "interreflected"], "--mode: PIFu's bounce0.txt holds shadowed transfer, got interreflected"),
        (["--albedo", "0.5"], "--albedo: PIFu's transfer holds no albedo"),
        (["--material", "glossy"], "--material glossy: not with --format pifu"),
        (["--basis", "wavelet"], "--basis wavelet: not with --format pifu"),
        (["--stream"], "--stream: not with --format pifu"),
        (["--out-dir", "."], "--format pifu: give -o DIR (one mesh) or --out-dir DIR (a batch), not both"),
    ],
)
def test_refusals_are_one_line(tmp_path, capsys, extra, expect):
    box = tmp_path / "box.ply"
    trimesh.creation.box().export(box)
    rc, lines = run(["bake", box, "--format", "pifu", "-o", tmp_path / "out", *extra], capsys)
    assert rc == 2 and len(lines) == 1 and lines[0].startswith(f"prtkit: error: {expect}")
    assert not (tmp_path / "out").exists()


def test_unwritable_outputs_and_inputs_are_refused(tmp_path, capsys):
    box = tmp_path / "box.ply"
    trimesh.creation.box().export(box)
    for out, expect in (
        (tmp_path / "no" / "such" / "dir", "cannot write, directory"),  # a missing parent
        (box, "it exists and is not a folder"),  # a file where the folder would be
    ):
        rc, lines = run(["bake", box, "--format", "pifu", "-o", out], capsys)
        assert rc == 2 and len(lines) == 1 and lines[0].startswith(f"prtkit: error: {out}") and expect in lines[0]
    # bounce/face.npy a link to the input mesh: writing it would destroy the mesh.
    subject = tmp_path / "subject"
    (subject / "bounce").mkdir(parents=True)
    (subject / "bounce" / "face.npy").symlink_to(box)
    data = box.read_bytes()
    rc, lines = run(["bake", box, "--format", "pifu", "-o", subject], capsys)
    assert rc == 2 and len(lines) == 1 and "writing it would destroy it" in lines[0]
    assert box.read_bytes() == data and not (subject / "bounce" / "bounce0.txt").exists()
    # A batch refuses an order it cannot write before any work, in one line.
    out = tmp_path / "batch"
    out.mkdir()
    rc, lines = run(["bake", box, "--format", "pifu", "--out-dir", out, "--order", "2"], capsys)
    assert rc == 2 and len(lines) == 1 and "--order" in lines[0] and not any(out.iterdir())


def test_library_refuses_what_pifu_cannot_hold(tmp_path):
    with pytest.raises(ParameterError, match=r"^transfer: expected one channel of order-3"):
        to_pifu(np.zeros((4, 3, 9)))
    with pytest.raises(ParameterError, match=r"^light: "):
        light_to_pifu(np.zeros(16))
    box = trimesh.creation.box()
    coloured = tmp_path / "c.ply"
    box.visual.vertex_colors = [200, 100, 50, 255]
    box.export(coloured)
    mesh = load_mesh(coloured)
    with pytest.raises(ParameterError, match=r"^order: "):
        save_pifu(tmp_path / "a", bake_mesh(mesh, BakeOptions(order=4, rays=8), albedo=1.0))
    with pytest.raises(ParameterError, match=r"^albedo: this bake holds the mesh's colours"):
        save_pifu(tmp_path / "a", bake_mesh(mesh, BakeOptions(order=3, rays=8)))
    assert not (tmp_path / "a").exists()
