"""Resource limits checked before anything is allocated (docs/limits.md).

A file's header can claim any size; prtkit compares every claim with the bytes
actually present and with these limits *before* it allocates, so a 1 KB file
cannot ask for 10 GB.  Each limit is set by an environment variable (read at
the time of the check, so a test or a long-running process can change it):

=====================  ==========================  ===============================================
name                   variable                    default
=====================  ==========================  ===============================================
``image_pixels``       ``PRTKIT_MAX_IMAGE_PIXELS``  2**26 (an 8192 x 8192 image; 11585 x 5792 equirect)
``array_bytes``        ``PRTKIT_MAX_ARRAY_BYTES``   2**32 (4 GiB: one array decoded from a file)
``mesh_elements``      ``PRTKIT_MAX_MESH_ELEMENTS`` 2**27 (vertices, or indices, of one mesh)
``rays``               ``PRTKIT_MAX_RAYS``          2**20 (rays per vertex of a bake)
``json_bytes``         ``PRTKIT_MAX_JSON_BYTES``    2**26 (a light JSON or a glTF's JSON chunk)
=====================  ==========================  ===============================================
"""

from __future__ import annotations

import os

from .errors import InputError, PrtkitError

#: name -> (default, environment variable, what it counts)
LIMITS: dict[str, tuple[int, str, str]] = {
    "image_pixels": (1 << 26, "PRTKIT_MAX_IMAGE_PIXELS", "pixels"),
    "array_bytes": (1 << 32, "PRTKIT_MAX_ARRAY_BYTES", "bytes"),
    "mesh_elements": (1 << 27, "PRTKIT_MAX_MESH_ELEMENTS", "elements"),
    "rays": (1 << 20, "PRTKIT_MAX_RAYS", "rays per vertex"),
    "json_bytes": (1 << 26, "PRTKIT_MAX_JSON_BYTES", "bytes"),
}


def limit(name: str) -> int:
    """The current value of limit ``name`` (its environment variable, else the default)."""
    default, var, _ = LIMITS[name]
    text = os.environ.get(var)
    if text is None or not text.strip():
        return default
    try:
        value = int(float(text))
    except ValueError:
        raise PrtkitError(f"${var}: expected a positive integer, got {text!r}") from None
    if value < 1:
        raise PrtkitError(f"${var}: expected a positive integer, got {text!r}")
    return value


def check_limit(name: str, value: int, what: str, path=None) -> int:
    """Raise (InputError naming ``path``, else PrtkitError) when ``value`` exceeds limit ``name``.

    ``what`` says what is counted, e.g. ``"image of 12000 x 6000"``.  Returns ``value``.
    """
    cap = limit(name)
    if value > cap:
        _, var, unit = LIMITS[name]
        msg = f"{what} is {value:,} {unit}, over the limit of {cap:,} (set {var} to allow more)"
        raise InputError(path, msg) if path is not None else PrtkitError(msg)
    return value
