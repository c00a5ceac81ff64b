"""The viewer's bake reader (viewer/src/kinds/sh/bake_glb.js) against .glb files written by the prtkit CLI.

Bakes a small icosphere with ``prtkit bake`` / ``prtkit compress`` (the CLI's main, in-process: a few
seconds) twice, as .glb and as .npz (the CLI is deterministic for a given --seed), writes the .npz
contents -- read by numpy, not by any prtkit or JavaScript reader -- into cases.json, and runs
``node --test viewer/tests/bake_glb.test.mjs`` with PRTKIT_BAKE_GLB_DIR naming the folder: the node
test reads each .glb with the viewer's reader and compares every array.  Cases: dense diffuse (3
channels with the intermediate sets of --store-all; 1 channel), glossy transfer matrices (3
channels), CPCA-compressed at 8, 16 and 32 bits (the 32-bit one VQ, --pca 0), and files that are
not prtkit bakes (a clear error).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import trimesh

from prtkit.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[2]
VIEWER = ROOT / "viewer"
NODE = shutil.which("node")

BAKES = {
    # name: prtkit bake options (MESH -o NAME.glb|.npz are added)
    "diffuse_rgb": ["--mode", "interreflected", "--store-all", "--channels", "3", "--order", "3"],
    "diffuse_grey": ["--mode", "shadowed", "--channels", "1", "--order", "2"],
    "glossy": ["--material", "glossy", "--mode", "shadowed", "--channels", "3", "--order", "3", "--lobe", "blinn:24"],
}
COMPRESSED = {
    # name: (bake compressed, prtkit compress options)
    "cpca8": ("diffuse_rgb", ["--clusters", "4", "--pca", "3", "--bits", "8"]),
    "cpca16": ("diffuse_rgb", ["--clusters", "3", "--pca", "5", "--bits", "16"]),
    "cpca32": ("diffuse_rgb", ["--clusters", "2", "--pca", "0", "--bits", "32"]),
    # the opt-in layout (normalized SHORT weights; .glb only, the .npz is the same bake)
    "cpca16n": ("diffuse_rgb", ["--clusters", "3", "--pca", "5", "--bits", "16", "--glb-weights", "normalized"]),
}


def _prtkit(*args: str) -> None:
    assert cli_main(list(args)) == 0, f"prtkit {' '.join(args)} failed"


def _flat(a) -> list:
    return np.asarray(a, np.float64).ravel().tolist()


def _case(npz: Path, glb: Path) -> dict:
    """What the .glb must hold, from numpy's reading of the same bake as .npz."""
    with np.load(npz, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    meta = json.loads(str(d["meta"]))
    pos = d["positions"].astype(np.float64)
    lo, hi = pos.min(0), pos.max(0)
    centre = 0.5 * (lo + hi)
    case = {
        "glb": glb.name,
        "order": int(d["order"]),
        "mode": str(d["mode"]),
        "channels": None,
        "positions": _flat(d["positions"]),
        "normals": _flat(d["normals"]),
        "faces": d["faces"].astype(np.int64).ravel().tolist(),
        "centre": centre.tolist(),
        "radius": float(np.sqrt(((pos - centre) ** 2).sum(1).max())),
        "material": None,
        "sets": {},
        "compression": None,
    }
    material = meta.get("material")
    if material and material.get("type") == "glossy":
        # Colours as 3 values, as the reader gives them (glossy.js materialFromMeta).
        colour = {k: np.broadcast_to(np.asarray(material[k], np.float64), 3).tolist() for k in ("diffuse", "specular")}
        case["material"] = {**material, **colour}
    if "cpca_labels" in d:
        shape = [int(x) for x in d["cpca_shape"]]
        bases = d["cpca_bases"]
        case["channels"] = shape[0]
        case["compression"] = {
            "bits": int(d["cpca_bits"]),
            "clusters": int(d["cpca_means"].shape[0]),
            "pca": int(bases.shape[1]),
            "shape": shape,
            "labels": d["cpca_labels"].astype(np.int64).ravel().tolist(),
            **{k: _flat(d[f"cpca_{k}"]) for k in ("weights", "means", "bases")},
            **{
                k: _flat(d[f"cpca_{k}"]) if f"cpca_{k}" in d else None
                for k in ("weight_scale", "mean_scale", "basis_scale")
            },
        }
    else:
        case["channels"] = int(d["transfer"].shape[1])
        case["sets"][case["mode"]] = _flat(d["transfer"])
        for k in d:
            if k.startswith("transfer_"):
                case["sets"][k[len("transfer_") :]] = _flat(d[k])
    return case


@pytest.mark.skipif(NODE is None, reason="node is not installed (the viewer needs Node 20)")
def test_viewer_glb_reader_matches_numpy(tmp_path):
    if not (VIEWER / "node_modules" / "three").is_dir():
        pytest.skip("viewer/node_modules is missing (cd viewer && npm ci)")
    mesh = tmp_path / "ico.ply"
    trimesh.creation.icosphere(subdivisions=2).export(mesh)
    common = ["--rays", "16", "--seed", "0", "--threads", "1", "--quiet"]
    for name, opts in BAKES.items():
        for ext in (".glb", ".npz"):
            _prtkit("bake", str(mesh), "-o", str(tmp_path / f"{name}{ext}"), *opts, *common)
    for name, (src, opts) in COMPRESSED.items():
        for ext in (".glb", ".npz"):
            out = str(tmp_path / f"{name}{ext}")
            o = opts if ext == ".glb" else [x for x in opts if x not in ("--glb-weights", "normalized")]
            _prtkit("compress", str(tmp_path / f"{src}.npz"), "-o", out, *o, "--seed", "0", "--quiet")
    cases = {name: _case(tmp_path / f"{name}.npz", tmp_path / f"{name}.glb") for name in [*BAKES, *COMPRESSED]}
    assert cases["diffuse_rgb"]["sets"].keys() == {"unshadowed", "shadowed", "interreflected"}
    assert {cases[n]["compression"]["bits"] for n in COMPRESSED} == {8, 16, 32}

    # Files that are not prtkit bakes: the reader's message says what is wrong (the page shows it).
    (tmp_path / "plain.glb").write_bytes(trimesh.creation.box().export(file_type="glb"))
    (tmp_path / "garbage.glb").write_bytes(b"this is not a glTF file\n" * 20)
    (tmp_path / "truncated.glb").write_bytes((tmp_path / "diffuse_rgb.glb").read_bytes()[:3000])
    broken = {
        "plain.glb": ["plain.glb holds no PRT data", "prtkit bake"],
        "garbage.glb": ["garbage.glb is not a readable glTF file", "prtkit bake"],
        "truncated.glb": ["truncated.glb is not a readable glTF file"],
    }
    (tmp_path / "cases.json").write_text(json.dumps({"cases": cases, "broken": broken}))

    r = subprocess.run(
        [NODE, "--test", "viewer/tests/bake_glb.test.mjs"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PRTKIT_BAKE_GLB_DIR": str(tmp_path)},
    )
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    n = len(cases) + 1  # one test per bake, one for the broken files
    assert "# fail 0" in r.stdout and f"# pass {n}\n" in r.stdout and "# skipped 0" in r.stdout, r.stdout[-2000:]
