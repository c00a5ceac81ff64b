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
everything and raises a one-line :class:`InputError` naming the file: a file
over the limit ``json_bytes`` (docs/limits.md) is refused before it is read,
JSON nested too deeply for the parser is refused, and so is any coefficient
that is not finite or whose magnitude exceeds :data:`MAX_COEFFICIENT`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_write_bytes
from ..limits import check_limit, limit
from ..sh import MAX_ORDER, order_of

FORMAT = "prtkit-light"
VERSION = 1
#: The SH convention string every light file must carry (docs/conventions.md).
CONVENTION = "prtkit-sh-v1: real orthonormal, k=l(l+1)+m, no Condon-Shortley phase, +Y polar axis, glTF frame"
#: Largest coefficient magnitude a light may hold.  The sun's radiance is about 2e9 (W sr^-1 m^-2,
#: or cd m^-2), so anything near 1e30 is a corrupt file; it would also overflow float32 (3.4e38)
#: once multiplied by transfer coefficients and summed in the renderers.
MAX_COEFFICIENT = 1e30


def save_light(path, coeffs, source: dict | None = None) -> None:
    """Write coefficients (order**2, 3) to ``path`` as a prtkit light JSON, atomically.

    Examples
    --------
    The file round-trips bit for bit.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.lights import directional, load_light, save_light
    >>> L = directional([0.0, 1.0, 0.0], order=3)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "light.json")
    ...     save_light(path, L, source={"kind": "directional"})
    ...     back = load_light(path, order=3)
    >>> bool(np.array_equal(back, L))
    True
    """
    c = np.asarray(coeffs, dtype=float)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"coeffs: expected shape (order**2, 3), got {c.shape}")
    try:
        order = order_of(c.shape[0])
    except ValueError:
        raise ValueError(f"coeffs: {c.shape[0]} rows is not order**2 for any order") from None
    if not np.all(np.isfinite(c)):
        raise ValueError("coeffs: contains NaN or Inf")
    if np.abs(c).max() > MAX_COEFFICIENT:
        raise ValueError(f"coeffs: a magnitude of {np.abs(c).max():.3g} exceeds {MAX_COEFFICIENT:.0e}")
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
    for unreadable, special or oversized (``json_bytes``) files, bad or too
    deeply nested JSON, a missing or wrong ``convention``, a row count that
    is not order**2, non-RGB rows, NaN/Inf values or magnitudes over
    :data:`MAX_COEFFICIENT`.

    Examples
    --------
    A file of another order than the one asked for is refused, naming the file.

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.lights import constant, load_light, save_light
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = os.path.join(d, "light.json")
    ...     save_light(path, constant(1.0, order=2))
    ...     print(load_light(path).shape)
    ...     try:
    ...         load_light(path, order=3)
    ...     except Exception as exc:
    ...         print(type(exc).__name__, str(exc).endswith("order 2 does not match the required order 3"))
    (4, 3)
    InputError True
    """
    p = Path(path)
    if p.exists() and not p.is_file() and not p.is_dir():
        raise InputError(p, "is not a regular file")  # a FIFO would block, a device never end
    try:
        with open(p, "rb") as f:
            # Read one byte past the limit: a file that has it is refused before anything is parsed.
            raw = f.read(limit("json_bytes") + 1)
        check_limit("json_bytes", len(raw), "light file", p)
        text = raw.decode("utf-8")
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
    except RecursionError:
        raise InputError(p, "not a light file: JSON nested too deeply") from None
    except ValueError as exc:  # e.g. an integer with more digits than Python converts
        raise InputError(p, f"not valid JSON ({str(exc).splitlines()[0][:80]})") from None
    if not isinstance(doc, dict):
        raise InputError(p, "expected a JSON object at the top level")
    if doc.get("format", FORMAT) != FORMAT:
        raise InputError(p, f"format is {_shown(doc.get('format'))}, expected {FORMAT!r}")
    conv = doc.get("convention")
    if conv is None:
        raise InputError(p, 'missing "convention" (expected the prtkit-sh-v1 string)')
    if conv != CONVENTION:
        raise InputError(
            p,
            f"convention {_shown(conv, 80)} is not prtkit's: expected exactly {CONVENTION!r} "
            f"(docs/format-light.md); convert the coefficients first",
        )
    n = doc.get("order")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ORDER:
        raise InputError(p, f'"order" must be an integer 1..{MAX_ORDER}, got {_shown(n)}')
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
            raise InputError(p, f"coefficient row {i} is not [r, g, b] numbers: {_shown(r)}")
        # Before float(): a huge JSON integer would raise OverflowError, 1e400 would become inf.
        if not all(abs(v) <= MAX_COEFFICIENT for v in r):
            raise InputError(p, f"coefficient row {i} is not finite or exceeds {MAX_COEFFICIENT:.0e} in magnitude")
    c = np.asarray(rows, dtype=float)
    if order is not None and order != n:
        raise InputError(p, f"order {n} does not match the required order {order}")
    return c


def _shown(v, width: int = 60) -> str:
    """A short repr for messages: a nested container by its type only (its repr could recurse too deep)."""
    flat = isinstance(v, list) and len(v) <= 8 and not any(isinstance(x, (list, dict)) for x in v)
    if isinstance(v, dict) or (isinstance(v, list) and not flat):
        return f"a JSON {'object' if isinstance(v, dict) else 'array'}"
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**30:
        return f"an integer of {len(str(abs(v)))} digits"
    text = json.dumps(v) if flat else repr(v)
    return text if len(text) <= width else text[: width - 3] + "..."


class _BadConstant(ValueError):
    pass


def _reject_constant(name):
    raise _BadConstant(name)


__all__ = ["FORMAT", "VERSION", "CONVENTION", "MAX_COEFFICIENT", "save_light", "load_light"]
