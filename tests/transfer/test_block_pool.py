"""The block pool of the bakers (prtkit.transfer.tracing.map_window / run_blocks): order, and how it stops.

The interpreter's exit joins a thread pool's threads, and they run every call
still queued: a pool holding a whole bake's blocks would keep an interrupted
``prtkit bake`` alive for the rest of the bake.  These tests count the calls
that run after an interruption, including one that lands inside the pool's own
shutdown (the CLI re-raises a signal every 0.25 s until main() has it).
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from prtkit.transfer.tracing import map_window, run_blocks


class _Counter:
    def __init__(self, delay: float = 0.0):
        self.calls = 0
        self.delay = delay
        self.lock = threading.Lock()

    def __call__(self, lo, hi):
        time.sleep(self.delay)
        with self.lock:
            self.calls += 1
        return lo * 10 + hi


class _Bar:
    def __init__(self, stop_after: int | None = None):
        self.updates: list[int] = []
        self.stop_after = stop_after

    def update(self, n):
        self.updates.append(n)
        if self.stop_after is not None and len(self.updates) == self.stop_after:
            raise KeyboardInterrupt


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_results_in_order_with_progress(threads):
    blocks = [(i, i + 1 + i % 3) for i in range(50)]
    fn = _Counter()
    bar = _Bar()
    assert run_blocks(fn, blocks, threads, bar, 7) == [lo * 10 + hi for lo, hi in blocks]
    assert bar.updates == [(hi - lo) * 7 for lo, hi in blocks]
    assert fn.calls == len(blocks)


def test_empty_and_bad_threads():
    assert list(map_window(lambda a: a, [], 2)) == []
    assert list(map_window(lambda a: a * 2, [(1,), (2,)], 0)) == [2, 4]  # threads < 1 -> 1


def test_interrupt_in_consumer_runs_only_the_window():
    fn = _Counter(delay=0.002)
    with pytest.raises(KeyboardInterrupt):
        run_blocks(fn, [(i, i + 1) for i in range(2000)], 2, _Bar(stop_after=3), 1)
    time.sleep(0.2)
    assert fn.calls <= 3 + 2 * 2 + 2  # consumed, the window, and the two that were running


def test_interrupt_inside_shutdown_leaves_nothing_queued(monkeypatch):
    real = ThreadPoolExecutor.shutdown
    hit = []

    def shutdown(self, wait=True, *, cancel_futures=False):
        # The re-raised signal lands as the pool starts shutting down: none of its work is done.
        hit.append(1)
        monkeypatch.setattr(ThreadPoolExecutor, "shutdown", real)
        raise KeyboardInterrupt

    monkeypatch.setattr(ThreadPoolExecutor, "shutdown", shutdown)
    fn = _Counter(delay=0.002)
    with pytest.raises(KeyboardInterrupt):
        run_blocks(fn, [(i, i + 1) for i in range(2000)], 2, _Bar(stop_after=3), 1)
    assert hit
    time.sleep(0.3)  # a pool with the 2000 blocks queued would have run ~300 by now
    settled = fn.calls
    assert settled <= 3 + 2 * 2 + 2
    time.sleep(0.1)
    assert fn.calls == settled
