"""prtkit.io.gltf_json.FastGLTF2 against pygltflib's own decoding, and its cost per node.

The reference is pygltflib itself (``GLTF2.from_json``): every document here, the plain lists it
builds directly and the entries it must leave to pygltflib (sparse accessors, morph targets, unknown
keys, entries that are not objects), decodes to the same objects.  The cost is counted, not timed:
pygltflib's dataclass decoder runs once per node, so 50,000 nodes took 80 s (issue 31).
"""

from __future__ import annotations

import json

import pygltflib
import pytest

from prtkit.io.gltf_json import FastGLTF2

KEYS = ("nodes", "accessors", "bufferViews", "meshes", "skins", "scenes", "materials", "animations", "buffers")

DOCS = {
    "plain": {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"children": [1], "rotation": [0, 0, 0.6, 0.8], "extras": {"a": [1, 2]}},
            {"mesh": 0, "skin": 0, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 2, 3, 4, 1], "name": "m"},
        ],
        "skins": [{"joints": [0, 1], "inverseBindMatrices": 2, "skeleton": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "_PRT_T0": 1}, "indices": 3, "material": 0}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC4", "normalized": False},
            {"componentType": 5126, "count": 2, "type": "MAT4"},
            {"bufferView": 2, "byteOffset": 4, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteLength": 36, "byteStride": 12, "target": 34962},
            {"buffer": 0, "byteOffset": 36, "byteLength": 48},
            {"buffer": 0, "byteOffset": 84, "byteLength": 10, "extensions": {"EXT_x": {"k": 1}}},
        ],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]}, "extras": {"prtkit": {"x": 1}}}],
        "buffers": [{"byteLength": 96}],
    },
    "left to pygltflib": {
        "asset": {"version": "2.0"},
        "nodes": [{"mesh": 0, "unknownKey": 1}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "targets": [{"POSITION": 1}]}], "weights": [0.5]}],
        "accessors": [
            {"componentType": 5126, "count": 3, "type": "VEC3"},
            {
                "componentType": 5126,
                "count": 3,
                "type": "VEC3",
                "sparse": {
                    "count": 1,
                    "indices": {"bufferView": 0, "componentType": 5125},
                    "values": {"bufferView": 1},
                },
            },
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 4}, {"buffer": 0, "byteLength": 12}],
        "skins": [{"joints": [0], "custom": True}],
    },
    "empty": {"asset": {"version": "2.0"}},
}


@pytest.mark.parametrize("name", DOCS)
def test_the_same_objects_as_pygltflib(name):
    text = json.dumps(DOCS[name])
    want = pygltflib.GLTF2.from_json(text, infer_missing=True)
    got = FastGLTF2.from_json(text, infer_missing=True)
    for key in KEYS:
        a, b = getattr(want, key), getattr(got, key)
        assert [type(x) for x in a] == [type(x) for x in b], key
        assert repr(a) == repr(b), key  # pygltflib's Attributes compare by identity: compare their reprs
    assert want.to_json() == got.to_json()


def test_fifty_thousand_nodes_cost_no_dataclass_decoding_each(monkeypatch):
    calls = []
    import dataclasses_json.core as core

    real = core._decode_dataclass

    def counting(cls, kvs, infer_missing):
        calls.append(cls)
        return real(cls, kvs, infer_missing)

    monkeypatch.setattr(core, "_decode_dataclass", counting)
    monkeypatch.setattr(pygltflib, "_decode_dataclass", counting)
    n = 50_000
    doc = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"children": list(range(1, n))}] + [{"translation": [0, 0.01, 0]} for _ in range(n - 1)],
        "skins": [{"joints": list(range(n))}],
    }
    g = FastGLTF2.from_json(json.dumps(doc), infer_missing=True)
    assert len(g.nodes) == n and g.nodes[7].translation == [0, 0.01, 0] and len(g.skins[0].joints) == n
    assert len(calls) <= 2  # the root document and its asset; pygltflib's own path makes one call per node
    calls.clear()
    pygltflib.GLTF2.from_json(json.dumps({**doc, "nodes": doc["nodes"][:100]}), infer_missing=True)
    assert len(calls) > 100  # the count measures what it claims to
