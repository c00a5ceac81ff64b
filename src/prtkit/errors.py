"""Errors that the CLI reports as one line (no traceback) with a non-zero exit."""

from __future__ import annotations


class PrtkitError(Exception):
    """A user-facing error: bad input file, wrong option, mismatched data.

    The message should name the file or option and the problem, e.g.
    ``"light.json: order 3 does not match the bake's order 4"``.
    """


class InputError(PrtkitError):
    """A file could not be read or holds invalid data."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")
