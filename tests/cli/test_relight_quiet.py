"""``prtkit relight -q`` / ``--quiet``: the same output file, nothing on stderr; without it one summary line.

The bake is the small octahedron of tests/small_bakes.py (random transfer, no ray casting) written as .npz and
.glb; the radiance the summary line reports is checked against T . L computed here with einsum.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hostile import run_prtkit
from prtkit.cli import main
from prtkit.kinds.registry import load_bake, save_bake
from prtkit.lights.io import save_light
from small_bakes import small_bake


@pytest.fixture
def bake_and_light(tmp_path):
    """An order-3 RGB octahedron bake (.npz) and an order-3 RGB light JSON, with the radiance T . L they give."""
    bake = load_bake(small_bake(tmp_path / "oct.glb", order=3, channels=3))
    save_bake(tmp_path / "b.npz", bake)
    light = np.zeros((9, 3))
    light[0] = 2 * math.sqrt(math.pi)  # constant radiance 1
    light[2] = [0.5, 0.2, 0.1]
    save_light(tmp_path / "l.json", light)
    want = np.einsum("vck,kc->vc", bake.transfer.astype(np.float64), light)
    return tmp_path / "b.npz", tmp_path / "l.json", want


def relight(args, capsys) -> tuple[int, str]:
    rc = main(["relight", *[str(a) for a in args]])
    out, err = capsys.readouterr()
    assert out == ""
    return rc, err


@pytest.mark.parametrize("suffix", [".npz", ".ply", ".glb"])
@pytest.mark.parametrize("flag", ["-q", "--quiet"])
def test_quiet_prints_nothing_and_writes_the_same_file(bake_and_light, tmp_path, capsys, suffix, flag):
    bake, light, want = bake_and_light
    loud, quiet = tmp_path / f"loud{suffix}", tmp_path / f"quiet{suffix}"
    rc, err = relight([bake, "--light", light, "-o", loud], capsys)
    assert rc == 0
    means = ", ".join(f"{x:.3g}" for x in want.mean(0))
    assert err == f"wrote {loud} (6 vertices, mean radiance {means})\n"
    rc, err = relight([bake, "--light", light, flag, "-o", quiet], capsys)
    assert rc == 0 and err == ""
    assert quiet.read_bytes() == loud.read_bytes()
    if suffix == ".npz":
        np.testing.assert_allclose(np.load(quiet)["radiance"], want, rtol=1e-5, atol=1e-6)


def test_quiet_still_reports_errors(bake_and_light, tmp_path, capsys):
    bake, _, _ = bake_and_light
    light4 = tmp_path / "l4.json"
    save_light(light4, np.zeros((16, 3)))  # order 4 against an order-3 bake
    rc, err = relight([bake, "--light", light4, "-q", "-o", tmp_path / "o.npz"], capsys)
    assert rc != 0 and err.startswith("prtkit: error:") and err.count("\n") == 1
    assert not (tmp_path / "o.npz").exists()


def test_quiet_in_a_child_process(bake_and_light, tmp_path):
    """As a user runs it (``python -m prtkit``): the real stderr is empty with -q."""
    bake, light, want = bake_and_light
    r = run_prtkit(["relight", bake, "--light", light, "-q", "-o", tmp_path / "r.npz"])
    assert r.returncode == 0 and r.stderr == "" and r.stdout == ""
    np.testing.assert_allclose(np.load(tmp_path / "r.npz")["radiance"], want, rtol=1e-5, atol=1e-6)


def test_quiet_texture_and_ldprt_relights(tmp_path, capsys):
    # The two other relight paths (texture-space bakes and LDPRT fits) print their own summary lines.
    import trimesh

    from prtkit.kinds.texture.model import load_texture_npz

    trimesh.creation.icosphere(subdivisions=1).export(tmp_path / "ico.ply")
    fast = ["--rays", "16", "--order", "2", "--seed", "0", "--threads", "1", "--quiet"]
    assert (
        main([str(a) for a in ["bake", tmp_path / "ico.ply", "--texture", "16", "-o", tmp_path / "t.npz", *fast]]) == 0
    )
    assert main([str(a) for a in ["bake", tmp_path / "ico.ply", "-o", tmp_path / "v.npz", *fast]]) == 0
    assert main([str(a) for a in ["ldprt", tmp_path / "v.npz", "-o", tmp_path / "l.npz", "--lobes", "1", "-q"]]) == 0
    light = np.zeros((4, 3))
    light[0] = 2 * math.sqrt(math.pi)
    save_light(tmp_path / "l4.json", light)
    capsys.readouterr()
    for bake in ("t.npz", "l.npz"):
        rc, err = relight([tmp_path / bake, "--light", tmp_path / "l4.json", "-o", tmp_path / f"loud_{bake}"], capsys)
        assert rc == 0 and err.startswith("wrote ") and len(err.splitlines()) == 1, err
        rc, err = relight(
            [tmp_path / bake, "--light", tmp_path / "l4.json", "-q", "-o", tmp_path / f"q_{bake}"], capsys
        )
        assert rc == 0 and err == ""
        with np.load(tmp_path / f"loud_{bake}") as a, np.load(tmp_path / f"q_{bake}") as b:
            assert np.array_equal(a["radiance"], b["radiance"])
    # The texture radiance is T . L of the bake's texels (constant light: T_0 * 2 sqrt(pi)).
    tex = load_texture_npz(tmp_path / "t.npz")
    with np.load(tmp_path / "q_t.npz") as z:
        np.testing.assert_allclose(z["radiance"][:, 0], tex.transfer[:, 0, 0] * 2 * math.sqrt(math.pi), rtol=1e-5)
