"""The prtkit command itself: --help, --version, negative number lists."""

import subprocess
import sys

from prtkit import __version__
from prtkit.cli import _join_negative_values, main


def test_version_and_help():
    r = subprocess.run([sys.executable, "-m", "prtkit", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"prtkit {__version__}"
    r = subprocess.run([sys.executable, "-m", "prtkit", "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    for cmd in ("bake", "light", "relight", "render", "compress", "info", "view"):
        assert cmd in r.stdout


def test_negative_lists_need_no_equals_sign(tmp_path, capsys):
    assert _join_negative_values(["light", "--rotate", "-90,0,0", "-o", "x"]) == [
        "light",
        "--rotate=-90,0,0",
        "-o",
        "x",
    ]
    assert _join_negative_values(["--sun", "-1,-2,0.5"]) == ["--sun=-1,-2,0.5"]
    assert _join_negative_values(["-o", "-x.json"]) == ["-o", "-x.json"]  # not a number list: untouched
    assert main(["light", "--sun", "-1,1,0", "--order", "2", "-o", str(tmp_path / "s.json")]) == 0


def test_unknown_command_exits_2(capsys):
    try:
        main(["frobnicate"])
    except SystemExit as exc:
        assert exc.code == 2
    assert "invalid choice" in capsys.readouterr().err
