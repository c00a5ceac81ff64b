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
