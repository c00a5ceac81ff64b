"""The dynamic-scene kind in the registry: ``prtkit animate -o OUT.glb``, for the viewer (docs/dynamic.md)."""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError
from ..base import BakeKind
from .animate_glb import VERSION, dynamic_info


def sniff(path: Path) -> bool:
    """Whether ``path`` is a dynamic scene .glb (``extras.prtkit_dynamic``); False for anything else.

    Examples
    --------
    >>> sniff(Path("missing.glb"))
    False
    """
    return dynamic_info(path) is not None


def load(path) -> dict:
    """The scene's ``extras.prtkit_dynamic`` block (its objects, order, lights), its version checked.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "x.glb").write_bytes(b"glTF" + bytes(16))
    ...     try:
    ...         load(Path(d) / "x.glb")
    ...     except InputError as exc:
    ...         print(exc.problem)
    not a prtkit dynamic scene (no extras.prtkit_dynamic)
    """
    info = dynamic_info(path)
    if info is None:
        raise InputError(path, "not a prtkit dynamic scene (no extras.prtkit_dynamic)")
    if info.get("version") != VERSION:
        raise InputError(path, f"dynamic scene version {info.get('version')!r}, this prtkit reads {VERSION}")
    return info


def describe(path, info: dict) -> dict:
    """What ``prtkit info`` prints for a dynamic scene: order, channels, method, objects, meshes, local lights.

    Examples
    --------
    >>> d = describe("view.glb", {"version": 1, "order": 4, "objects": [{}, {}], "meshes": [{}], "lights": []})
    >>> d["objects"], d["meshes"], d["local_lights"], d["order"]
    (2, 1, 0, 4)
    """
    objects: list = info["objects"] if isinstance(info.get("objects"), list) else []
    lights: list = info["lights"] if isinstance(info.get("lights"), list) else []
    return {
        "file": str(path),
        "kind": "dynamic scene",
        "order": info.get("order"),
        "channels": info.get("channels"),
        "method": info.get("method"),
        "objects": len(objects),
        "meshes": len(info["meshes"]) if isinstance(info.get("meshes"), list) else 0,
        "local_lights": len(lights),
        "version": info.get("version"),
    }


KIND = BakeKind(
    name="dynamic",
    label="dynamic scene",
    model=None,
    sniff=sniff,
    load=load,
    describe=describe,
    capabilities=frozenset({"view", "animate"}),
    derived_from="sh",
    doc="docs/dynamic.md",
)
