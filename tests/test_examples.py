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
