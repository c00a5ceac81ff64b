"""``prtkit compress`` shows a bar over CPCA iterations (the bunny takes seconds), quiet with -q; the
library's on_iteration hook is called once per refit and does not change the result."""

from __future__ import annotations

import numpy as np

from prtkit.cli import main
from prtkit.compress import compress_transfer
from prtkit.kinds.registry import load_bake
from small_bakes import small_bake


def test_on_iteration_counts_refits_and_changes_nothing():
    rng = np.random.default_rng(3)
    t = rng.normal(size=(300, 1, 9))
    calls = []
    a = compress_transfer(t, 4, 2, iterations=7, seed=1, on_iteration=lambda: calls.append(1))
    b = compress_transfer(t, 4, 2, iterations=7, seed=1)
    assert len(calls) == a.info["iterations"] <= 7 and len(calls) >= 1
    assert np.array_equal(a.labels, b.labels) and np.array_equal(a.weights, b.weights)


def test_compress_cli_goes_through_a_progress_bar(tmp_path, capsys, monkeypatch):
    import prtkit.progress as progress

    bars = []

    def recording(total, desc, unit="it", quiet=False, unit_scale=True):
        bar = progress.SilentBar(total)
        bars.append((desc, quiet, bar))
        return bar

    monkeypatch.setattr(progress, "progress", recording)
    bake = small_bake(tmp_path / "b.glb", order=3, channels=3)
    for quiet in (False, True):
        out = tmp_path / f"c{quiet}.npz"
        args = ["compress", str(bake), "-o", str(out), "--clusters", "2", "--pca", "2", "--iterations", "5"]
        assert main(args + (["-q"] if quiet else [])) == 0
        desc, was_quiet, bar = bars[-1]
        assert "CPCA" in desc and was_quiet is quiet and bar.total == 5
        assert 1 <= bar.n == load_bake(out).meta["compression"]["iterations"] <= 5
    capsys.readouterr()
