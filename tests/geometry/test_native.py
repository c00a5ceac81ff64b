"""prtkit.geometry.native.in_child: native work a signal still stops (issue 31: xatlas ignored SIGTERM).

The reference is a C call that does not return to Python for a minute (libc ``sleep`` through ctypes):
called directly, a SIGTERM handler would wait for it; through :func:`in_child` the parent stops at once
and the child is gone.  The test waits on events (a file the child writes, the process's exit), never on
a fixed sleep.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import pytest

import children
from prtkit.geometry.native import in_child

SCRIPT = """
import ctypes, os, signal, sys
from prtkit.geometry.native import in_child

def stop(signum, frame):
    raise KeyboardInterrupt

signal.signal(signal.SIGTERM, stop)

def native(marker):
    with open(marker, "w") as f:
        f.write(str(os.getpid()))
    ctypes.CDLL(None).sleep(60)  # in C: Python's handlers wait until it returns

try:
    in_child(native, sys.argv[1])
except KeyboardInterrupt:
    print("stopped", flush=True)
    sys.exit(143)
"""


def test_a_signal_stops_native_work_in_the_child_at_once(tmp_path):
    marker = tmp_path / "child.pid"
    proc = children.start([sys.executable, "-c", SCRIPT, str(marker)], stdout=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (marker.exists() and marker.read_text()) and time.monotonic() < deadline:
        assert proc.poll() is None
        time.sleep(0.01)
    child = int(marker.read_text())
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=30)  # the C sleep has 60 s to go: an answer now is the parent's own
    assert proc.returncode == 143 and out.strip() == "stopped"
    assert time.monotonic() - t0 < 30
    with pytest.raises(ProcessLookupError):  # killed and reaped, not left sleeping
        os.kill(child, 0)


def _fails():
    raise ValueError("from the child")


def test_results_and_exceptions_come_back():
    assert in_child(math.sqrt, 16.0) == 4.0
    assert in_child(sorted, [3, 1, 2]) == [1, 2, 3]
    with pytest.raises(ValueError, match="from the child"):
        in_child(_fails)


def _die():
    os._exit(9)


def test_a_child_that_dies_is_one_error():
    with pytest.raises(RuntimeError, match="exit status 9"):
        in_child(_die)
