"""The bake / relight / info commands as a user runs them: outputs, one-line errors, no partial files."""

import math

import numpy as np
import pytest
import trimesh

from prtkit.cli import main
from prtkit.kinds.registry import load_bake
from prtkit.lights.io import save_light

BUNNY = "assets/meshes/bunny.ply"


def write_light(path, coeffs):
    save_light(path, np.asarray(coeffs, float))


def run(args, capsys):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_bake_relight_info(tmp_path, capsys):
    rc, _, _ = run(
        [
            "bake",
            BUNNY,
            "-o",
            tmp_path / "b.npz",
            "--rays",
            "16",
            "--order",
            "3",
            "--quiet",
            "--mode",
            "interreflected",
            "--bounces",
            "1",
            "--channels",
            "3",
            "--albedo",
            "0.8,0.6,0.4",
            "--store-all",
        ],
        capsys,
    )
    assert rc == 0
    b = load_bake(tmp_path / "b.npz")
    assert b.transfer.shape == (28088, 3, 9) and set(b.sets) == {"unshadowed", "shadowed", "interreflected"}
    L = np.zeros((9, 3))
    L[0] = 2 * math.sqrt(math.pi)  # constant radiance 1
    L[2] = [0.5, 0.2, 0.1]
    write_light(tmp_path / "l.json", L)
    rc, _, _ = run(["relight", tmp_path / "b.npz", "--light", tmp_path / "l.json", "-o", tmp_path / "r.npz"], capsys)
    assert rc == 0
    rad = np.load(tmp_path / "r.npz")["radiance"]
    assert np.allclose(rad, np.einsum("vck,kc->vc", b.transfer, L), rtol=1e-5, atol=1e-6)
    rc, _, _ = run(["relight", tmp_path / "b.npz", "--light", tmp_path / "l.json", "-o", tmp_path / "r.ply"], capsys)
    ply = trimesh.load(tmp_path / "r.ply", process=False)
    assert rc == 0 and len(ply.vertices) == 28088 and ply.visual.vertex_colors.shape == (28088, 4)
    rc, out, _ = run(["info", tmp_path / "b.npz"], capsys)
    assert rc == 0 and "interreflected" in out and "28088" in out


def test_same_seed_same_bytes(tmp_path, capsys):
    for name in ("a", "b"):
        assert (
            run(
                [
                    "bake",
                    BUNNY,
                    "-o",
                    tmp_path / f"{name}.npz",
                    "--rays",
                    "8",
                    "--order",
                    "2",
                    "--quiet",
                    "--seed",
                    "3",
                ],
                capsys,
            )[0]
            == 0
        )
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


@pytest.mark.parametrize(
    "args,match",
    [
        (["bake", "missing.ply", "-o", "{t}/o.npz"], "missing.ply: no such file"),
        (["bake", BUNNY, "-o", "{t}/o.txt"], "unknown output format"),
        (["bake", BUNNY, "-o", "{t}/nodir/o.npz"], "does not exist"),
        (["bake", BUNNY, "-o", "{t}/o.npz", "--max-distance", "-1"], "--max-distance"),
        (["bake", "{t}/nan.obj", "-o", "{t}/o.npz"], "NaN"),
        (["relight", "{t}/b.npz", "--light", "{t}/l4.json", "-o", "{t}/o.npz"], "--order 2"),
        (["relight", "{t}/b.npz", "--light", "{t}/missing.exr", "-o", "{t}/o.npz"], "no such file"),
        (["relight", "{t}/nan.obj", "--light", "{t}/l4.json", "-o", "{t}/o.npz"], "unknown bake format"),
    ],
)
def test_errors_are_one_line_and_leave_no_output(tmp_path, capsys, args, match):
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    assert main(["bake", BUNNY, "-o", str(tmp_path / "b.npz"), "--rays", "4", "--order", "2", "--quiet"]) == 0
    write_light(tmp_path / "l4.json", np.zeros((16, 3)))
    capsys.readouterr()
    before = set(p.name for p in tmp_path.iterdir())
    rc, _, err = run([a.replace("{t}", str(tmp_path)) for a in args], capsys)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("prtkit: error:") and match in lines[0]
    assert set(p.name for p in tmp_path.iterdir()) == before  # nothing written, no temp files left


def test_bad_option_values_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bake", BUNNY, "-o", "x.npz", "--order", "11"])
    assert exc.value.code == 2
    assert "--order: must be 1..10" in capsys.readouterr().err


def test_ctrl_c_stops_cleanly(tmp_path):
    import signal

    import children

    out = tmp_path / "big.npz"
    # As from a terminal wherever pytest was started (children.start restores SIGINT's default in the
    # child), stderr on a pseudo-terminal so the progress bar shows.  No timing luck: Ctrl-C once the bar
    # advances (the bake's loop has begun); a signal at any later moment must end the same way, so a slow,
    # loaded machine changes only where the bake is when it stops.  The child is killed when the test ends.
    proc, term = children.on_a_terminal([*children.PRTKIT, "bake", BUNNY, "-o", out, "--rays", "100000"])
    term.wait_for_progress(proc)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    err = term.text()  # what the terminal shows in the end (the bar is cleared)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["prtkit: interrupted"]  # one line, no traceback
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file


def test_progress_quiet_when_piped(tmp_path):
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "prtkit", "bake", BUNNY, "-o", str(tmp_path / "b.npz"), "--rays", "32", "--order", "2"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0
    assert "%|" not in r.stderr and "\r" not in r.stderr  # no bar, only the summary lines
    assert "baked 28088 vertices" in r.stderr
