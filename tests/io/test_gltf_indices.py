"""Index accessors as glTF 2.0 allows them (3.7.2.1: SCALAR UNSIGNED_BYTE/SHORT/INT, not normalised).

A file whose indices are marked ``normalized`` (or are FLOAT) read as [0, 1] floats and cast to integers was a
mesh of zeros: the texture and LDPRT readers took it with exit 0.  Every bake kind's reader now refuses it in
one line; the untouched file reads its own faces back (the reference: the faces the test saved).
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

from prtkit.errors import InputError
from prtkit.kinds.registry import load_any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the matrix's bakes, shared
import test_gltf_tools_matrix as tools  # noqa: E402

KINDS = ["sh_dense", "sh_glossy", "sh_cpca", "ldprt", "wavelet8", "texture"]


@pytest.fixture(scope="module")
def bakes(tmp_path_factory):
    return tools._bakes(tmp_path_factory.mktemp("indices"))


def _edited(src: Path, dst: Path, change) -> Path:
    data = src.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["indices"]]
    change(acc)
    js = json.dumps(doc).encode()
    js += b" " * ((-len(js)) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + data[20 + n :]
    dst.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    return dst


@pytest.mark.parametrize("kind", KINDS)
def test_normalised_or_float_indices_are_refused(bakes, kind, tmp_path):
    src = bakes[kind]
    faces = np.asarray(load_any(src).faces)
    assert faces.shape[1] == 3 and len(np.unique(faces)) > 3  # the file itself reads as a real mesh
    for name, change in (
        ("normalized", lambda a: a.__setitem__("normalized", True)),
        ("float", lambda a: a.__setitem__("componentType", 5126)),
        ("signed", lambda a: a.__setitem__("componentType", 5122 if a["componentType"] == 5123 else 5120)),
    ):
        f = _edited(src, tmp_path / f"{name}.glb", change)
        with pytest.raises(InputError, match="indices: accessor .* is not unsigned integers") as e:
            load_any(f)
        assert "\n" not in str(e.value) and str(f) in str(e.value), (kind, name)
