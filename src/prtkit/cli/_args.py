"""Parsing helpers shared by the subcommands (each error names the option)."""

from __future__ import annotations

import argparse

import numpy as np


def floats(n_allowed: tuple[int, ...], name: str):
    """argparse type: comma-separated floats, count in ``n_allowed``."""

    def parse(text: str):
        try:
            vals = [float(x) for x in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected comma-separated numbers, got {text!r}") from None
        if len(vals) not in n_allowed or not all(np.isfinite(vals)):
            want = " or ".join(str(n) for n in n_allowed)
            raise argparse.ArgumentTypeError(f"{name}: expected {want} finite numbers, got {text!r}")
        return vals

    return parse


def positive_int(name: str, lo: int = 1, hi: int | None = None):
    def parse(text: str):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected an integer, got {text!r}") from None
        if v < lo or (hi is not None and v > hi):
            rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
            raise argparse.ArgumentTypeError(f"{name}: must be {rng}, got {v}")
        return v

    return parse
