"""What the adversarial probe of issue 32 (section 3) found: tracebacks, and infinite output with exit 0.

Each case is the probe's reproduction, on small inputs, run as the user runs it: ``python -m prtkit`` in a
child (started by :func:`children.start`, so it is killed when its test ends), under a 2.5 GB address-space
cap where the probe had one.  The contract (README, docs/limits.md): exit 2 with exactly one line
``prtkit: error: ...`` on stderr (no traceback, no RuntimeWarning line), no output written.

* sizes that follow from options are checked against the limits before anything of that size is made:
  ``render --size`` (``render_pixels``), the working memory of ``bake --texture SIZE`` and of each level of
  ``bake --adaptive`` (``bake_bytes``, and ``mesh_elements`` for the refined mesh); a framebuffer the
  OpenGL driver cannot make is one line too;
* ``ldprt --skin`` with a joint node or a skin index out of range, or NaN in its weights or inverse bind
  matrices, is refused naming the skin file, before a bake is written;
* relighting whose radiance is not finite in float32 (huge transfer, light or LDPRT coefficients; a
  scene light of intensity 1e308) is refused naming the bake, with numpy's overflow warnings silenced.

References are independent of the code under test: the contract's line count and exit status, the files
in the folder, and the arithmetic of float32 (3.4e38 is its largest finite value).
"""

from __future__ import annotations

import json
import math
import resource
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import children
from hostile import Result, assert_refused
from meshes import grid_plane, icosphere
from prtkit.errors import ParameterError, PrtkitError
from prtkit.geometry import finish_mesh
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.io.npz import deterministic_npz
from prtkit.lights.io import save_light
from prtkit.transfer import BakeOptions

GB = 10**9
#: The probe's address-space cap.
CAP = int(2.5 * GB)
HDRI = Path(__file__).resolve().parents[2] / "src/prtkit/data/hdri/lebombo_512.exr"


