"""The one place that decides a file's bake kind: the kinds in one sniffing order, and reading or writing any.

:data:`KINDS` lists every kind (:class:`prtkit.kinds.base.BakeKind`) in the order their sniffers are asked;
the first that claims a file owns it.  SH is last: it takes any ``.npz`` or ``.glb`` left and its reader
says what is wrong with it.  Commands call :func:`kind_of` / :func:`load_as` and ask the kind's
capabilities; nothing outside ``prtkit.kinds`` tests a bake's type or sniffs a file.

Examples
--------
>>> [k.name for k in KINDS]
['texture', 'wavelet', 'ldprt', 'dynamic', 'probes', 'wavelet_glossy', 'fields', 'sh']
>>> kind_for_model(kind_named("sh").model).label
'SH bake'
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import InputError
from ..lights.wavelet import is_wavelet_light
from .base import BakeKind
from .dynamic.kind import KIND as DYNAMIC
from .fields.kind import KIND as FIELDS
from .ldprt.kind import KIND as LDPRT
from .probes.kind import KIND as PROBES
from .sh.kind import KIND as SH
from .sh.model import Bake
from .texture.kind import KIND as TEXTURE
from .wavelet.kind import KIND as WAVELET
from .wavelet_glossy.kind import KIND as WAVELET_GLOSSY

#: Every bake kind, in the order their sniffers are asked (SH last: it takes what is left).
KINDS: tuple[BakeKind, ...] = (TEXTURE, WAVELET, LDPRT, DYNAMIC, PROBES, WAVELET_GLOSSY, FIELDS, SH)


def kind_named(name: str) -> BakeKind:
    """The kind called ``name`` (ValueError naming the known ones otherwise).

    Examples
    --------
    >>> kind_named("wavelet").label
    'wavelet bake'
    >>> try:
    ...     kind_named("nope")
    ... except ValueError as exc:
    ...     print(str(exc).replace(", ", " "))
    kind: unknown 'nope' (expected one of texture wavelet ldprt dynamic probes wavelet_glossy fields sh)
    """
    for k in KINDS:
        if k.name == name:
            return k
    raise ValueError(f"kind: unknown {name!r} (expected one of {', '.join(k.name for k in KINDS)})")


def kinds_that(capability: str) -> list[BakeKind]:
    """The kinds that can ``capability``, in the registry's order.

    Examples
    --------
    >>> [k.name for k in kinds_that("animate")], "texture" in [k.name for k in kinds_that("compress")]
    (['ldprt', 'dynamic'], False)
    """
    return [k for k in KINDS if k.can(capability)]


def light_kind(path) -> str | None:
    """``"wavelet"`` for a wavelet light ``.npz``, ``"sh"`` for a light ``.json``, None for anything else.

    Examples
    --------
    >>> light_kind("sky.json"), light_kind("missing.npz")
    ('sh', None)
    """
    p = Path(path)
    if p.suffix.lower() == ".json":
        return "sh"
    return "wavelet" if p.is_file() and is_wavelet_light(p) else None


def _checked(path) -> Path:
    p = Path(path)
    if not p.exists():
        raise InputError(p, "no such file")
    if not p.is_file():
        raise InputError(p, "is not a regular file")
    if light_kind(p) == "wavelet":  # it has a basis and a cube size too: say what it is, not what it lacks
        raise InputError(p, "is a wavelet light, not a bake; give it as the light")
    return p


def kind_of(path) -> BakeKind:
    """The kind of the bake file ``path``; one-line InputError for a missing file, a light or another suffix.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_bake(os.path.join(d, "tri.glb"), b)
    ...     name = kind_of(os.path.join(d, "tri.glb")).name
    ...     try:
    ...         kind_of(os.path.join(d, "none.npz"))
    ...     except InputError as exc:
    ...         missing = str(exc).endswith("none.npz: no such file")
    >>> name, missing
    ('sh', True)
    """
    p = _checked(path)
    for k in KINDS:
        if k.sniff(p):
            return k
    raise InputError(p, f"unknown bake format {p.suffix.lower()!r} (expected .npz or .glb)")


def kind_for_model(model: type) -> BakeKind:
    """The kind whose model class is ``model`` (ValueError otherwise).

    Examples
    --------
    >>> kind_for_model(Bake).name
    'sh'
    >>> kind_for_model(dict)
    Traceback (most recent call last):
    ...
    ValueError: bake: dict is not a bake model of any kind
    """
    for k in KINDS:
        if k.model is model:
            return k
    raise ValueError(f"bake: {model.__name__} is not a bake model of any kind")


def kind_for(bake: Any) -> BakeKind:
    """The kind of an in-memory bake (by its model class).

    Examples
    --------
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> kind_for(b).label
    'SH bake'
    """
    return kind_for_model(type(bake))


def load_any(path) -> Any:
    """Read a bake of any kind (its kind's reader).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> t = np.arange(12, dtype=np.float32).reshape(3, 1, 4)
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_bake(os.path.join(d, "tri.npz"), b)
    ...     back = load_any(os.path.join(d, "tri.npz"))
    >>> type(back).__name__, np.array_equal(back.transfer, t), back.mode
    ('Bake', True, 'unshadowed')
    """
    p = Path(path)
    return kind_of(p).load(p)


def load_as(path, capability: str, what: str) -> tuple[BakeKind, Any]:
    """(kind, bake) of ``path`` when its kind can ``capability``; else one line naming the kind and ``what``
    the command takes (``"compress takes SH bakes"``).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = os.path.join(d, "tri.npz")
    ...     save_bake(f, b)
    ...     k, back = load_as(f, "compress", "compress takes SH bakes")
    ...     try:
    ...         load_as(f, "animate", "play takes animated bakes")
    ...     except InputError as exc:
    ...         refused = "tri.npz: is an SH bake; play takes animated bakes" in str(exc)
    >>> k.name, back.n_vertices, refused
    ('sh', 3, True)
    """
    p = Path(path)
    k = kind_of(p)
    k.require(capability, p, what)
    return k, k.load(p)


def describe(path) -> dict:
    """What ``prtkit info`` prints for a bake file of any kind.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_bake(os.path.join(d, "tri.npz"), b)
    ...     info = describe(os.path.join(d, "tri.npz"))
    >>> info["vertices"], info["faces"], info["order"], info["mode"]
    (3, 1, 2, 'unshadowed')
    """
    k = kind_of(path)
    return k.describe(Path(path), k.load(Path(path)))


def save_bake(path, bake: Any, **options) -> None:
    """Write ``bake`` of any kind as .npz or .glb (by suffix), atomically; ``options`` go to its kind's writer
    (an SH bake's ``glb_bits``).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> t = np.full((3, 1, 4), 0.5, np.float32)
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_bake(os.path.join(d, "tri.glb"), b, glb_bits=32)
    ...     back = load_any(os.path.join(d, "tri.glb"))
    >>> np.array_equal(back.transfer, t), back.faces.tolist()
    (True, [[0, 1, 2]])
    """
    k = kind_for(bake)
    if k.save is None:
        raise ValueError(f"bake: a {k.label} is written by its command, not by save_bake")
    k.save(path, bake, **options)


def load_bake(path) -> Bake:
    """Read an SH bake; one line naming the file and its kind for a bake of another kind.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 3, 9)), 3, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_bake(os.path.join(d, "tri.npz"), b)
    ...     back = load_bake(os.path.join(d, "tri.npz"))
    >>> back.order, back.channels, back.transfer.shape
    (3, 3, (3, 3, 9))
    """
    p = Path(path)
    k = kind_of(p)
    if k is not SH:
        raise InputError(p, f"is a {k.label}; this needs an SH bake (see {k.doc})")
    return SH.load(p)


def load_any_bake(path) -> Any:
    """Read a bake of any kind (the name of prtkit 0.x; :func:`load_any`).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    >>> b = Bake(tri, np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), np.ones((3, 1, 4)), 2, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_bake(os.path.join(d, "tri.npz"), b)
    ...     back = load_any_bake(os.path.join(d, "tri.npz"))
    >>> type(back).__name__, np.array_equal(back.positions, tri)
    ('Bake', True)
    """
    return load_any(path)
