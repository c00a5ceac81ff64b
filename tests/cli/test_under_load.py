"""The signal tests' core scenario with every core busy (issue 32): their waits are events, not sleeps.

Two CPU-burning children (both cores of the 2-core machine of the issue)
are started by the test itself and killed when it ends; while they burn, a
bake is interrupted as a user would do it, once its progress bar advances,
and must end as on a quiet machine: exit status 130, one line
``prtkit: interrupted``, nothing written.  A load only moves the
moment the bake is at when it stops, never the outcome.
"""

from __future__ import annotations

import signal
import sys
import time

import children

BUNNY = "assets/meshes/bunny.ply"
BURNERS = 2
BURN = "import time\nwhile time.monotonic() < %r:\n    pass\n"  # a busy loop that ends by itself, in case


def test_ctrl_c_stops_a_bake_cleanly_with_every_core_busy(tmp_path):
    until = time.monotonic() + 120  # CLOCK_MONOTONIC is system-wide: the burners stop by then at the latest
    burners = [children.start([sys.executable, "-c", BURN % until]) for _ in range(BURNERS)]
    out = tmp_path / "big.npz"
    proc, term = children.on_a_terminal([*children.PRTKIT, "bake", BUNNY, "-o", out, "--rays", "100000"])
    term.wait_for_progress(proc)  # however long the imports and the load take under the load
    assert all(b.poll() is None for b in burners)  # the cores were busy all along
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=children.DEADLINE_S) == 130, term.text()
    assert term.text().strip().splitlines() == ["prtkit: interrupted"]  # one line, no traceback
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file
