"""Write the dynamic-scene demo: three balls and the bunny moving over a floor, with a circling point light;
or, with ``--box``, a box rolling past the bunny (the shadow-field demo: ``prtkit animate --shadows fields``).

    python tools/make_demo_scene.py -o out/dynamic_scene.glb [--seconds 4] [--floor 24] [--box]

The scene is a plain glTF 2.0 .glb (node animations, KHR_lights_punctual), so
any glTF viewer plays it; ``prtkit animate`` shades it (docs/dynamic.md).
Deterministic: the same arguments give the same bytes.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import trimesh

from prtkit.geometry import load_mesh
from prtkit.io.atomic import atomic_write_bytes
from prtkit.io.gltf_scene import NodeSpec, scene_glb

ROOT = Path(__file__).resolve().parent.parent


def floor_grid(n: int, size: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(-size / 2, size / 2, n + 1)
    x, z = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return v, np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)])


def yaw_quat(angle: float) -> list[float]:
    return [0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2)]


def bunny_on_floor(height: float = 0.9) -> tuple[np.ndarray, np.ndarray]:
    """The bundled bunny, about ``height`` tall, standing on y = 0 at the origin."""
    bunny = load_mesh(ROOT / "assets" / "meshes" / "bunny.ply")
    lo, hi = bunny.positions.min(0), bunny.positions.max(0)
    centre = np.array([(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2])
    return (bunny.positions - centre) * (height / (hi - lo).max()), bunny.faces


def rolling_box(side: float, start: float, turns: int, z: float, keys_per_turn: int):
    """Key translations (K, 3) and rotation quaternions (K, 4) of a cube of ``side`` tumbling in +x over y = 0,
    a quarter turn about its leading bottom edge at a time, ``turns`` quarter turns from centre x = ``start``."""
    phi = np.linspace(0.0, turns * math.pi / 2, turns * keys_per_turn + 1)
    k = np.minimum(np.floor(phi / (math.pi / 2)), turns - 1)  # the quarter turn, i.e. the edge it pivots on
    local = phi - k * math.pi / 2
    pivot = start + side / 2 + k * side
    # The centre sits at (-side/2, side/2) from the pivot edge, turned clockwise (about -z) by the local angle.
    cx = pivot - side / 2 * np.cos(local) + side / 2 * np.sin(local)
    cy = side / 2 * np.cos(local) + side / 2 * np.sin(local)
    t = np.stack([cx, cy, np.full_like(cx, z)], 1)
    q = [[0.0, 0.0, -math.sin(a / 2), math.cos(a / 2)] for a in phi]  # about -z: rolling towards +x
    return t, q


def build_box(seconds: float, floor_n: int) -> bytes:
    """A floor, the bunny standing still and a 0.4 box rolling past it in front (8 quarter turns)."""
    fv, ff = floor_grid(floor_n, 4.0)
    bv, bf = bunny_on_floor()
    side, turns = 0.4, 8
    t, q = rolling_box(side, -turns * side / 2, turns, 0.7, 4)
    times = np.linspace(0.0, seconds, len(t))
    box = trimesh.creation.box(extents=(side, side, side))
    specs = [
        NodeSpec("floor", fv, ff, color=(0.8, 0.8, 0.8)),
        NodeSpec("bunny", bv, bf, color=(0.85, 0.75, 0.6)),
        NodeSpec("box", np.asarray(box.vertices), np.asarray(box.faces), color=(0.3, 0.45, 0.9),
                 translation=tuple(t[0]), rotation=tuple(q[0]), times=times, translations=t, rotations=q),
    ]  # fmt: skip
    return scene_glb(specs)


def build(seconds: float, floor_n: int) -> bytes:
    keys = 25
    times = np.linspace(0.0, seconds, keys)
    phase = 2 * math.pi * times / seconds
    fv, ff = floor_grid(floor_n, 4.0)
    specs = [NodeSpec("floor", fv, ff, color=(0.8, 0.8, 0.8))]
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.25)
    colors = [(0.9, 0.3, 0.25), (0.3, 0.8, 0.35), (0.3, 0.45, 0.9)]
    for i, col in enumerate(colors):
        a = phase + 2 * math.pi * i / 3
        radius = 1.1 + 0.2 * i
        height = 0.3 + 0.35 * np.abs(np.sin(2 * a))  # bouncing
        path = np.stack([radius * np.cos(a), height, radius * np.sin(a)], 1)
        specs.append(
            NodeSpec(
                f"ball{i}",
                np.asarray(ball.vertices),
                np.asarray(ball.faces),
                color=col,
                translation=tuple(path[0]),
                times=times,
                translations=path,
            )
        )
    pos, bunny_faces = bunny_on_floor(0.9)
    rot = [yaw_quat(float(p)) for p in phase / 2]
    specs.append(
        NodeSpec(
            "bunny",
            pos,
            bunny_faces,
            color=(0.85, 0.75, 0.6),
            times=times,
            translations=np.stack([0.25 * np.sin(phase), np.zeros(keys), 0.25 * np.cos(phase)], 1),
            rotations=rot,
        )
    )
    lamp = np.stack([1.6 * np.cos(-phase), np.full(keys, 1.8), 1.6 * np.sin(-phase)], 1)
    light = {"type": "point", "color": [1.0, 0.85, 0.6], "intensity": 3.0, "name": "lamp"}
    specs.append(NodeSpec("lamp", light=light, translation=tuple(lamp[0]), times=times, translations=lamp))
    return scene_glb(specs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--output", type=Path, default=Path("out/dynamic_scene.glb"))
    ap.add_argument("--seconds", type=float, default=4.0, help="length of the loop (default 4)")
    ap.add_argument("--floor", type=int, default=24, help="floor grid cells per side (default 24)")
    ap.add_argument("--box", action="store_true", help="a box rolling past the bunny instead (shadow-field demo)")
    args = ap.parse_args()
    args.output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(args.output, (build_box if args.box else build)(args.seconds, args.floor))
    print(args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
