"""The fast mesh readers (prtkit.geometry.ply.read_fast: PLY, OBJ, STL, OFF) against trimesh itself.

Each layout is written here, loaded through the fast path (``load_mesh``) and through trimesh alone
(``mesh.load_with_trimesh``), and the two Meshes must be identical to the byte: positions, faces,
normals, colours, uvs, stats.  Where trimesh reads a legal file wrongly (negative indices together with
``vt``/``vn``, an OFF with comments after its header), the reference is trimesh on the same mesh written
without them.  Malformed files are refused in one line naming the file.  A fresh interpreter loads
every format without importing trimesh.  No timings here: benchmarks/bench_startup.py.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from prtkit.errors import InputError
from prtkit.geometry import load_mesh
from prtkit.geometry import mesh as mesh_module
from prtkit.geometry.ply import declares_normals, read_fast

ROOT = Path(__file__).resolve().parents[2]
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
EXAMPLES = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def reference(path: Path, like: Path | None = None):
    """The Mesh of trimesh alone, of ``like`` (an equivalent file) when given."""
    src = like or path
    return mesh_module.load_with_trimesh(src, 180.0 if declares_normals(src) else mesh_module.DEFAULT_CREASE_ANGLE)


def assert_same(path: Path, like: Path | None = None):
    assert read_fast(path) is not None, "left to trimesh"
    got, ref = load_mesh(path), reference(path, like)
    for name in ("positions", "faces", "normals", "albedo", "uvs"):
        a, b = getattr(got, name), getattr(ref, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), name
    assert got.stats == ref.stats


def num(x: float) -> str:
    return repr(float(x))


# --- OBJ --------------------------------------------------------------------------------------------

CORNERS = {"a": "{v}", "a/b": "{v}/{t}", "a//c": "{v}//{n}", "a/b/c": "{v}/{t}/{n}"}


@st.composite
def obj_meshes(draw):
    nv = draw(st.integers(3, 12))
    coord = st.floats(-1e3, 1e3, allow_nan=False, width=64) | st.sampled_from([0.0, -0.0, 1.0, 1e-300])
    v = draw(st.lists(st.tuples(coord, coord, coord), min_size=nv, max_size=nv))
    sizes = draw(st.sampled_from(["tri", "quad", "pent", "mixed"]))
    nf = draw(st.integers(1, 8))
    if sizes == "mixed":
        counts = draw(st.lists(st.integers(3, 7), min_size=nf, max_size=nf))
    else:
        counts = [{"tri": 3, "quad": 4, "pent": 5}[sizes]] * nf
    faces = [draw(st.lists(st.integers(0, nv - 1), min_size=c, max_size=c)) for c in counts]
    nt, nn = draw(st.integers(1, 8)), draw(st.integers(1, 4))
    return {
        "v": v,
        "vt": draw(st.lists(st.tuples(st.floats(-2, 2), st.floats(-2, 2)), min_size=nt, max_size=nt)),
        "vn": draw(st.lists(st.tuples(coord, coord, coord), min_size=nn, max_size=nn)),
        "faces": faces,
        "t": [draw(st.lists(st.integers(0, nt - 1), min_size=len(f), max_size=len(f))) for f in faces],
        "n": [draw(st.lists(st.integers(0, nn - 1), min_size=len(f), max_size=len(f))) for f in faces],
        "layout": draw(st.sampled_from(sorted(CORNERS))),
        "negative": draw(st.booleans()),
        "extras": draw(st.booleans()),
        "with_vt": draw(st.booleans()),
        "with_vn": draw(st.booleans()),
        "interleave": draw(st.booleans()),
    }


def write_obj(path: Path, m: dict, negative: bool, extras: bool) -> Path:
    nv, nt, nn = len(m["v"]), len(m["vt"]), len(m["vn"])
    out = ["# written by the test", "mtllib nowhere.mtl", "o thing"] if extras else []
    out += [f"v {num(a)} {num(b)} {num(c)}" for a, b, c in m["v"]]
    if m["with_vt"]:
        out += [f"vt {num(a)} {num(b)}" for a, b in m["vt"]]
    if m["with_vn"]:
        out += [f"vn {num(a)} {num(b)} {num(c)}" for a, b, c in m["vn"]]
    if extras:
        out += ["", "g group one", "usemtl skin", "s 1"]
    for f, t, n in zip(m["faces"], m["t"], m["n"]):
        if negative:
            corners = [CORNERS[m["layout"]].format(v=a - nv, t=b - nt, n=c - nn) for a, b, c in zip(f, t, n)]
        else:
            corners = [CORNERS[m["layout"]].format(v=a + 1, t=b + 1, n=c + 1) for a, b, c in zip(f, t, n)]
        line = "f " + " ".join(corners)
        if extras and len(corners) > 3:
            line = line.replace(" ", " \\\n", 1)  # a continuation line
        out.append(line)
    if m["interleave"] and not m["negative"]:
        # vertex lines between faces (objects one after another); positive indices count them all
        cut = out.index(next(x for x in out if x.startswith("v ")))
        out = out[:cut] + out[cut + 1 :] + [out[cut]]
    if extras:
        out += ["# the end", "s off"]
    path.write_text("\r\n".join(out) + "\r\n" if extras else "\n".join(out) + "\n")
    return path


@pytest.mark.filterwarnings("ignore:All-NaN slice:RuntimeWarning", "ignore:invalid value encountered in cast")
@EXAMPLES
@given(m=obj_meshes())
def test_obj_layouts_like_trimesh(tmp_path, m):
    src = write_obj(tmp_path / "m.obj", m, m["negative"], m["extras"])
    # trimesh resolves negative indices only in faces of plain "a" corners (it leaves them negative
    # otherwise): the reference is then the same mesh written with positive indices.
    like = write_obj(tmp_path / "pos.obj", m, False, m["extras"]) if m["negative"] and m["layout"] != "a" else None
    assert_same(src, like)


@pytest.mark.filterwarnings("ignore:All-NaN slice:RuntimeWarning", "ignore:invalid value encountered in cast")
def test_obj_uv_vertices_and_default_colour(tmp_path):
    # vt: uvs per vertex (v flipped to glTF's convention) and trimesh's default texture colour.
    src = tmp_path / "uv.obj"
    uvs = "vt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
    src.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 9 9 9\n" + uvs + "f 1/1 2/2 3/3\nf 2/2 4/4 3/3\n")
    assert_same(src)
    m = load_mesh(src)
    assert m.n_vertices == 4 and m.uvs.tolist() == [[0, 1], [1, 1], [0, 0], [1, 0]]  # v 5 is past the last used
    assert np.all(m.albedo == m.albedo[0])
    # A quad's fourth corner is not among the first three columns trimesh looks at: no uvs at all.
    src.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n" + uvs + "f 1/1 2/2 4/4 3/3\n")
    assert_same(src)
    assert load_mesh(src).uvs is None


def test_obj_v_vn_bunny_like_trimesh(tmp_path):
    # The Stanford bunny as an OBJ with v/vn and f a//a (issue 30's layout): fast, and identical.
    pos, faces = load_mesh(BUNNY).positions, load_mesh(BUNNY).faces
    n = load_mesh(BUNNY).normals
    src = tmp_path / "bunny.obj"
    lines = [f"v {num(a)} {num(b)} {num(c)}" for a, b, c in pos[: len(n)]]
    lines += [f"vn {a:.6f} {b:.6f} {c:.6f}" for a, b, c in n]
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in faces + 1 if max(a, b, c) <= len(n)]
    src.write_text("\n".join(lines) + "\n")
    assert_same(src)


@pytest.mark.parametrize(
    "body",
    [
        "v 0 0 0\nv 1 0 0\nl 1 2\nf 1 2 1\n",  # a line element
        "v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nf 1 2 3\n",  # vertex colours
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1/1 2/2 3/3\nvt 0 0\n",  # two corner layouts
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 3 2 1\n",  # two materials
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -3\nv 5 5 5\n",  # a vertex after relative indices
        "v 0 0 0\nv 1 0 0\nf 1 2\n",  # a face of two corners
    ],
)
def test_obj_layouts_left_to_trimesh(tmp_path, body):
    src = tmp_path / "m.obj"
    src.write_text(body)
    assert read_fast(src) is None


def test_obj_with_an_existing_material_file_is_left_to_trimesh(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    src = tmp_path / "m.obj"
    src.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nusemtl red\nf 1/1 2/1 3/1\n")
    assert read_fast(src) is None


# --- PLY --------------------------------------------------------------------------------------------

PLY_TYPES = {"float": "f4", "double": "f8", "float16": "f2", "int": "i4", "short": "i2", "uchar": "u1"}
COLOUR_TYPES = {"uchar": "u1", "ushort": "u2", "float": "f4", "double": "f8"}
LIST_TYPES = {"uchar": "u1", "ushort": "u2", "int": "i4", "uint": "u4", "int64": "i8"}


@st.composite
def ply_meshes(draw):
    nv = draw(st.integers(3, 20))
    ptype = draw(st.sampled_from(sorted(PLY_TYPES)))
    kind = PLY_TYPES[ptype][0]
    coord = st.integers(-100, 100).map(float) if kind in "iu" else st.floats(-1e3, 1e3, width=16)
    if ptype == "uchar":
        coord = st.integers(0, 255).map(float)
    nf = draw(st.integers(1, 10))
    counts = draw(st.sampled_from([[3] * nf, [4] * nf, [5] * nf, None]))
    if counts is None:
        counts = draw(st.lists(st.integers(3, 6), min_size=nf, max_size=nf))
    colour = draw(st.sampled_from([None, *sorted(COLOUR_TYPES)]))
    cvals = st.integers(0, 255).map(float) if colour == "uchar" else st.integers(0, 65535).map(float)
    if colour in ("float", "double"):
        cvals = st.floats(-0.5, 1.5, width=32)
    return {
        "pos": draw(st.lists(st.tuples(coord, coord, coord), min_size=nv, max_size=nv)),
        "ptype": ptype,
        "faces": [draw(st.lists(st.integers(0, nv - 1), min_size=c, max_size=c)) for c in counts],
        "colour": colour,
        "alpha": draw(st.booleans()),
        "rgba": draw(st.lists(st.tuples(cvals, cvals, cvals, cvals), min_size=nv, max_size=nv)),
        "normals": draw(st.booleans()),
        "extra": draw(st.booleans()),
        "count_t": draw(st.sampled_from(["uchar", "ushort", "int"])),
        "index_t": draw(st.sampled_from(sorted(LIST_TYPES))),
        "format": draw(st.sampled_from(["ascii", "binary_little_endian", "binary_big_endian"])),
    }


def write_ply(path: Path, m: dict) -> Path:
    props = [(c, m["ptype"]) for c in "xyz"]
    if m["normals"]:
        props += [(c, "float") for c in ("nx", "ny", "nz")]
    if m["extra"]:
        props.append(("quality", "double"))
    if m["colour"]:
        props += [(c, m["colour"]) for c in ("red", "green", "blue", "alpha")[: 4 if m["alpha"] else 3]]
    head = f"ply\nformat {m['format']} 1.0\ncomment test\nelement vertex {len(m['pos'])}\n"
    head += "".join(f"property {t} {n}\n" for n, t in props)
    head += f"element face {len(m['faces'])}\nproperty list {m['count_t']} {m['index_t']} vertex_indices\nend_header\n"
    table = [list(p) + [0.0, 0.0, 1.0][: 3 * m["normals"]] + [0.5][: m["extra"]] for p in m["pos"]]
    if m["colour"]:
        table = [row + list(c[: 4 if m["alpha"] else 3]) for row, c in zip(table, m["rgba"])]
    if m["format"] == "ascii":
        floats = [t in ("float", "double", "float16") for _, t in props]
        rows = [" ".join(repr(x) if fl else str(int(x)) for x, fl in zip(r, floats)) for r in table]
        rows += [" ".join(map(str, [len(f), *f])) for f in m["faces"]]
        path.write_bytes((head + "\n".join(rows) + "\n").encode())
        return path
    e = "<" if m["format"] == "binary_little_endian" else ">"
    all_t = {**PLY_TYPES, **COLOUR_TYPES, **LIST_TYPES}
    vdt = np.dtype([(n, e + all_t[t]) for n, t in props])
    data = np.zeros(len(table), vdt)
    for i, (n, _) in enumerate(props):
        data[n] = [r[i] for r in table]
    body = data.tobytes()
    for f in m["faces"]:
        body += np.array([len(f)], e + all_t[m["count_t"]]).tobytes()
        body += np.array(f, e + LIST_TYPES[m["index_t"]]).tobytes()
    path.write_bytes(head.encode() + body)
    return path


@EXAMPLES
@given(m=ply_meshes())
def test_ply_layouts_like_trimesh(tmp_path, m):
    src = write_ply(tmp_path / "m.ply", m)
    # trimesh's binary reader takes no faces of several sizes ("PLY is unexpected length"): the
    # reference is then the same mesh as ASCII, which it reads.
    mixed = len({len(f) for f in m["faces"]}) > 1 and m["format"] != "ascii"
    assert_same(src, write_ply(tmp_path / "a.ply", {**m, "format": "ascii"}) if mixed else None)


def test_ply_bunny_like_trimesh():
    assert_same(BUNNY)


# --- STL and OFF ------------------------------------------------------------------------------------


@EXAMPLES
@given(
    tris=st.lists(st.lists(st.floats(-1e3, 1e3, width=32), min_size=9, max_size=9), min_size=1, max_size=12),
    binary=st.booleans(),
)
def test_stl_like_trimesh(tmp_path, tris, binary):
    src = tmp_path / "m.stl"
    t = np.array(tris, np.float32).reshape(-1, 3, 3)
    if binary:
        rec = np.zeros(len(t), [("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
        rec["v"] = t
        src.write_bytes(b"binary stl".ljust(80, b" ") + struct.pack("<I", len(t)) + rec.tobytes())
    else:
        facets = "".join(
            "  facet normal 0 0 1\n    outer loop\n"
            + "".join(f"      vertex {num(a)} {num(b)} {num(c)}\n" for a, b, c in tri.astype(float))
            + "    endloop\n  endfacet\n"
            for tri in t
        )
        src.write_text(f"solid part\n{facets}endsolid part\n")
    assert_same(src)
    assert load_mesh(src).n_vertices == 3 * len(t)  # STL shares no vertices


@st.composite
def off_meshes(draw):
    nv = draw(st.integers(3, 12))
    v = draw(st.lists(st.tuples(*[st.floats(-1e3, 1e3)] * 3), min_size=nv, max_size=nv))
    counts = draw(st.lists(st.integers(3, 6), min_size=1, max_size=8))
    f = [draw(st.lists(st.integers(0, nv - 1), min_size=c, max_size=c)) for c in counts]
    return v, f, draw(st.booleans()), draw(st.booleans())


@EXAMPLES
@given(m=off_meshes())
def test_off_like_trimesh(tmp_path, m):
    v, f, coff, comments = m

    def text(with_comments):
        c = "  # a comment" if with_comments else ""
        rows = [f"{num(a)} {num(b)} {num(z)}" + (" 255 0 0 255" if coff else "") + c for a, b, z in v]
        rows += [" ".join(map(str, [len(x), *x])) for x in f]
        head = ("COFF" if coff else "OFF") + ("\n# made by the test" if with_comments else "")
        return f"{head}\n{len(v)} {len(f)} 0\n" + "\n".join(rows) + "\n"

    src, plain = tmp_path / "m.off", tmp_path / "plain.off"
    src.write_text(text(comments))
    plain.write_text(text(False))  # trimesh's comment stripping repeats lines: its reference is without them
    if max(map(len, f)) > 4 and len(set(map(len, f))) > 1:
        # trimesh's OFF reader fails on mixed faces with pentagons (string fans): the same mesh as a PLY.
        m = {"pos": v, "ptype": "double", "faces": f, "colour": None, "normals": False, "extra": False}
        plain = write_ply(tmp_path / "plain.ply", {**m, "count_t": "uchar", "index_t": "int", "format": "ascii"})
    assert_same(src, plain)


FACET = "facet normal 0 0 1\nouter loop\nvertex {} 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
PLY_HEAD = (
    "ply\nformat {} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
)

# --- malformed files ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "body"),
    [
        ("zero.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"),
        ("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"),
        ("nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"),
        ("rel.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n"),
        ("claims.off", b"OFF\n1000000000 1 0\n0 0 0\n3 0 0 0\n"),
        ("range.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"),
        ("nan.stl", ("solid x\n" + FACET.format("nan") + "endsolid x\n").encode()),
        ("cut.stl", b"x" * 80 + struct.pack("<I", 5) + b"\0" * 60),
        ("cut.ply", PLY_HEAD.format("binary_little_endian", 3).encode() + b"\0" * 20),
        ("claims.ply", PLY_HEAD.format("ascii", 99999999).encode() + b"0 0 0\n3 0 0 0\n"),
    ],
)
def test_malformed_files_are_refused_in_one_line(tmp_path, name, body):
    src = tmp_path / name
    src.write_bytes(body)
    with pytest.raises(InputError) as err:
        load_mesh(src)
    assert name in str(err.value) and "\n" not in str(err.value)


# --- no trimesh ------------------------------------------------------------------------------------


def test_every_format_loads_without_importing_trimesh(tmp_path):
    quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    files = {
        "a.obj": quad + "vn 0 0 1\nf 1//1 2//1 3//1 4//1\n",
        "b.obj": quad + "vt 0 0\nvt 1 1\nvn 0 0 1\ng g\nusemtl m\nf 1/1/1 2/2/1 3/1/1\nf -4/-1/-1 -2/-2/-1 -1/-1/-1\n",
        "c.off": "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
        "d.stl": "solid s\n" + FACET.format(0) + "endsolid s\n",
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "e.ply").write_bytes(BUNNY.read_bytes())
    paths = sorted(str(p) for p in tmp_path.iterdir())
    code = (
        "import json, sys\nfrom prtkit.geometry import load_mesh\n"
        f"n = [load_mesh(p).n_faces for p in {paths!r}]\n"
        "print(json.dumps([n, 'trimesh' in sys.modules]))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    counts, imported = json.loads(r.stdout.strip().splitlines()[-1])
    assert not imported and all(counts)


SEEDS = {
    "m.obj": b"# c\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 1\nvn 0 0 1\ng a\nusemtl x\n"
    b"f 1/1/1 2/2/1 3/1/1\nf 2/2/1 4/1/1 3/2/1 1/1/1\nf -1/-1/-1 -2/-2/-1 -3/-1/-1\n",
    "m.off": b"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n4 0 1 3 2\n",
    "m.stl": b"solid s\n" + FACET.format(0).encode() + FACET.format(2).encode() + b"endsolid s\n",
    "m.ply": PLY_HEAD.format("ascii", 3).replace("face 1", "face 2").encode()
    + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n4 0 1 2 0\n",
}


@pytest.mark.filterwarnings("ignore")
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    name=st.sampled_from(sorted(SEEDS)),
    edits=st.lists(
        st.tuples(
            st.floats(0, 1), st.sampled_from(["del", "ins", "set"]), st.sampled_from(list(b"0123456789 -/.\nfvtn#e"))
        ),
        min_size=1,
        max_size=4,
    ),
)
def test_damaged_files_load_like_trimesh_or_are_refused(tmp_path, name, edits):
    # Bytes deleted, inserted or changed: the fast path reads what trimesh reads, identically, or the
    # file is refused in one line (InputError), or left to trimesh; never another exception.
    data = bytearray(SEEDS[name])
    for where, op, byte in edits:
        i = min(int(where * len(data)), len(data) - 1)
        if op == "del":
            del data[i]
        elif op == "ins":
            data.insert(i, byte)
        else:
            data[i] = byte
    src = tmp_path / name
    src.write_bytes(bytes(data))
    try:
        fast = read_fast(src)
    except InputError as e:
        assert "\n" not in str(e) and name in str(e)
        return
    try:
        got = load_mesh(src)
    except InputError as e:
        assert "\n" not in str(e) and name in str(e)
        return
    if fast is None:
        return  # trimesh's own reading
    try:
        ref = reference(src)
    except InputError:
        return  # trimesh refuses what the fast path reads (negative indices with vt/vn, say)
    for n in ("positions", "faces", "albedo", "uvs"):
        a, b = getattr(got, n), getattr(ref, n)
        assert (a is None) == (b is None) and (a is None or a.tobytes() == b.tobytes()), (n, bytes(data))
