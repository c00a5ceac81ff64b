"""The JSON light file (docs/format-light.md): save_light / load_light.

A light file holds SH radiance coefficients in prtkit's convention:

    {
      "format": "prtkit-light",
      "version": 1,
      "order": 3,
      "convention": "<CONVENTION>",
      "units": "radiance",
      "coefficients": [[r, g, b], ...],      # order**2 rows, index k = l(l+1)+m
      "source": {...}                        # optional, free-form provenance
    }

Writing is atomic; floats are written with Python's shortest round-trip
repr, so load_light(save_light(c)) == c bit for bit.  Loading checks
everything and raises a one-line :class:`InputError` naming the file.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_write_bytes
from ..sh import MAX_ORDER

FORMAT = "prtkit-light"
VERSION = 1
#: The SH convention string every light file must carry (docs/conventions.md).
CONVENTION = "prtkit-sh-v1: real orthonormal, k=l(l+1)+m, no Condon-Shortley phase, +Y polar axis, glTF frame"


def save_light(path, coeffs, source: dict | None = None) -> None:
    """Write coefficients (order**2, 3) to ``path`` as a prtkit light JSON, atomically."""
    c = np.asarray(coeffs, dtype=float)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"coeffs: expected shape (order**2, 3), got {c.shape}")
    order = int(round(math.sqrt(c.shape[0])))
    if order < 1 or order * order != c.shape[0]:
        raise ValueError(f"coeffs: {c.shape[0]} rows is not order**2 for any order")
    if not np.all(np.isfinite(c)):
        raise ValueError("coeffs: contains NaN or Inf")
    doc: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "order": order,
        "convention": CONVENTION,
        "units": "radiance",
        "coefficients": [[float(v) for v in row] for row in c],
    }
    if source:
        doc["source"] = source
    rows = ",\n    ".join(json.dumps(r) for r in doc.pop("coefficients"))
    head = json.dumps(doc, indent=2)[:-2]  # drop the closing "\n}" to append the rows compactly
    text = f'{head},\n  "coefficients": [\n    {rows}\n  ]\n}}\n'
    atomic_write_bytes(path, text.encode("utf-8"))


def load_light(path, order: int | None = None) -> np.ndarray:
    """Read a prtkit light JSON; returns (order**2, 3) float64.

    ``order``, if given, must match the file's.  Raises :class:`InputError`
    for unreadable files, bad JSON, a missing or wrong ``convention``, a
    row count that is not order**2, non-RGB rows, or NaN/Inf values.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(p, "no such file") from None
    except IsADirectoryError:
        raise InputError(p, "is a directory, not a light file") from None
    except UnicodeDecodeError:
        raise InputError(p, "not a text (UTF-8) file") from None
    except OSError as exc:
        raise InputError(p, f"cannot read: {exc.strerror or exc}") from None
    try:
        # NaN / Infinity are not JSON; reject them instead of letting Python accept them.
        doc = json.loads(text, parse_constant=_reject_constant)
    except _BadConstant as exc:
        raise InputError(p, f"coefficients contain {exc.args[0]} (NaN/Inf are not allowed)") from None
    except json.JSONDecodeError as exc:
        raise InputError(p, f"not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    if not isinstance(doc, dict):
        raise InputError(p, "expected a JSON object at the top level")
    if doc.get("format", FORMAT) != FORMAT:
        raise InputError(p, f"format is {doc.get('format')!r}, expected {FORMAT!r}")
    conv = doc.get("convention")
    if conv is None:
        raise InputError(p, 'missing "convention" (expected the prtkit-sh-v1 string)')
    if conv != CONVENTION:
        raise InputError(
            p,
            f"convention {str(conv)[:80]!r} is not prtkit's ({CONVENTION.split(':')[0]}); "
            f"convert the coefficients first",
        )
    n = doc.get("order")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ORDER:
        raise InputError(p, f'"order" must be an integer 1..{MAX_ORDER}, got {n!r}')
    rows = doc.get("coefficients")
    if not isinstance(rows, list):
        raise InputError(p, 'missing "coefficients" (a list of [r, g, b] rows)')
    if len(rows) != n * n:
        raise InputError(p, f"has {len(rows)} coefficient rows but order {n} needs {n * n}")
    for i, r in enumerate(rows):
        if (
            not isinstance(r, list)
            or len(r) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
        ):
            raise InputError(p, f"coefficient row {i} is not [r, g, b] numbers: {json.dumps(r)[:60]}")
    c = np.asarray(rows, dtype=float)
    if not np.all(np.isfinite(c)):
        i = int(np.argwhere(~np.isfinite(c))[0, 0])
        raise InputError(p, f"coefficient row {i} is not finite")
    if order is not None and order != n:
        raise InputError(p, f"order {n} does not match the required order {order}")
    return c


class _BadConstant(ValueError):
    pass


def _reject_constant(name):
    raise _BadConstant(name)


__all__ = ["FORMAT", "VERSION", "CONVENTION", "save_light", "load_light"]
