"""Progress reporting for long work: a bar with rate and ETA on a terminal, silence when piped."""

from __future__ import annotations

import contextlib
import sys


class SilentBar:
    """What a disabled bar does: counts and nothing else (no tqdm import: it costs start-up).

    Has the tqdm methods prtkit uses: ``update``, ``set_postfix_str``, ``external_write_mode``,
    ``close``, and works as a context manager.

    Examples
    --------
    >>> from prtkit.progress import SilentBar
    >>> with SilentBar(10) as bar:
    ...     bar.update(3)
    ...     bar.update()
    >>> bar.n, bar.total
    (4.0, 10)
    """

    def __init__(self, total: float = 0) -> None:
        self.total = total
        self.n = 0.0

    def __enter__(self) -> SilentBar:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def update(self, n: float = 1) -> None:
        self.n += n

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        return None

    @staticmethod
    @contextlib.contextmanager
    def external_write_mode(file=None, nolock: bool = False):
        yield

    def close(self) -> None:
        return None


def progress(total: float, desc: str, unit: str = "it", quiet: bool = False, unit_scale: bool = True):
    """A tqdm bar on stderr, disabled when ``quiet`` or when stderr is not a terminal.

    Use as a context manager and call ``.update(n)``; rate (e.g. rays/s) and
    ETA come from tqdm.  A disabled bar is a :class:`SilentBar` (tqdm is not imported).

    Examples
    --------
    Quiet (or with stderr not a terminal) the bar is a :class:`SilentBar`: no output, no tqdm import.

    >>> from prtkit.progress import SilentBar, progress
    >>> with progress(100, "rays", quiet=True) as bar:
    ...     bar.update(50)
    >>> isinstance(bar, SilentBar), bar.n
    (True, 50.0)
    """
    if quiet or not sys.stderr.isatty():
        return SilentBar(total)
    from tqdm import tqdm

    try:
        return tqdm(
            total=total,
            desc=desc,
            unit=unit,
            unit_scale=unit_scale,
            disable=False,
            file=sys.stderr,
            dynamic_ncols=True,
            leave=False,
        )
    except BaseException:
        # Ctrl-C inside tqdm's first draw: no ``with`` block runs to close the bar, so erase its line here
        # (else "prtkit: interrupted" lands at the end of a half-drawn bar).
        sys.stderr.write("\r\x1b[K")
        sys.stderr.flush()
        raise
