"""The bake-kind protocol: what every kind of bake file tells the registry and the commands about itself.

A kind is a room of its own (``kinds/<name>/``): its model, its files, its bake and its relight.  The
registry (:mod:`prtkit.kinds.registry`) holds one :class:`BakeKind` per kind in one sniffing order and
is the only place that decides which kind a file is; commands ask a kind's :attr:`BakeKind.capabilities`
instead of testing its type (pbrt-v4's ``Light::Create``: one place turns a name into a type).

Examples
--------
>>> from prtkit.kinds import kind_named
>>> k = kind_named("wavelet")
>>> k.label, "relight" in k.capabilities, "compress" in k.capabilities
('wavelet bake', True, False)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError, ParameterError

#: What a command may ask of a kind.  ``relight``: ``prtkit relight``; ``render``: ``prtkit render``;
#: ``view``: ``prtkit view``; ``compress``: CPCA (``prtkit compress``); ``ldprt``: fit zonal lobes to it;
#: ``stream``/``resume``/``distributed``: ``prtkit bake --stream/--resume/--scheduler``; ``animate``:
#: skinned or moving playback; ``texture``: transfer per texel; ``scene``: light in a volume, shown with the
#: scene it was baked in (``prtkit view --scene``); ``material``: a material chosen at relight time
#: (``prtkit relight --material``, triple products).
CAPABILITIES = frozenset(
    {"relight", "render", "view", "compress", "ldprt", "stream", "resume", "distributed", "animate", "texture",
     "scene", "material"}
)  # fmt: skip


@dataclass(frozen=True)
class BakeKind:
    """One kind of bake file.

    name : the kind's short name (``"sh"``, ``"wavelet"``, ``"texture"``, ``"ldprt"``, ``"dynamic"``), its
        folder under ``prtkit/kinds/``.
    label : what one-line messages call a file of this kind (``"wavelet bake"``).
    model : the class :attr:`load` returns (None for a kind read only as a file, the dynamic scene).
    sniff : ``sniff(path) -> bool``; cheap (headers only), never raises for a file of another kind.
    load : ``load(path) -> model``; one-line :class:`~prtkit.errors.InputError` naming the file otherwise.
    save : ``save(path, bake, **options)`` by suffix, atomically; None when only a command writes it.
    describe : ``describe(path, bake) -> dict``, the flat summary ``prtkit info`` prints.
    relight : ``relight(bake, light, **params) -> (V, 3)`` float32 exit radiance per vertex, for a kind relit
        per vertex (None otherwise); ``light`` is a light file or an environment map, which the kind turns
        into a light in its own basis.  ``params`` (``rotate``, ``eye``, ``set_name``, ``terms``,
        ``weighting``) are read by the kind that uses them; one given to a kind that has no use for it is a
        :class:`~prtkit.errors.ParameterError` naming it (pbrt-v4: each type reads its own parameters).
    capabilities : a subset of :data:`CAPABILITIES`.
    derived_from : the kind whose model this one's code builds on (``ldprt`` and ``dynamic`` from ``sh``).
    doc : the page of docs/ that describes it.

    Examples
    --------
    >>> k = BakeKind("toy", "toy bake", None, sniff=bool, load=str, describe=dict, capabilities={"view"})
    >>> k.can("view"), k.can("relight"), k.save is None
    (True, False, True)
    >>> try:
    ...     BakeKind("toy", "toy bake", None, sniff=bool, load=str, describe=dict, capabilities={"fly"})
    ... except ValueError as exc:
    ...     print(str(exc).split(" (")[0])
    capabilities: unknown ['fly']
    """

    name: str
    label: str
    model: type | None
    sniff: Callable[[Path], bool]
    load: Callable[[Path], Any]
    describe: Callable[[Path, Any], dict]
    save: Callable[..., None] | None = None
    relight: Callable[..., Any] | None = None
    capabilities: frozenset[str] = field(default_factory=frozenset)
    derived_from: str | None = None
    doc: str = "docs/format-bake.md"

    def __post_init__(self) -> None:
        unknown = set(self.capabilities) - CAPABILITIES
        if unknown:
            raise ValueError(f"capabilities: unknown {sorted(unknown)} (expected some of {sorted(CAPABILITIES)})")

    def can(self, capability: str) -> bool:
        """Whether this kind supports ``capability`` (one of :data:`CAPABILITIES`).

        Examples
        --------
        >>> from prtkit.kinds import kind_named
        >>> kind_named("sh").can("compress"), kind_named("wavelet").can("compress")
        (True, False)
        """
        if capability not in CAPABILITIES:
            raise ValueError(f"capability: unknown {capability!r} (expected one of {sorted(CAPABILITIES)})")
        return capability in self.capabilities

    def require(self, capability: str, path, what: str) -> None:
        """Refuse ``path`` in one line naming this kind unless it can ``capability``; ``what`` says what was asked,
        e.g. ``"compress takes SH bakes"``.

        Examples
        --------
        >>> from prtkit.kinds import kind_named
        >>> kind_named("sh").require("compress", "b.npz", "compress takes SH bakes")  # it can: nothing happens
        >>> kind_named("wavelet").require("compress", "w.npz", "compress takes SH bakes")
        Traceback (most recent call last):
        ...
        prtkit.errors.InputError: w.npz: is a wavelet bake; compress takes SH bakes (see docs/wavelet.md)
        """
        if not self.can(capability):
            self.refuse(path, what)

    def refuse(self, path, what: str) -> None:
        """Raise the one-line InputError that names ``path``, this kind and ``what`` the caller takes.

        Examples
        --------
        >>> from prtkit.kinds import kind_named
        >>> kind_named("ldprt").refuse("a.npz", "view takes SH bakes")
        Traceback (most recent call last):
        ...
        prtkit.errors.InputError: a.npz: is an LDPRT bake; view takes SH bakes (see docs/ldprt.md)
        """
        raise InputError(path, f"is {_article(self.label)} {self.label}; {what} (see {self.doc})")


def refuse_params(kind_label: str, takes: str, **params) -> None:
    """ParameterError naming the first of ``params`` that is set: a kind's relight got a parameter it has no
    use for (``takes`` says which kinds it applies to, e.g. ``"SH bakes"``).

    Examples
    --------
    >>> refuse_params("wavelet bake", "SH bakes", rotate=None)  # unset: nothing happens
    >>> refuse_params("wavelet bake", "SH bakes", rotate=None, eye=(0, 0, 1))
    Traceback (most recent call last):
    ...
    prtkit.errors.ParameterError: eye: applies to SH bakes only (this is a wavelet bake)
    """
    for name, value in params.items():
        if value is not None:
            raise ParameterError(name, f"applies to {takes} only (this is {_article(kind_label)} {kind_label})")


def _article(label: str) -> str:
    return "an" if label[:1].lower() in "aeiou" or label.startswith(("LDPRT", "SH")) else "a"
