"""Progress reporting for long work: a bar with rate and ETA on a terminal, silence when piped."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress(total: float, desc: str, unit: str = "it", quiet: bool = False, unit_scale: bool = True):
    """A tqdm bar on stderr, disabled when ``quiet`` or when stderr is not a terminal.

    Use as a context manager and call ``.update(n)``; rate (e.g. rays/s) and
    ETA come from tqdm.
    """
    disable = quiet or not sys.stderr.isatty()
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        unit_scale=unit_scale,
        disable=disable,
        file=sys.stderr,
        dynamic_ncols=True,
        leave=False,
    )
