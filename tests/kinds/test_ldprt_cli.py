"""prtkit ldprt and prtkit relight --deform as a user runs them: outputs, the fit report, one-line refusals."""

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from hostile import assert_refused, run_prtkit
from meshes import grid_plane
from prtkit.cli import main
from prtkit.lights.analytic import directional
from prtkit.lights.io import save_light


def _run(args, capsys):
    rc = main([str(a) for a in args])
    _, err = capsys.readouterr()
    return rc, err


def _write_mesh(path, positions, faces):
    trimesh.Trimesh(positions, faces, process=False).export(path)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    t = tmp_path_factory.mktemp("ldprt")
    m = grid_plane(12, 4.0)
    p = m.positions.copy()
    p[:, 1] = 0.2 * np.sin(4 * p[:, 0]) * np.cos(4 * p[:, 2])
    _write_mesh(t / "m.ply", p, m.faces)
    R = Rotation.from_euler("YXZ", [30, 60, 10], degrees=True).as_matrix()
    _write_mesh(t / "rot.ply", p @ R.T, m.faces)
    _write_mesh(t / "fewer.ply", p[:-2], m.faces[: -2 * 12])
    d = np.array([0.5, 0.8, 0.3])
    save_light(t / "l.json", directional(d / np.linalg.norm(d), 1.0, order=3))
    # --crease-angle 180: the files keep their 169 vertices (this module is about LDPRT, not hard edges)
    common = ["--order", "3", "--rays", "256", "--max-distance", "0.5", "--quiet", "--crease-angle", "180"]
    assert main([str(x) for x in ["bake", t / "m.ply", "-o", t / "b.npz", *common]]) == 0
    assert main([str(x) for x in ["bake", t / "rot.ply", "-o", t / "brot.npz", *common]]) == 0
    glossy = [
        "bake",
        t / "m.ply",
        "-o",
        t / "g.npz",
        "--order",
        "3",
        "--mode",
        "unshadowed",
        "--material",
        "glossy",
        "--lobe",
        "phong:8",
    ]
    assert main([str(x) for x in glossy + ["--quiet"]]) == 0
    return t


def test_fit_then_relight_a_rotated_pose(files, capsys):
    t = files
    rc, err = _run(["ldprt", t / "b.npz", "-o", t / "l.npz", "--lobes", "2", "--quiet"], capsys)
    assert rc == 0 and "fit error: relative RMS" in err and "2 lobe(s)" in err
    rc, err = _run(
        ["relight", t / "l.npz", "--light", t / "l.json", "--deform", t / "rot.ply", "-o", t / "r.npz"], capsys
    )
    assert rc == 0 and "deformed pose" in err
    rc, _ = _run(["relight", t / "brot.npz", "--light", t / "l.json", "-o", t / "ref.npz"], capsys)
    got, ref = np.load(t / "r.npz")["radiance"], np.load(t / "ref.npz")["radiance"]
    rc, _ = _run(["relight", t / "b.npz", "--light", t / "l.json", "-o", t / "frozen.npz"], capsys)
    frozen = np.load(t / "frozen.npz")["radiance"]
    err_ld, err_frozen = np.sqrt(np.mean((got - ref) ** 2)), np.sqrt(np.mean((frozen - ref) ** 2))
    assert err_ld < 0.03 * np.sqrt(np.mean(ref**2)) and err_frozen > 5 * err_ld
    rc, _ = _run(["ldprt", t / "b.npz", "-o", t / "l.glb", "--lobes", "2", "--quiet"], capsys)
    rc, _ = _run(
        ["relight", t / "l.glb", "--light", t / "l.json", "--deform", t / "rot.ply", "-o", t / "rg.npz"], capsys
    )
    assert rc == 0
    np.testing.assert_allclose(np.load(t / "rg.npz")["radiance"], got, atol=1e-5)
    for suffix in (".ply", ".glb"):
        rc, _ = _run(
            ["relight", t / "l.npz", "--light", t / "l.json", "--deform", t / "rot.ply", "-o", t / f"r{suffix}"], capsys
        )
        assert rc == 0 and (t / f"r{suffix}").stat().st_size > 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["ldprt", "{t}/b.npz", "-o", "{t}/o.npz", "--lobes", "5"], "--lobes: must be 1..4"),
        (["ldprt", "{t}/b.npz", "-o", "{t}/o.npz", "--lobes", "0"], "--lobes: must be 1..4"),
        (["ldprt", "{t}/g.npz", "-o", "{t}/o.npz"], "LDPRT takes diffuse bakes: unshadowed, shadowed, interreflected"),
        (["ldprt", "{t}/b.npz", "-o", "{t}/o.txt"], "unknown output format"),
        (
            ["relight", "{t}/l1.npz", "--light", "{t}/l.json", "--deform", "{t}/fewer.ply", "-o", "{t}/o.npz"],
            "vertices",
        ),
        (
            ["relight", "{t}/b.npz", "--light", "{t}/l.json", "--deform", "{t}/rot.ply", "-o", "{t}/o.npz"],
            "LDPRT bakes only",
        ),
        (["relight", "{t}/l1.npz", "--light", "{t}/l.json", "--view", "0,0,1", "-o", "{t}/o.npz"], "--view"),
    ],
)
def test_refusals(files, args, message):
    t = files
    if not (t / "l1.npz").exists():
        assert main([str(x) for x in ["ldprt", t / "b.npz", "-o", t / "l1.npz", "--lobes", "1", "--quiet"]]) == 0
    r = run_prtkit([a.format(t=t) for a in args])
    assert_refused(r, t, [t / "o.npz", t / "o.txt"], message)


