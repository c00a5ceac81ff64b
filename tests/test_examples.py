"""The example scripts run and report what the seed's slides report."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_seed_pca_saves_area_and_bits(tmp_path, capsys):
    mod = load("seed_pca")
    assert mod.main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "seed_pca.png").stat().st_size > 10_000
    ratio = float(out.split("area ratio ")[1].split(",")[0])
    saved = int(out.split("bits saved ")[1].split()[0])
    assert ratio < 0.7 and saved >= 1  # as on the seed's slide: a smaller box and a bit saved
    # The seed's bit counting: values in (-50, 50) need 7 bits with sign, (-44.14, 96.38) need 8.
    assert mod.int_bits(-50, 50) == 7 and mod.int_bits(-44.14, 96.38) == 8 and mod.int_bits(-19.61, 19.54) == 6


def test_readme_python_examples_run_and_agree_with_a_direct_dot_product(tmp_path, monkeypatch):
    """Every ```python block of the README runs as written (from a scratch folder, the bunny at fewer
    rays), and the chain example's radiance equals T . L computed here with numpy."""
    import re

    import numpy as np

    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    env: dict = {}
    for code in blocks:
        code = code.replace('"assets/', f'"{ROOT}/assets/').replace("rays=256", "rays=16")
        exec(compile(code, "README.md", "exec"), env)
    t, light, radiance = env["bake"].transfer, env["light"], env["radiance"]
    np.testing.assert_allclose(
        radiance, np.einsum("vk,kc->vc", t[:, 0].astype(np.float64), light), rtol=1e-4, atol=1e-6
    )
    assert (tmp_path / "bunny.glb").stat().st_size > 0
    # The first block: max(cos, 0) about +Y turned to face +Z.  Closed form of its band-1 coefficient:
    # integral of max(z, 0) sqrt(3 / 4 pi) z over the sphere = sqrt(3 / 4 pi) 2 pi / 3, on the z slot (k = 3).
    band1 = np.sqrt(3 / (4 * np.pi)) * 2 * np.pi / 3
    np.testing.assert_allclose(env["c_rot"][1:4], [0.0, 0.0, band1], atol=2e-2)


def test_wavelet_vs_sh_quick_wavelets_beat_low_order_sh_under_a_sun(tmp_path, capsys):
    """examples/wavelet_vs_sh.py --quick writes its figures; checked here independently from the saved
    pixel transfer and light cube: the reference is the dense product, the SH order-4 error is recomputed
    with prtkit.sh directly, the wavelet error at the largest K (a plain numpy Haar top-K) is below it for
    the sky + sun light, and the wavelet errors fall with K."""
    import numpy as np

    from prtkit import sh, wavelet

    mod = load("wavelet_vs_sh")
    assert mod.main(["--out", str(tmp_path), "--quick"]) == 0
    out = capsys.readouterr().out
    assert "sky+sun" in out and "SH order" in out
    for name in ("wavelet_vs_sh.png", "wavelet_vs_sh_shadow.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    d = np.load(tmp_path / "wavelet_vs_sh.npz")
    n, ks, orders, tpix = int(d["size"]), list(d["ks"]), list(d["orders"]), d["tpix"]
    cube = d["sky_sun_cube"].reshape(-1, 3)
    ref = tpix @ cube
    np.testing.assert_allclose(d["sky_sun_ref"], ref, rtol=1e-10)

    def rel(b):
        return np.sqrt(np.sum((b - ref) ** 2) / np.sum(ref**2))

    # SH order 4 from scratch: project transfer and light from the same cube texels.
    dirs = wavelet.cube_directions(n).reshape(-1, 3)
    y = sh.eval_basis(dirs, 4)
    omega = wavelet.texel_solid_angles(n).reshape(-1, 1)
    sh4 = rel((tpix @ y) @ (y.T @ (cube * omega)))
    np.testing.assert_allclose(d["sky_sun_sh"][orders.index(4)], sh4, rtol=1e-6)
    # Wavelet, largest K, weighting none: the K largest-magnitude Haar light terms, the dot product here.
    tw = wavelet.cube_to_wavelet(tpix.reshape(-1, 6, n, n))
    lw = wavelet.cube_to_wavelet(np.moveaxis(cube.reshape(6, n, n, 3), -1, 0))  # (3, 6 N^2)
    keep = np.argsort(-np.linalg.norm(lw, axis=0), kind="stable")[: ks[-1]]
    wk = rel(tw[:, keep] @ lw[:, keep].T)
    np.testing.assert_allclose(d["sky_sun_none"][-1], wk, rtol=1e-3, atol=2e-6)  # relit in float32
    assert wk < sh4  # the all-frequency point: a sun needs more than low-order SH
    for w in ("none", "area", "transport"):
        e = d[f"sky_sun_{w}"]
        assert e[-1] < 0.1 * e[0] and np.all(np.diff(e) <= 0.05 * e[:-1] + 1e-9), (w, e)


def test_glossy_wavelet_vs_sh_quick_against_a_direct_sum_written_here(tmp_path, capsys):
    """examples/glossy_wavelet_vs_sh.py --quick writes its table, numbers and picture; checked here: its
    reference at a few vertices against a direct sum written in this test (own shadow rays through Embree,
    the Phong lobe in closed form), its table's errors recomputed from the saved radiances with the highlight
    mask defined here, and the SH glossy error near a Phong 50 highlight falling with the order."""
    import json
    import math

    import numpy as np

    from prtkit import wavelet
    from prtkit.geometry.raycast import RayScene, ray_epsilon

    mod = load("glossy_wavelet_vs_sh")
    assert mod.main(["--out", str(tmp_path), "--quick"]) == 0
    out = capsys.readouterr().out
    assert "SH glossy order 5" in out and "separable wavelet K = 8" in out
    assert (tmp_path / "glossy_wavelet_vs_sh_highlight.png").stat().st_size > 10_000
    doc = json.loads((tmp_path / "glossy_wavelet_vs_sh.json").read_text())
    d = np.load(tmp_path / "glossy_wavelet_vs_sh.npz")
    pos, nrm, faces, cube = d["positions"], d["normals"], d["faces"], d["cube"]
    n = cube.shape[1]
    eye = np.asarray(doc["meta"]["eyes"][0])

    # The reference at a few vertices: sum over 2 x 2 sub-texels of light x visibility x BRDF x solid angle.
    dirs, omega = wavelet.supersample(n, 2)
    dirs, omega = dirs.reshape(-1, 3), omega.reshape(-1)
    light = np.repeat(cube.reshape(-1, 3), 4, axis=0)
    scene = RayScene(pos, faces)
    eps = ray_epsilon(float(np.linalg.norm(np.ptp(pos, axis=0))))
    for v in np.linspace(0, len(pos) - 1, 7).astype(int):
        up = dirs @ nrm[v] > 0
        o = np.repeat((pos[v] + eps * nrm[v])[None], int(up.sum()), 0).astype(np.float32)
        seen = ~scene.occluded(o, dirs[up].astype(np.float32))
        view = (eye - pos[v]) / np.linalg.norm(eye - pos[v])
        r = 2 * np.dot(nrm[v], view) * nrm[v] - view
        w = dirs[up][seen]
        brdf = 0.3 / math.pi * (w @ nrm[v]) + 0.7 * 51 / (2 * math.pi) * np.maximum(w @ r, 0.0) ** 50
        np.testing.assert_allclose(d["ref_50_0"][v], (brdf * omega[up][seen]) @ light[up][seen], rtol=1e-9)

    def rel(b, ref, m):
        return np.sqrt(np.sum((b[m] - ref[m]) ** 2) / np.sum(ref[m] ** 2))

    rows = {(r["method"], str(r["terms"])): r["err"] for r in doc["rows"]}
    for key, prefix in (
        (("SH glossy order 6", "36"), "sh_6"),
        (("separable wavelet K = 4", "200 x 4"), "wavelet_4_200"),
    ):
        for e in ("50", "200"):
            hl, al = [], []
            for i in range(3):
                ref, b = d[f"ref_{e}_{i}"], d[f"{prefix}_{e}_{i}"]
                lum = ref.mean(1)
                hl.append(rel(b, ref, lum > 0.5 * lum.max()))
                al.append(rel(b, ref, np.ones(len(ref), bool)))
            got = rows[key][e]
            np.testing.assert_allclose([got["highlight"], got["overall"]], [np.mean(hl), np.mean(al)], rtol=1e-9)
    hl50 = [rows[(f"SH glossy order {o}", str(o * o))]["50"]["highlight"] for o in (5, 6, 7)]
    assert hl50[0] > hl50[1] > hl50[2], hl50
