"""Bake files (.npz, .glb): round trips, determinism, readers outside prtkit, corrupt input."""

import numpy as np
import pytest
import trimesh

from meshes import icosphere
from prtkit.errors import InputError
from prtkit.kinds.registry import load_bake, save_bake
from prtkit.kinds.sh.model import Bake


def make_bake(channels=3, order=3, extra=True):
    m = icosphere(1)
    rng = np.random.default_rng(0)
    t = rng.normal(size=(m.n_vertices, channels, order * order)).astype(np.float32)
    sets = {"interreflected": t}
    if extra:
        sets["shadowed"] = (t * 0.5).astype(np.float32)
    return Bake(
        m.positions, m.normals, m.faces, t, order, "interreflected", sets, {"rays": 64, "bounces": 2, "seed": 0}
    )


@pytest.mark.parametrize("suffix", [".npz", ".glb"])
def test_roundtrip_exact(tmp_path, suffix):
    b = make_bake()
    save_bake(tmp_path / f"b{suffix}", b)
    r = load_bake(tmp_path / f"b{suffix}")
    assert r.order == 3 and r.mode == "interreflected" and r.channels == 3
    assert np.array_equal(r.transfer, b.transfer)
    assert np.array_equal(r.sets["shadowed"], b.sets["shadowed"])
    assert np.array_equal(r.faces, b.faces)
    assert np.allclose(r.positions, b.positions, atol=1e-6)
    assert r.meta["rays"] == 64 and r.meta["bounces"] == 2


@pytest.mark.parametrize("suffix", [".npz", ".glb"])
def test_deterministic_bytes(tmp_path, suffix):
    b = make_bake()
    save_bake(tmp_path / f"a{suffix}", b)
    save_bake(tmp_path / f"b{suffix}", b)
    assert (tmp_path / f"a{suffix}").read_bytes() == (tmp_path / f"b{suffix}").read_bytes()


def test_npz_keys_and_glb_readable_by_others(tmp_path):
    b = make_bake(channels=1, order=4, extra=False)
    save_bake(tmp_path / "b.npz", b)
    with np.load(tmp_path / "b.npz") as z:
        assert {"positions", "normals", "faces", "transfer", "order", "mode", "bounces", "rays", "convention"} <= set(
            z.files
        )
        assert z["transfer"].dtype == np.float32 and z["transfer"].shape == (b.n_vertices, 1, 16)
    save_bake(tmp_path / "b.glb", b)
    scene = trimesh.load(tmp_path / "b.glb", process=False)
    geom = list(scene.geometry.values())[0]
    assert len(geom.vertices) == b.n_vertices and len(geom.faces) == len(b.faces)


def test_bad_bake_files(tmp_path):
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    b = make_bake()
    save_bake(tmp_path / "ok.npz", b)
    with np.load(tmp_path / "ok.npz") as z:
        d = dict(z)
    d["transfer"] = d["transfer"][:, :, :5]
    np.savez(tmp_path / "shape.npz", **d)
    d = dict(np.load(tmp_path / "ok.npz"))
    d["transfer"][0, 0, 0] = np.nan
    np.savez(tmp_path / "nan.npz", **d)
    trimesh.creation.box().export(tmp_path / "plain.glb")
    save_bake(tmp_path / "ok.glb", b)
    (tmp_path / "trunc.glb").write_bytes((tmp_path / "ok.glb").read_bytes()[:1000])
    cases = {
        "junk.npz": "cannot read",
        "other.npz": "not a prtkit bake",
        "shape.npz": "shape",
        "nan.npz": "NaN",
        "plain.glb": "not a prtkit bake",
        "trunc.glb": "trunc.glb",
        "missing.npz": "no such file",
    }
    for name, match in cases.items():
        with pytest.raises(InputError, match=match) as exc:
            load_bake(tmp_path / name)
        assert str(exc.value).startswith(str(tmp_path / name))


def test_outputs_get_normal_permissions(tmp_path):
    import os

    old = os.umask(0o022)
    try:
        save_bake(tmp_path / "p.npz", make_bake())
    finally:
        os.umask(old)
    assert (tmp_path / "p.npz").stat().st_mode & 0o777 == 0o644  # not mkstemp's 0600
