"""prtkit info: what a prtkit file holds."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import InputError, PrtkitError
from ._args import mesh_source
from .summary import add_quiet_arg


def register(sub) -> None:
    p = sub.add_parser(
        "info",
        help="print what a bake, light or mesh file holds",
        description="Print what FILE holds: a bake (SH, wavelet, texture-space, LDPRT; .npz or .glb), "
        "a light (light JSON or wavelet light .npz), or a mesh (.obj/.ply/.stl/.off/.gltf, or a .glb "
        "that is not a bake).",
    )
    p.add_argument(
        "file",
        nargs="?",
        type=mesh_source,
        metavar="FILE",
        help="a bake, light or mesh file (or a bundled mesh by name: prtkit info --data)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output: one JSON object on stdout")
    add_quiet_arg(p, "print nothing: the exit status says whether FILE can be read (0) or not (2)")
    p.add_argument(
        "--data",
        action="store_true",
        help="list the bundled data instead (HDRIs usable by name as --light NAME, meshes as MESH)",
    )
    p.set_defaults(func=run)


def describe(path) -> dict:
    """What ``path`` holds: a light, a bake of any kind (its kind's ``describe``), or a mesh."""
    import numpy as np

    from ..kinds.registry import describe as describe_bake
    from ..kinds.registry import light_kind

    p = Path(path)
    if not p.is_file():
        raise InputError(p, "no such file")
    lk = light_kind(p)
    if lk == "sh":
        from ..lights.io import load_light
        from ..sh import order_of

        L = load_light(p)
        return {
            "file": str(p),
            "kind": "SH light",
            "order": order_of(L.shape[0]),
            "dc_radiance_rgb": [float(x) for x in L[0] / (2 * np.sqrt(np.pi))],
        }
    if lk == "wavelet":
        from ..lights.wavelet import load_wavelet_light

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
    from ..geometry import MESH_SUFFIXES

    if p.suffix.lower() in MESH_SUFFIXES and p.suffix.lower() != ".glb":
        return describe_mesh(p)
    try:
        return describe_bake(p)
    except InputError as exc:
        # A plain glTF binary (no prtkit block on its mesh) is a mesh, as prtkit bake reads it.
        if p.suffix.lower() == ".glb" and exc.problem.startswith("not a prtkit bake"):
            return describe_mesh(p)
        raise


def describe_mesh(p: Path) -> dict:
    """What :func:`prtkit.geometry.load_mesh` reads from mesh file ``p`` (as ``prtkit bake`` would)."""
    import numpy as np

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


def bundled_data() -> dict:
    """The data shipped with prtkit, by name, with their paths: the bundled HDRIs (``--light NAME`` takes
    them) and meshes (``prtkit bake NAME`` takes them)."""
    from ..resources import bundled_hdris, bundled_meshes

    return {
        "hdris": {name: str(path) for name, path in bundled_hdris().items()},
        "meshes": {name: str(path) for name, path in bundled_meshes().items()},
    }


def run(args) -> int:
    if args.data == (args.file is not None):
        raise PrtkitError("info: give FILE or --data")
    if args.data:
        d = bundled_data()
        if args.json:
            print(json.dumps(d, indent=2))
        elif not args.quiet:
            for name, path in d["hdris"].items():
                print(f"hdri {name}: {path}")
            for name, path in d["meshes"].items():
                print(f"mesh {name}: {path}")
        return 0
    d = describe(args.file)
    if args.json:
        print(json.dumps(d, indent=2))
    elif not args.quiet:
        width = max(len(k) for k in d)  # keys right-aligned to the longest: the colons line up
        for k, v in d.items():
            print(f"{k:>{width}}: {'unknown' if v is None else v}")  # JSON says null
    return 0
