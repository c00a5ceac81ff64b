"""A glTF's JSON as pygltflib objects, in time linear in its size with a small constant.

pygltflib decodes every object through dataclasses_json, about 1.6 ms per node here (and item by
item through every index list): a 2 MB JSON chunk of 50,000 nodes (a hostile skin's joint list, a
big CAD scene) took 80 s before any check could look at it.  :class:`FastGLTF2` builds the long,
flat lists (nodes, accessors without sparse storage, buffer views, meshes whose primitives have
no morph targets, skins, scenes) with the classes' own constructors, which is what
dataclasses_json would make of them, and leaves every other part, and any entry that is not a
plain object of known keys, to pygltflib itself.

Example
-------
>>> g = FastGLTF2.from_json('{"asset": {"version": "2.0"}, "nodes": [{"mesh": 0, "name": "a"}]}')
>>> (g.nodes[0].mesh, g.nodes[0].name, g.nodes[0].children)
(0, 'a', [])
"""

from __future__ import annotations

import dataclasses
import json
import typing
from collections.abc import Callable
from typing import Any

import pygltflib


class _Unusual(Exception):
    """A value this module does not convert the way dataclasses_json would: pygltflib decodes that list."""


def _converter(tp) -> Callable[[Any], Any]:
    """What dataclasses_json does to a value of field type ``tp``: ``int(1.0)``, ``float(0)``, lists item by item."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Union and type(None) in args and len(args) == 2:
        inner = _converter(next(a for a in args if a is not type(None)))
        return lambda v: None if v is None else inner(v)
    if tp in (int, float, str, bool):
        return lambda v: v if isinstance(v, tp) else tp(v)
    if origin is list and len(args) == 1:
        item = _converter(args[0])

        def items(v):
            if not isinstance(v, list):
                raise _Unusual
            return [item(x) for x in v]

        return items
    if origin is dict:

        def mapping(v):
            if not isinstance(v, dict):
                raise _Unusual
            return v

        return mapping

    def unusual(v):
        raise _Unusual

    return unusual


def _plain(cls, exclude: tuple[str, ...] = ()) -> dict[str, Callable[[Any], Any]]:
    hints = typing.get_type_hints(cls)
    return {f.name: _converter(hints[f.name]) for f in dataclasses.fields(cls) if f.name not in exclude}


_NODE, _VIEW = _plain(pygltflib.Node), _plain(pygltflib.BufferView)
_ACCESSOR = _plain(pygltflib.Accessor, exclude=("sparse",))
_SKIN, _SCENE = _plain(pygltflib.Skin), _plain(pygltflib.Scene)
_MESH = _plain(pygltflib.Mesh, exclude=("primitives",))
_PRIMITIVE = _plain(pygltflib.Primitive, exclude=("attributes", "targets"))


def _fields(item: Any, fields: dict[str, Callable[[Any], Any]]) -> dict[str, Any]:
    if not isinstance(item, dict) or not fields.keys() >= item.keys():
        raise _Unusual
    return {k: fields[k](v) for k, v in item.items()}


def _objects(items: Any, fields: dict[str, Callable[[Any], Any]], cls) -> list | None:
    """``[cls(**item)]`` with the values converted, or None when an item is unusual (pygltflib decides then)."""
    if not isinstance(items, list):
        return None
    try:
        return [cls(**_fields(item, fields)) for item in items]
    except (_Unusual, ValueError, TypeError):
        return None


def _meshes(items: Any) -> list | None:
    if not isinstance(items, list):
        return None
    out = []
    try:
        for item in items:
            listed = item.get("primitives") if isinstance(item, dict) else None
            if not isinstance(listed, list):
                raise _Unusual
            prims = []
            for prim in listed:
                attrs = prim.get("attributes") if isinstance(prim, dict) else None
                if not isinstance(attrs, dict) or not all(isinstance(k, str) for k in attrs):
                    raise _Unusual
                rest = _fields({k: v for k, v in prim.items() if k != "attributes"}, _PRIMITIVE)
                prims.append(pygltflib.Primitive(**rest, attributes=pygltflib.Attributes(**attrs)))
            rest = _fields({k: v for k, v in item.items() if k != "primitives"}, _MESH)
            out.append(pygltflib.Mesh(**rest, primitives=prims))
    except (_Unusual, ValueError, TypeError):  # TypeError: an attribute pygltflib refuses
        return None
    return out


class FastGLTF2(pygltflib.GLTF2):
    """pygltflib's GLTF2 whose JSON decoding builds nodes, accessors, buffer views and meshes directly.

    Examples
    --------
    It decodes to what pygltflib itself makes of the JSON:

    >>> doc = '{"asset": {"version": "2.0"}, "nodes": [{"mesh": 0, "translation": [1, 2, 3]}, {"children": [0]}]}'
    >>> FastGLTF2.from_json(doc).nodes == pygltflib.GLTF2.from_json(doc).nodes
    True
    """

    @classmethod
    def from_json(cls, s, *, parse_float=None, parse_int=None, parse_constant=None, infer_missing=False, **kw):
        """The glTF of JSON text ``s``: the long lists built directly, anything unusual decoded by pygltflib.

        Examples
        --------
        Numbers convert as dataclasses_json converts them (a translation's integers become floats); a node with a
        key pygltflib's Node lacks goes, with its list, to pygltflib:

        >>> g = FastGLTF2.from_json('{"asset": {"version": "2.0"}, "nodes": [{"translation": [1, 2, 3]}]}')
        >>> g.nodes[0].translation
        [1.0, 2.0, 3.0]
        >>> odd = '{"asset": {"version": "2.0"}, "nodes": [{"mesh": 0, "colour": "red"}]}'
        >>> FastGLTF2.from_json(odd).nodes == pygltflib.GLTF2.from_json(odd).nodes
        True
        """
        doc = json.loads(s, parse_float=parse_float, parse_int=parse_int, parse_constant=parse_constant, **kw)
        if not isinstance(doc, dict):
            return super().from_json(s, infer_missing=infer_missing)
        built = {
            "nodes": _objects(doc.get("nodes"), _NODE, pygltflib.Node),
            "accessors": _objects(doc.get("accessors"), _ACCESSOR, pygltflib.Accessor),
            "bufferViews": _objects(doc.get("bufferViews"), _VIEW, pygltflib.BufferView),
            "meshes": _meshes(doc.get("meshes")),
            "skins": _objects(doc.get("skins"), _SKIN, pygltflib.Skin),
            "scenes": _objects(doc.get("scenes"), _SCENE, pygltflib.Scene),
        }
        rest = {k: v for k, v in doc.items() if built.get(k) is None}
        result = super().from_json(json.dumps(rest), infer_missing=infer_missing)
        for key, objects in built.items():
            if objects is not None:
                setattr(result, key, objects)
        return result


__all__ = ["FastGLTF2"]
