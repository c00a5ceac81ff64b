"""prtkit render of glossy wavelet bakes: the pixels at vertices against an independent relight.

The reference is written here in numpy: the dense dequantised rows (``to_dense``) dotted with the light's
dense coefficients give y_r; the view direction of each vertex is toward the camera's eye, turned into the
vertex's local frame (built here), and the BRDF's view factor g_k(wo) is read from the bake's tables by a
bilinear lookup written here too.  On a glossy sphere the radiance is not affine, so
(as tests/runtimes/test_render.py does for the bunny) a pixel near a vertex must lie within the tone-mapped
range of the vertex's 1-ring, +-1 for 8-bit rounding; a camera eye on the other side must fail that check.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from prtkit.cli import main
from prtkit.lights.wavelet import cube_light, environment_cube, save_wavelet_light
from prtkit.transfer import BakeOptions

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
from render_checks import visible_vertices  # noqa: E402
from wavelet_vs_sh import sky_sun  # noqa: E402

SIZE, N = 128, 8


def _no_gl() -> str | None:
    from prtkit.runtimes.gl import OffscreenRenderer

    try:
        with OffscreenRenderer(16, 16, samples=1):
            pass
    except Exception as exc:  # no EGL / GL driver here
        return str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return None


@pytest.fixture(scope="module")
def bake_and_light(tmp_path_factory):
    import trimesh

    from prtkit.geometry import finish_mesh
    from prtkit.kinds.registry import save_bake
    from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh

    ico = trimesh.creation.icosphere(subdivisions=4)
    mesh = finish_mesh("ico", np.asarray(ico.vertices, float), np.asarray(ico.faces))
    bake = bake_wavelet_glossy_mesh(
        mesh, BakeOptions(mode="unshadowed", quiet=True), lobe="phong:20", diffuse=0.3, specular=0.7,
        brdf_terms=4, brdf_resolution=16, cube_size=N, bits=16,
    )  # fmt: skip
    d = tmp_path_factory.mktemp("wg")
    path = d / "g.npz"
    save_bake(path, bake)
    light = cube_light(environment_cube(sky_sun(64), N)).all_terms()
    lpath = d / "light.npz"
    save_wavelet_light(lpath, light)
    return path, lpath, light


def _frames(n):
    """Frames (V, 3, 3), rows t, b, n.  The factors g_k and h_k each depend on the azimuth, so the reference
    must use the frame the bake used: Duff et al. 2017's, written out here from the paper's formula."""
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    s = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (s + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1 + s * n[:, 0] ** 2 * a, s * b, -s * n[:, 0]], -1)
    bt = np.stack([b, s + n[:, 1] ** 2 * a, -n[:, 1]], -1)
    return np.stack([t, bt, n], 1)


def _bilinear(table, d):
    """The (K, M, M) paraboloid table at local directions d (V, 3): (u, v) = (x, y) / (1 + z), texel centres."""
    k, m, _ = table.shape
    u, v = d[:, 0] / (1 + np.maximum(d[:, 2], 0)), d[:, 1] / (1 + np.maximum(d[:, 2], 0))
    x = np.clip((u + 1) * m / 2 - 0.5, 0, m - 1)
    y = np.clip((v + 1) * m / 2 - 0.5, 0, m - 1)
    x0, y0 = np.minimum(np.floor(x).astype(int), m - 2), np.minimum(np.floor(y).astype(int), m - 2)
    fx, fy = x - x0, y - y0
    t = table.astype(np.float64)
    out = np.zeros((len(d), k))
    for dy, wy in ((0, 1 - fy), (1, fy)):
        for dx, wx in ((0, 1 - fx), (1, fx)):
            out += (wy * wx)[:, None] * t[:, y0 + dy, x0 + dx].T
    return out


def reference(bake, light, eye):
    """Exit radiance (V, 3) toward ``eye``: y = dense rows . dense light, then D y_0 + S sum_k g_k(wo) y_k."""
    r = bake.rows_per_vertex
    dense = bake.transfer.to_dense()[:, 0]  # (V R, 6 N^2)
    y = (dense @ light.dense().T).reshape(-1, r, 3)
    view = eye[None] - bake.positions
    view /= np.linalg.norm(view, axis=1, keepdims=True)
    wo = np.einsum("vij,vj->vi", _frames(bake.normals), view)
    g = _bilinear(bake.brdf.view_table, wo)
    spec = np.einsum("vk,vkc->vc", g, y[:, 1:])
    return np.asarray(bake.diffuse) * y[:, 0] + np.asarray(bake.specular) * spec


def _ring_range(faces, values):
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.concatenate([e, e[:, ::-1]])
    lo, hi = values.copy(), values.copy()
    np.minimum.at(lo, e[:, 0], values[e[:, 1]])
    np.maximum.at(hi, e[:, 0], values[e[:, 1]])
    return lo, hi


def test_render_pixels_match_the_reference(bake_and_light, tmp_path):
    why = _no_gl()
    if why:
        pytest.skip(f"no offscreen GL: {why}")
    import imageio.v3 as iio

    from prtkit.kinds.registry import load_any
    from prtkit.runtimes import gl as render
    from prtkit.runtimes.gl.wavelet_glossy_gl import WaveletGlossyMesh

    path, lpath, light = bake_and_light
    bake = load_any(path)
    png = tmp_path / "g.png"
    assert main(["render", str(path), "--light", str(lpath), "--size", f"{SIZE}x{SIZE}", "--camera", "30,20",
                 "--samples", "1", "--background", "0,0,0", "-q", "-o", str(png)]) == 0  # fmt: skip
    img = iio.imread(png)[..., :3].astype(int)
    cam = render.orbit_camera(bake.positions, SIZE, SIZE, 30.0, 20.0)
    with render.OffscreenRenderer(SIZE, SIZE, samples=1) as r:  # the depth buffer says which vertices show
        m = WaveletGlossyMesh(r, bake)
        try:
            _, depth = r.render(m, np.zeros((bake.n_vertices, bake.rows_per_vertex, 3)), cam, depth=True)
        finally:
            m.release()
    vis, i, j = visible_vertices(cam, bake.positions, depth, tol=0.02)
    assert vis.sum() > 400

    def inside(radiance):
        lo, hi = _ring_range(bake.faces, render.tone_map(radiance).astype(int))
        got = img[i[vis], j[vis]]
        return np.all((got >= lo[vis] - 1) & (got <= hi[vis] + 1), axis=1)

    ref = reference(bake, light, np.asarray(cam.eye, float))
    ok = inside(ref)
    assert ok.mean() >= 0.99, ok.mean()
    # Teeth: the highlight seen from the opposite side, or the diffuse part alone, do not fit the picture.
    bad = inside(reference(bake, light, -np.asarray(cam.eye, float))).mean()
    print(f"inside {ok.mean():.4f}, opposite eye {bad:.4f}, {vis.sum()} vertices")
    assert bad < 0.8
    spread = render.tone_map(ref).astype(int)[vis]
    assert spread.max() - spread.min() > 60  # a real highlight on a dark sky-lit sphere, not a flat colour


def test_render_turntable_and_the_map(bake_and_light, tmp_path):
    why = _no_gl()
    if why:
        pytest.skip(f"no offscreen GL: {why}")
    import imageio.v3 as iio

    path, _, _ = bake_and_light
    gif = tmp_path / "t.gif"
    assert main(["render", str(path), "--light", "venice_sunset", "--size", "48x48", "--turntable", "3",
                 "--terms", "100", "-q", "-o", str(gif)]) == 0  # fmt: skip
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == 3 and not np.array_equal(frames[0], frames[1])


def test_render_bad_input_is_one_line(bake_and_light, tmp_path, capsys):
    path, lpath, _ = bake_and_light
    small = tmp_path / "small.npz"
    save_wavelet_light(small, cube_light(environment_cube(sky_sun(32), 4)).terms(20))
    sh = tmp_path / "sh.json"
    assert main(["light", "venice_sunset", "--order", "3", "-q", "-o", str(sh)]) == 0
    capsys.readouterr()
    cases = [
        (["--light", str(small)], "cube size"),
        (["--light", str(sh)], "SH light"),
        (["--light", str(lpath), "--set", "shadowed"], "--set"),
        (["--light", str(lpath), "--rotate-light", "30,0,0"], "cannot be rotated"),
    ]
    for extra, word in cases:
        out = tmp_path / "x.png"
        assert main(["render", str(path), *extra, "-o", str(out)]) == 2, extra
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0] and "Traceback" not in err[0], err
        assert not out.exists()


def test_view_refuses_a_wavelet_light_file_in_one_line(bake_and_light):
    """The viewer turns the environment map itself (docs/viewer.md, "Glossy wavelet bakes"): a wavelet light file
    is refused in one line naming it (the bake itself is viewed: tests/viewer/test_viewer_wavelet_glossy.py)."""
    import subprocess

    path, lpath, _ = bake_and_light
    cmd = [sys.executable, "-m", "prtkit", "view", str(path), "--light", str(lpath), "--no-open", "--port", "0"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)  # killed if it ever serves instead
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert str(lpath) in lines[0] and "pass the environment map itself" in lines[0], lines