def _cap(memory: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    return apply


def prtkit(args, cwd, *, memory: int | None = CAP, env: dict | None = None, timeout: float = 300) -> Result:
    """``python -m prtkit ARGS`` in a child (under ``memory`` bytes of address space); killed at the test's end."""
    import os

    full_env = {**os.environ, **(env or {})}
    proc = children.start(
        [sys.executable, "-m", "prtkit", *[str(a) for a in args]],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=full_env,
        preexec_fn=None if memory is None else _cap(memory),
    )
    out, err = proc.communicate(timeout=timeout)
    return Result(proc.returncode, out, err)


def _in_process(args) -> int:
    from prtkit.cli import main

    return main([str(a) for a in args])


def _npz_edit(src: Path, dst: Path, **changes) -> Path:
    """A copy of the .npz ``src`` with members replaced by ``changes[name](old)``."""
    with np.load(src) as z:
        members = {k: z[k] for k in z.files}
    for k, f in changes.items():
        members[k] = f(members[k])
    dst.write_bytes(deterministic_npz(members))
    return dst


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """An icosphere (OBJ), its SH bake, a wavelet bake and wavelet light, an LDPRT fit, a texture bake, a light."""
    d = tmp_path_factory.mktemp("probe")
    trimesh.creation.icosphere(1).export(d / "s.obj")
    light = np.zeros((4, 3))
    light[0] = 2 * math.sqrt(math.pi)
    save_light(d / "l.json", light)
    for args in (
        ["bake", "s.obj", "-o", "b.npz", "--rays", "4", "--order", "2", "--quiet"],
        ["bake", "s.obj", "-o", "w.npz", "--basis", "wavelet", "--cube-size", "4", "--rays", "4", "--quiet"],
        ["light", HDRI, "--basis", "wavelet", "--cube-size", "4", "-o", "wl.npz"],
        ["ldprt", "b.npz", "-o", "ld.npz", "--quiet"],
        ["bake", "s.obj", "--texture", "32", "--order", "2", "--rays", "4", "-o", "t.npz", "--quiet"],
    ):
        named = [a if isinstance(a, Path) or not a.endswith(("obj", "npz")) else d / a for a in args]
        assert _in_process(named) == 0
    return d


# ----------------------------------------------------------------------------- render --size


def test_render_size_over_the_limit_is_one_line(small, tmp_path):
    """The probe: ``render --size 8192x8192`` -> moderngl "framebuffer is not complete" traceback."""
    out = tmp_path / "r.png"
    r = prtkit(["render", small / "b.npz", "--light", small / "l.json", "-o", out, "--size", "8192x8192"], tmp_path)
    line = assert_refused(r, tmp_path, [out], "--size")
    assert "PRTKIT_MAX_RENDER_PIXELS" in line and "67,108,864" in line


def test_a_framebuffer_the_driver_cannot_make_is_one_line(small, tmp_path):
    """With the limit raised, the driver's own failure (no memory for 8192 x 8192 x 4 samples) is one line."""
    out = tmp_path / "r.png"
    r = prtkit(
        ["render", small / "b.npz", "--light", small / "l.json", "-o", out, "--size", "8192x8192"],
        tmp_path,
        env={"PRTKIT_MAX_RENDER_PIXELS": str(1 << 26)},
    )
    assert_refused(r, tmp_path, [out], "framebuffer")


def test_the_renderer_checks_its_size_before_a_context(monkeypatch):
    from prtkit.runtimes.gl import gl

    monkeypatch.setattr(gl, "create_context", lambda: pytest.fail("a context was made for a refused size"))
    with pytest.raises(PrtkitError, match="PRTKIT_MAX_RENDER_PIXELS"):
        gl.OffscreenRenderer(8192, 4096)


# ----------------------------------------------------------------------------- bake --texture SIZE


@pytest.mark.parametrize("size", ["4096", "8192"])
def test_texture_bake_too_large_for_the_limit_is_one_line(small, tmp_path, size):
    """The probe: ``bake --texture 4096`` / ``8192`` under 2.5 GB -> ArrayMemoryError traceback."""
    out = tmp_path / "t.npz"
    r = prtkit(["bake", small / "s.obj", "--texture", size, "--rays", "4", "-o", out], tmp_path)
    line = assert_refused(r, tmp_path, [out], "--texture")
    assert "PRTKIT_MAX_BAKE_BYTES" in line and f"{size} x {size}" in line


def test_texture_bake_memory_is_checked_again_with_the_texels_the_atlas_covers(monkeypatch):
    """An atlas that fills its texture (a plane's own UVs, ~100%) needs about twice the estimate made before
    the atlas (half the texels covered): the check after rasterizing, with the real count, refuses it."""
    from prtkit.kinds.texture.model import bake_texture_mesh
    from prtkit.transfer.texels import texture_bake_bytes

    p = grid_plane(4, 1.0)
    uv = np.stack([p.positions[:, 0] + 0.5, p.positions[:, 2] + 0.5], 1)
    plane = finish_mesh("plane", p.positions, p.faces, uvs=uv)
    opt = BakeOptions(mode="unshadowed", order=2)
    before = texture_bake_bytes(256, 256, 256 * 256 // 2, opt)
    full = texture_bake_bytes(256, 256, 256 * 256, opt)
    monkeypatch.setenv("PRTKIT_MAX_BAKE_BYTES", str((before + full) // 2))
    with pytest.raises(ParameterError) as err:
        bake_texture_mesh(plane, 256, opt, atlas="uv0")
    assert err.value.parameter == "texture_size" and "PRTKIT_MAX_BAKE_BYTES" in err.value.problem
    monkeypatch.setenv("PRTKIT_MAX_BAKE_BYTES", str(full * 2))
    assert bake_texture_mesh(plane, 256, opt, atlas="uv0").n_texels > 0.9 * 256 * 256


# ----------------------------------------------------------------------------- bake --adaptive


def test_adaptive_refinement_without_bound_is_one_line(small, tmp_path):
    """The probe: ``bake --adaptive --max-subdiv 12 --threshold 1e-9 --min-edge 1e-12`` -> ArrayMemoryError.
    Every level quadruples the faces; the level that would not fit is refused before it is made."""
    out = tmp_path / "a.npz"
    args = ["bake", small / "s.obj", "--adaptive", "--max-subdiv", "12", "--threshold", "1e-9"]
    r = prtkit([*args, "--min-edge", "1e-12", "--rays", "4", "--order", "2", "-o", out, "--quiet"], tmp_path)
    line = assert_refused(r, tmp_path, [out], "--max-subdiv")
    assert "level" in line and "faces" in line


def test_adaptive_refinement_of_a_many_triangle_mesh_is_one_line(tmp_path):
    """The probe's second case: a mesh of many triangles, refined everywhere, under the cap."""
    m = icosphere(5)  # 20,480 triangles: four levels would make 5.2 million
    trimesh.Trimesh(m.positions, m.faces, process=False).export(tmp_path / "big.ply")
    out = tmp_path / "a.npz"
    args = ["bake", tmp_path / "big.ply", "--adaptive", "--max-subdiv", "6", "--threshold", "1e-9"]
    r = prtkit([*args, "--min-edge", "1e-12", "--rays", "4", "--order", "2", "-o", out, "--quiet"], tmp_path)
    assert_refused(r, tmp_path, [out], "--max-subdiv")


def test_adaptive_levels_are_checked_against_mesh_elements(monkeypatch):
    """The refined mesh's size (vertices and face indices) is checked before each level is made."""
    from prtkit.kinds.sh.adaptive import bake_adaptive

    monkeypatch.setenv("PRTKIT_MAX_MESH_ELEMENTS", "3000")  # 80 faces -> 320 -> 1280 (3840 indices)
    levels = []
    with pytest.raises(ParameterError) as err:
        bake_adaptive(
            icosphere(1), BakeOptions(order=2, rays=4), threshold=1e-9, max_subdiv=5, min_edge=1e-12,
            on_level=levels.append,
        )  # fmt: skip
    assert err.value.parameter == "max_subdiv" and "PRTKIT_MAX_MESH_ELEMENTS" in err.value.problem
    assert [lv.vertices for lv in levels] == [42]  # level 1 (162 vertices) was made, level 2 was refused


# ----------------------------------------------------------------------------- ldprt --skin


def _glb_edit(src: Path, dst: Path, edit) -> Path:
    """A copy of the .glb ``src`` with its JSON chunk changed by ``edit(doc)`` (the binary chunk kept)."""
    data = src.read_bytes()
    (n,) = struct.unpack_from("<I", data, 12)
    doc = json.loads(data[20 : 20 + n])
    rest = data[20 + n :]
    edit(doc)
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + rest
    dst.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    return dst


@pytest.fixture(scope="module")
def tube(tmp_path_factory):
    """The demo's skinned tube: its bake and its skinned .glb (the --skin input)."""
    from prtkit.kinds.ldprt.skin_files import bending_tube, save_skinned_mesh

    d = tmp_path_factory.mktemp("tube")
    pos, faces, skin = bending_tube(rings=4, around=6)
    save_skinned_mesh(d / "asset.glb", pos, faces, skin)
    args = ["bake", d / "asset.glb", "-o", d / "b.npz", "--rays", "4", "--order", "2", "--quiet"]
    assert _in_process(args) == 0
    return d, pos, faces, skin


def _skin_cases():
    def joint_node(doc):
        doc["skins"][0]["joints"][-1] = 99  # a node that does not exist

    def skin_index(doc):
        next(n for n in doc["nodes"] if "skin" in n)["skin"] = 7

    return [("joint", joint_node), ("skin", skin_index)]


@pytest.mark.parametrize("name, edit", _skin_cases(), ids=[c[0] for c in _skin_cases()])
def test_skin_with_an_index_out_of_range_is_one_line(tube, tmp_path, name, edit):
    """The probe: ``ldprt --skin`` with a joint index or a skin index out of range -> IndexError traceback."""
    d = tube[0]
    bad = _glb_edit(d / "asset.glb", tmp_path / "bad.glb", edit)
    out = tmp_path / "l.glb"
    r = prtkit(["ldprt", d / "b.npz", "-o", out, "--skin", bad, "--quiet"], tmp_path, memory=None)
    line = assert_refused(r, tmp_path, [out])
    assert line.startswith(f"prtkit: error: {bad}: "), line


@pytest.mark.parametrize("what", ["inverse_bind", "weights"])
def test_skin_with_nan_is_refused_before_a_bake_is_written(tube, tmp_path, what):
    """The probe: ``ldprt --skin`` with NaN inverse bind matrices or NaN weights wrote a bake (fit error 12.1 %)."""
    from dataclasses import replace

    from prtkit.kinds.ldprt.skin_files import save_skinned_mesh

    d, pos, faces, skin = tube
    if what == "inverse_bind":
        ibm = np.linalg.inv(skin.rest_world())
        ibm[1, 0, 0] = np.nan
        bad_skin = replace(skin, inverse_bind=ibm)
    else:
        w = skin.weights.copy()
        w[3, 0] = np.nan
        bad_skin = replace(skin, weights=w)
    save_skinned_mesh(tmp_path / "bad.glb", pos, faces, bad_skin)
    out = tmp_path / "l.glb"
    r = prtkit(["ldprt", d / "b.npz", "-o", out, "--skin", tmp_path / "bad.glb", "--quiet"], tmp_path, memory=None)
    line = assert_refused(r, tmp_path, [out], "NaN")
    assert line.startswith(f"prtkit: error: {tmp_path / 'bad.glb'}: "), line


# ----------------------------------------------------------------------------- radiance beyond float32


def _huge(a):
    return np.full_like(a, 1e38)


def _relight_cases():
    """(bake, light, what is huge): the probe's four, and an SH bake (the same T . L)."""
    return [
        ("w_huge.npz", "wl.npz", "wavelet transfer"),
        ("w.npz", "wl_huge.npz", "wavelet light"),
        ("t_huge.npz", "l.json", "texture transfer"),
        ("ld_huge.npz", "l.json", "LDPRT coefficients"),
        ("b_huge.npz", "l.json", "SH transfer"),
    ]


@pytest.fixture(scope="module")
def huge(small):
    _npz_edit(small / "w.npz", small / "w_huge.npz", wavelet_step=_huge)
    _npz_edit(small / "wl.npz", small / "wl_huge.npz", values=_huge)
    _npz_edit(small / "t.npz", small / "t_huge.npz", transfer=_huge)
    _npz_edit(small / "ld.npz", small / "ld_huge.npz", ldprt_coeffs=_huge)
    _npz_edit(small / "b.npz", small / "b_huge.npz", transfer=_huge)
    return small


@pytest.mark.parametrize("bake, light, what", _relight_cases(), ids=[c[2] for c in _relight_cases()])
def test_relight_to_infinity_is_one_line(huge, tmp_path, bake, light, what):
    """The probe: huge finite values (1e38) relit to inf with exit 0 and a RuntimeWarning line."""
    out = tmp_path / "o.npz"
    r = prtkit(["relight", huge / bake, "--light", huge / light, "-o", out], tmp_path, memory=None)
    line = assert_refused(r, tmp_path, [out], f"radiance under {light} overflows (values beyond float32)")
    assert line.startswith(f"prtkit: error: {huge / bake}: "), line


def test_render_of_a_wavelet_bake_to_infinity_is_one_line(huge, tmp_path):
    out = tmp_path / "o.png"
    r = prtkit(
        ["render", huge / "w_huge.npz", "--light", huge / "wl.npz", "-o", out, "--size", "32"], tmp_path, memory=None
    )
    assert_refused(r, tmp_path, [out], "overflows (values beyond float32)")


@pytest.mark.parametrize("suffix", [".exr", ".png"])
@pytest.mark.parametrize("bake", ["b_huge.npz", "ld_huge.npz", "t_huge.npz"])
def test_render_to_infinity_is_one_line(huge, tmp_path, bake, suffix):
    """An .exr of a render whose radiance is beyond float32 held inf, which prtkit itself refuses to read; a
    .png showed it as white (the tone map clips inf), exit 0."""
    out = tmp_path / f"o{suffix}"
    r = prtkit(["render", huge / bake, "--light", huge / "l.json", "-o", out, "--size", "32"], tmp_path, memory=None)
    assert_refused(r, tmp_path, [out], "overflows (values beyond float32)")


def test_the_finite_check_passes_what_float32_holds():
    from prtkit.relight.finite import finite_radiance

    big = np.full((2, 3), 3.0e38)
    np.testing.assert_array_equal(finite_radiance(lambda: big, "b.npz"), big.astype(np.float32))
    with pytest.raises(PrtkitError, match=r"^b\.npz: radiance under l\.json overflows"):
        finite_radiance(lambda: big * 10, "b.npz", "l.json")
    with pytest.raises(PrtkitError, match="overflows"):
        finite_radiance(lambda: np.array([[np.nan, 0, 0]]), "b.npz")


@pytest.mark.parametrize("intensity, height", [(1e308, 1.0), (1e38, 0.01)], ids=["1e308", "1e38-close"])
def test_animate_with_a_light_beyond_float32_is_one_line(tmp_path, intensity, height):
    """The probe: ``animate`` with a point light of intensity 1e308 wrote non-finite radiance (exit 0).
    1e308 is beyond float32 itself; 1e38 is not, but 1 cm above the floor it lights it with ~1e42."""
    plane = grid_plane(2, 2.0)
    lamp = {"type": "point", "color": [1.0, 1.0, 1.0], "intensity": intensity}
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("lamp", light=lamp, translation=(0, height, 0)),
    ]
    (tmp_path / "scene.glb").write_bytes(scene_glb(specs))
    light = np.zeros((4, 3))
    save_light(tmp_path / "l.json", light)
    for name in ("frames.npz", "frames.gif"):
        out = tmp_path / name
        args = ["animate", "scene.glb", "--light", "l.json", "--order", "2", "--rays", "4", "--no-cache"]
        r = prtkit([*args, "--mode", "unshadowed", "-o", out], tmp_path, memory=None)
        line = assert_refused(r, tmp_path, [out], "scene.glb")
        assert "float32" in line, line


def test_compress_of_a_transfer_that_relights_to_infinity_is_one_line(huge, tmp_path):
    """The probe: compress wrote the file and reported 'RMS nan%' with exit 0."""
    for quiet, under in (([], "the test lights"), (["--quiet"], "a unit light")):
        out = tmp_path / "c.npz"
        args = ["compress", huge / "b_huge.npz", "-o", out, "--clusters", "2", "--pca", "2", *quiet]
        r = prtkit(args, tmp_path, memory=None)
        line = assert_refused(r, tmp_path, [out], f"radiance under {under} overflows (values beyond float32)")
        assert line.startswith(f"prtkit: error: {huge / 'b_huge.npz'}: "), line


@pytest.mark.parametrize("bake", ["b_huge.npz", "t_huge.npz"])
def test_view_of_a_transfer_that_overflows_float32_is_one_line(huge, tmp_path, bake):
    r = prtkit(["view", huge / bake, "--no-open", "--port", "0"], tmp_path, memory=None)
    line = assert_refused(r, tmp_path, [], "radiance under a unit light overflows (values beyond float32)")
    assert line.startswith(f"prtkit: error: {huge / bake}: "), line