def test_uvs_flag(files, tmp_path):
    t = files
    m = trimesh.load(t / "m.ply", process=False)
    p = np.asarray(m.vertices)
    uv = np.stack([p[:, 2], p[:, 0]], 1)
    trimesh.Trimesh(p, np.asarray(m.faces), visual=trimesh.visual.TextureVisuals(uv=uv), process=False).export(
        tmp_path / "uv.glb"
    )
    assert (
        main(
            [
                str(a)
                for a in [
                    "ldprt",
                    t / "b.npz",
                    "-o",
                    tmp_path / "l.npz",
                    "--uvs",
                    tmp_path / "uv.glb",
                    "--lobes",
                    "1",
                    "--quiet",
                ]
            ]
        )
        == 0
    )
    from prtkit.kinds.ldprt.model import load_ldprt_npz

    assert load_ldprt_npz(tmp_path / "l.npz").meta["frame"] == "uv"
    r = run_prtkit([str(a) for a in ["ldprt", t / "b.npz", "-o", tmp_path / "o.npz", "--uvs", t / "m.ply"]])
    assert_refused(r, tmp_path, [tmp_path / "o.npz"], "TEXCOORD_0")


@pytest.mark.parametrize(
    "change, message",
    [
        ({"ldprt_axes": np.full((169, 1, 3), 2.0, np.float32)}, "unit vectors"),
        ({"ldprt_axes": np.zeros((5, 1, 3), np.float32)}, "expected 169 rows"),
        ({"ldprt_coeffs": np.zeros((169, 1, 1, 2), np.float32)}, "ldprt_coeffs has shape"),
        ({"ldprt_neighbours": np.full(169, 999, np.int32)}, "ldprt_neighbours"),
        ({"convention": np.array("other")}, "unknown SH convention"),
    ],
)
def test_bad_ldprt_files_are_refused(files, tmp_path, change, message):
    from prtkit.io.npz import NpzReader, deterministic_npz

    t = files
    if not (t / "l1.npz").exists():
        assert main([str(x) for x in ["ldprt", t / "b.npz", "-o", t / "l1.npz", "--lobes", "1", "--quiet"]]) == 0
    with NpzReader(t / "l1.npz") as z:
        arrays = {name: z.read(name) for name in z.names}
    arrays.update(change)
    (tmp_path / "bad.npz").write_bytes(deterministic_npz(arrays))
    r = run_prtkit(["relight", str(tmp_path / "bad.npz"), "--light", str(t / "l.json"), "-o", str(tmp_path / "o.npz")])
    assert_refused(r, tmp_path, [tmp_path / "o.npz"], message)
