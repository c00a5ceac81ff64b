"""prtkit started with SIGINT ignored (``nohup``, ``cmd &`` in a non-interactive shell), issue 32.

POSIX: an ignored signal stays ignored across exec, and such a command is
meant to outlive a Ctrl-C at the terminal it came from.  prtkit's CLI keeps
an inherited ignored SIGINT ignored (``prtkit.cli._Signals``), and SIGTERM
still stops it cleanly: exit status 143, one line ``prtkit: terminated``,
nothing written.  These tests start the child with SIGINT ignored
themselves, so they hold wherever pytest was started; the event they wait on
is prtkit's progress bar on a pseudo-terminal (children.py), never a sleep.
"""

from __future__ import annotations

import signal

import children
from prtkit.kinds.registry import load_bake

BUNNY = "assets/meshes/bunny.ply"
BUNNY_VERTICES = 28088


def _assert_sigint_ignored_and_sigterm_caught(proc) -> None:
    status = children.proc_status(proc.pid)
    assert children.signal_mask_has(status["SigIgn"], signal.SIGINT), status["SigIgn"]  # still ignored
    assert children.signal_mask_has(status["SigCgt"], signal.SIGTERM), status["SigCgt"]  # prtkit's handler


def test_an_inherited_ignored_sigint_leaves_the_bake_running_to_its_end(tmp_path):
    out = tmp_path / "b.npz"
    cmd = [*children.PRTKIT, "bake", BUNNY, "-o", out, "--rays", "512", "--order", "2", "--threads", "1"]
    proc, term = children.on_a_terminal(cmd, ignore_sigint=True)
    at = term.wait_for_progress(proc)  # the bake's loop has begun
    _assert_sigint_ignored_and_sigterm_caught(proc)
    proc.send_signal(signal.SIGINT)
    term.wait_for(b"%|", since=at, proc=proc)  # the bar advances after the signal: still baking
    assert proc.wait(timeout=children.DEADLINE_S) == 0, term.text()
    lines = term.text().strip().splitlines()
    assert lines[-1] == f"wrote {out}" and lines[-2].startswith(f"baked {BUNNY_VERTICES} vertices"), lines
    assert not any("interrupted" in line or "Traceback" in line for line in lines), lines
    assert load_bake(out).transfer.shape == (BUNNY_VERTICES, 1, 4)  # the whole bake (order 2: 4 coefficients)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.npz"]  # and no temporary file


def test_sigterm_still_stops_a_bake_started_with_sigint_ignored(tmp_path):
    out = tmp_path / "big.npz"
    proc, term = children.on_a_terminal(
        [*children.PRTKIT, "bake", BUNNY, "-o", out, "--rays", "100000"], ignore_sigint=True
    )
    at = term.wait_for_progress(proc)
    _assert_sigint_ignored_and_sigterm_caught(proc)
    proc.send_signal(signal.SIGINT)  # ignored ...
    term.wait_for(b"%|", since=at, proc=proc)  # ... the bake goes on
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 143, term.text()
    assert term.text().strip().splitlines() == ["prtkit: terminated"]  # one line, no traceback
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file
