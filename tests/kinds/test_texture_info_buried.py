"""``prtkit info`` of a texture bake: the buried-texel count of an .npz, and "unknown" (JSON null) for a .glb,
which stores no per-texel flags (it used to claim 0)."""

from __future__ import annotations

import json

import trimesh

from prtkit.cli import main
from prtkit.kinds.registry import load_any_bake


def test_buried_count_known_for_npz_unknown_for_glb(tmp_path, capsys):
    trimesh.creation.icosphere(subdivisions=1).export(tmp_path / "ico.ply")
    fast = ["--texture", "16", "--rays", "16", "--order", "2", "--seed", "0", "--threads", "1", "-q"]
    for suffix in (".npz", ".glb"):
        assert main(["bake", str(tmp_path / "ico.ply"), "-o", str(tmp_path / f"t{suffix}"), *fast]) == 0
    capsys.readouterr()
    assert main(["info", str(tmp_path / "t.npz"), "--json"]) == 0
    npz = json.loads(capsys.readouterr().out)
    assert npz["buried_texels"] == int(load_any_bake(tmp_path / "t.npz").buried.sum())
    assert main(["info", str(tmp_path / "t.glb"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["buried_texels"] is None
    assert main(["info", str(tmp_path / "t.glb")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "buried_texels" in x)
    assert line.strip() == "buried_texels: unknown"
