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
``render_pixels``      ``PRTKIT_MAX_RENDER_PIXELS`` 2**24 (a 4096 x 4096 rendered image)
``bake_bytes``         ``PRTKIT_MAX_BAKE_BYTES``    2**32 (4 GiB: a bake's working memory, estimated
                                                    from its options: texture size, refinement levels,
                                                    a glossy bake's order)
=====================  ==========================  ===============================================

Sizes that follow from options (``render --size``, ``bake --texture SIZE``, each level of ``bake
--adaptive``) are checked like sizes claimed by files; the working memory of a bake also against what the
process's address-space limit (``ulimit -v``, RLIMIT_AS) leaves (:func:`memory_problem`).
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
    "render_pixels": (1 << 24, "PRTKIT_MAX_RENDER_PIXELS", "pixels"),
    "bake_bytes": (1 << 32, "PRTKIT_MAX_BAKE_BYTES", "bytes"),
}


def limit(name: str) -> int:
    """The current value of limit ``name`` (its environment variable, else the default).

    Examples
    --------
    The environment variable, read at each call, wins over the default.

    >>> import os
    >>> from unittest import mock
    >>> from prtkit.limits import limit
    >>> with mock.patch.dict(os.environ, {"PRTKIT_MAX_RAYS": ""}):
    ...     limit("rays") == 2**20
    True
    >>> with mock.patch.dict(os.environ, {"PRTKIT_MAX_RAYS": "1e3"}):
    ...     limit("rays")
    1000
    >>> with mock.patch.dict(os.environ, {"PRTKIT_MAX_RAYS": "lots"}):
    ...     limit("rays")
    Traceback (most recent call last):
    ...
    prtkit.errors.PrtkitError: $PRTKIT_MAX_RAYS: expected a positive integer, got 'lots'
    """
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

    Examples
    --------
    >>> from prtkit.limits import check_limit
    >>> check_limit("rays", 256, "256 rays")
    256
    >>> check_limit("rays", 2**21, "the bake's rays", path="b.npz")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.InputError: b.npz: the bake's rays is 2,097,152 rays per vertex, over the limit of 1,048,576 (...)
    """
    cap = limit(name)
    if value > cap:
        _, var, unit = LIMITS[name]
        msg = f"{what} is {value:,} {unit}, over the limit of {cap:,} (set {var} to allow more)"
        raise InputError(path, msg) if path is not None else PrtkitError(msg)
    return value


def address_space_left() -> int | None:
    """Bytes this process may still map under its address-space limit (RLIMIT_AS, ``ulimit -v``): the
    soft limit less the current size (``VmSize`` of /proc/self/status); None when there is no limit or it
    cannot be read (not Linux).

    Examples
    --------
    Without ``ulimit -v`` there is no limit to report.

    >>> import resource
    >>> from prtkit.limits import address_space_left
    >>> soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    >>> address_space_left() is None if soft == resource.RLIM_INFINITY else address_space_left() >= 0
    True
    """
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft == resource.RLIM_INFINITY or soft < 0:
            return None
        with open("/proc/self/status") as f:
            size = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))
    except (ImportError, OSError, ValueError, StopIteration):
        return None
    return max(0, soft - size)


def _gb(n: int) -> str:
    return f"{n / 1e9:.3g} GB"


def memory_problem(need: int, what: str) -> str | None:
    """Why ``what`` cannot have the ``need`` bytes of working memory it is estimated to take (None: it can).

    ``need`` is compared with the limit ``bake_bytes`` and with the address space the process has left
    under its RLIMIT_AS (:func:`address_space_left`).  The text says which, and how to allow more.

    Examples
    --------
    >>> from prtkit.limits import memory_problem
    >>> memory_problem(1000, "a bake") is None
    True
    >>> print(memory_problem(2**33, "this bake"))
    this bake needs about 8.59 GB, over the limit of 4.29 GB (set PRTKIT_MAX_BAKE_BYTES to allow more)
    """
    cap = limit("bake_bytes")
    _, var, _ = LIMITS["bake_bytes"]
    if need > cap:
        return f"{what} needs about {_gb(need)}, over the limit of {_gb(cap)} (set {var} to allow more)"
    left = address_space_left()
    if left is not None and need > left:
        return (
            f"{what} needs about {_gb(need)}, more than the {_gb(left)} of address space this process has "
            "left under its limit (ulimit -v)"
        )
    return None
