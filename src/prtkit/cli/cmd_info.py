"""prtkit info: what a prtkit file holds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError


def register(sub) -> None:
    p = sub.add_parser(
        "info",
        help="print what a bake, light or mesh file holds",
        description="Print what FILE holds: a bake (SH, wavelet, texture-space, LDPRT; .npz or .glb), "
        "a light (light JSON or wavelet light .npz), or a mesh (.obj/.ply/.stl/.off/.gltf, or a .glb "
        "that is not a bake).",
    )
    p.add_argument("file", metavar="FILE", help="a bake, light or mesh file")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def describe(path) -> dict:
    from ..kinds.registry import load_any_bake
    from ..kinds.texture.model import TextureBake, texture_summary
    from ..kinds.wavelet.model import WaveletBake, wavelet_summary
    from ..lights.wavelet import is_wavelet_light, load_wavelet_light

    p = Path(path)
    if not p.is_file():
        raise InputError(p, "no such file")
    if p.suffix.lower() == ".json":
        from ..lights.io import load_light

        L = load_light(p)
        return {
            "file": str(p),
            "kind": "SH light",
            "order": int(round(L.shape[0] ** 0.5)),
            "dc_radiance_rgb": [float(x) for x in L[0] / (2 * np.sqrt(np.pi))],
        }
    if is_wavelet_light(p):
        wl = load_wavelet_light(p)
        return {
            "file": str(p),
            "kind": "wavelet light",
            "basis": "wavelet",
            "cube_size": wl.size,
            "terms": wl.terms,
            "coefficients": 6 * wl.size**2,
            "weighting": wl.weighting,
        }
    from ..kinds.ldprt.glb import is_ldprt_file

    if is_ldprt_file(p):  # zonal lobes (docs/ldprt.md)
        from .info_ldprt import describe_ldprt

        return describe_ldprt(p)
    from ..geometry import MESH_SUFFIXES

    if p.suffix.lower() in MESH_SUFFIXES and p.suffix.lower() != ".glb":
        return describe_mesh(p)
    try:
        any_bake = load_any_bake(p)
    except InputError as exc:
        # A plain glTF binary (no prtkit block on its mesh) is a mesh, as prtkit bake reads it.
        if p.suffix.lower() == ".glb" and exc.problem.startswith("not a prtkit bake"):
            return describe_mesh(p)
        raise
    if isinstance(any_bake, TextureBake):
        return {"file": str(p), **texture_summary(any_bake)}
    if isinstance(any_bake, WaveletBake):
        return {
            "file": str(p),
            "kind": "PRT bake",
            "vertices": any_bake.n_vertices,
            "faces": int(any_bake.faces.shape[0]),
            **wavelet_summary(any_bake),
            **{k: v for k, v in any_bake.meta.items() if k not in ("basis", "cube_size", "bits")},
        }
    b = any_bake
    t = b.transfer
    return {
        "file": str(p),
        "kind": "PRT bake",
        "vertices": b.n_vertices,
        "faces": int(b.faces.shape[0]),
        "order": b.order,
        "coefficients": b.order**2,
        "channels": b.channels,
        "mode": b.mode,
        "sets": {k: list(v.shape) for k, v in b.sets.items()},
        "convention": b.convention,
        "transfer_bytes": int(sum(v.nbytes for v in b.sets.values())),
        **(
            {"mean_dc": float(t[:, :, 0].mean())}
            if t.ndim == 3
            else {
                "transfer": "matrices (order**2 x order**2 per channel)",
                "mean_trace": float(np.trace(t, axis1=2, axis2=3).mean()),
            }
        ),
        **{k: v for k, v in b.meta.items()},
        **(
            {
                "compressed_bytes": b.compressed.nbytes(),
                "compression_ratio": round(t.astype(np.float32).nbytes / b.compressed.nbytes(), 2),
            }
            if b.compressed is not None
            else {}
        ),
    }


def describe_mesh(p: Path) -> dict:
    """What :func:`prtkit.geometry.load_mesh` reads from mesh file ``p`` (as ``prtkit bake`` would)."""
    from ..geometry import load_mesh

    m = load_mesh(p)
    lo, hi = (m.positions.min(0), m.positions.max(0)) if m.n_vertices else (np.zeros(3), np.zeros(3))
    return {
        "file": str(p),
        "kind": "mesh",
        "vertices": m.n_vertices,
        "faces": m.n_faces,
        "normals": m.stats.get("normals", "from file"),
        "degenerate_faces": int(m.stats.get("degenerate_faces", 0)),
        "vertex_albedo": m.albedo is not None,
        "uvs": m.uvs is not None,
        "bounds_min": [float(x) for x in lo],
        "bounds_max": [float(x) for x in hi],
    }


def run(args) -> int:
    d = describe(args.file)
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        width = max(len(k) for k in d)  # keys right-aligned to the longest: the colons line up
        for k, v in d.items():
            print(f"{k:>{width}}: {'unknown' if v is None else v}")  # JSON says null
    return 0
