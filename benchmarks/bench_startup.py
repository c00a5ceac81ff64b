"""Start-up (issues 19, 30): whole-process times of ``prtkit --version``, ``--help``, ``bake --help`` and small bakes.

Each command runs as a fresh process several times, interleaved; best and median wall seconds
and the CPU seconds (user + system, all threads) of the best run are reported with the load
average, since these machines are shared.  Targets on the 2-core development machine:
``--version`` < 0.2 s, ``prtkit --help`` and ``prtkit bake --help`` <= 0.15 s (issue 30: the parsers
are built without numerical imports), and the bake (bunny, 28k vertices, shadowed, order 4, 32 rays)
< 0.8 s.  Each is printed beside ``python -c pass``, the floor no command can go under, as a
difference and as a ratio.  The bake's imports are listed too (the slowest packages from
``python -X importtime``).  The children may write their ``.pyc`` files (``PYTHONDONTWRITEBYTECODE`` is
dropped), as an installed package has them: otherwise each run would compile every module again.

Issue 30: the bunny in every mesh format users have (OBJ ``v``/``vn`` with ``f a//a``, OBJ
``v``/``vt``/``vn`` with ``f a/b/c``, binary and ASCII PLY, binary STL, OFF), each baked with
``--rays 16 --order 3`` through the fast readers and, side by side in the same run, through trimesh
(the same command with ``prtkit.geometry.mesh.read_fast`` replaced by one that reads nothing, so
``load_mesh`` falls back as it does for a layout the fast readers do not take).  The ratio is fast
over trimesh, best against best; the import time of trimesh alone is reported too.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
#: ``python -c`` of a bake through trimesh: the fast readers read nothing.
_FALLBACK = (
    "import sys\nimport prtkit.geometry.mesh as m\nm.read_fast = lambda p: None\n"
    "from prtkit.cli import main\nsys.exit(main(sys.argv[1:]))"
)
#: The children's environment: bytecode cached as in an installed package (the first, warming run writes it).
_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
#: The commands answered without a bake: only these run with ``--quick``.
QUICK = ("python -c pass", "prtkit --version", "prtkit --help", "prtkit bake --help")


def _run(cmd: list[str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT, env=_ENV)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _slowest_imports(cmd: list[str], n: int = 8) -> list[tuple[str, float]]:
    r = subprocess.run([sys.executable, "-X", "importtime", *cmd], capture_output=True, text=True, cwd=ROOT, env=_ENV)
    rows = []
    for line in r.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            _, cumulative, name = line.split("|")
            if cumulative.strip().isdigit() and name.startswith(" ") and not name.startswith("  "):
                rows.append((name.strip(), int(cumulative) / 1e6))  # top-level imports only
    return sorted(rows, key=lambda x: -x[1])[:n]


def _num(a: np.ndarray) -> list[str]:
    return [" ".join(repr(float(x)) for x in row) for row in a]


def write_formats(folder: Path) -> dict[str, Path]:
    """The bunny in each format of issue 30, written with numpy from the bundled PLY (no trimesh)."""
    from prtkit.geometry import load_mesh

    m = load_mesh(BUNNY, crease_angle=180.0)
    pos, faces, nrm = m.positions, m.faces, m.normals
    uv = np.stack([0.5 + np.arctan2(pos[:, 0], pos[:, 2]) / (2 * np.pi), pos[:, 1] - pos[:, 1].min()], 1)
    v = [f"v {r}" for r in _num(pos)]
    vn = [f"vn {a:.6f} {b:.6f} {c:.6f}" for a, b, c in nrm]
    f1 = faces + 1
    out = {
        "OBJ v//vn": ("bunny_vn.obj", v + vn + [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in f1]),
        "OBJ v/vt/vn": (
            "bunny_vtvn.obj",
            v
            + [f"vt {a:.6f} {b:.6f}" for a, b in uv]
            + vn
            + [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in f1],
        ),
        "PLY ascii": (
            "bunny_ascii.ply",
            [
                "ply",
                "format ascii 1.0",
                f"element vertex {len(pos)}",
                "property float x",
                "property float y",
                "property float z",
                f"element face {len(faces)}",
                "property list uchar int vertex_indices",
                "end_header",
            ]
            + _num(pos.astype(np.float32))
            + [f"3 {a} {b} {c}" for a, b, c in faces],
        ),  # fmt: skip
        "OFF": (
            "bunny.off",
            ["OFF", f"{len(pos)} {len(faces)} 0", *_num(pos), *(f"3 {a} {b} {c}" for a, b, c in faces)],
        ),
    }
    paths = {"PLY binary": BUNNY}
    for label, (name, lines) in out.items():
        paths[label] = folder / name
        paths[label].write_text("\n".join(lines) + "\n")
    rec = np.zeros(len(faces), [("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = pos[faces]
    paths["STL binary"] = folder / "bunny.stl"
    paths["STL binary"].write_bytes(b"prtkit bench".ljust(80) + np.uint32(len(faces)).tobytes() + rec.tobytes())
    return paths


def _report(res: dict, key: str, rows: list[tuple[float, float]], base: float) -> float:
    walls = np.array([w for w, _ in rows])
    best = int(np.argmin(walls))
    res[key] = {
        "best_s": float(walls[best]),
        "median_s": float(np.median(walls)),
        "cpu_s": float(rows[best][1]),
        "over_python_s": float(walls[best] - base),
        "over_python_ratio": float(walls[best] / base),
    }
    print(
        f"  {key:42s} best {walls[best]:.3f} s, median {np.median(walls):.3f} s, CPU {rows[best][1]:.3f} s "
        f"({walls[best] - base:+.3f} s over python -c pass, {walls[best] / base:.1f}x)",
        flush=True,
    )
    return float(walls[best])


def run(repeats: int = 7, quick: bool = False) -> dict:
    """Every command ``repeats`` times; ``quick``: only the commands without a bake (:data:`QUICK`)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bunny.npz"
        prtkit = [sys.executable, "-m", "prtkit"]
        fallback = [sys.executable, "-c", _FALLBACK]
        cmds = {
            "python -c pass": [sys.executable, "-c", "pass"],
            "python -c 'import trimesh'": [sys.executable, "-c", "import trimesh"],
            "prtkit --version": [*prtkit, "--version"],
            "prtkit --help": [*prtkit, "--help"],
            "prtkit bake --help": [*prtkit, "bake", "--help"],
            "prtkit bake bunny --rays 32": [*prtkit, "bake", str(BUNNY), "-o", str(out), "--rays", "32", "--quiet"],
        }
        formats = {} if quick else write_formats(Path(tmp))
        for label, path in formats.items():
            bake = ["bake", str(path), "-o", str(out), "--rays", "16", "--order", "3", "--quiet"]
            cmds[f"{label}: fast"] = [*prtkit, *bake]
            cmds[f"{label}: trimesh"] = [*fallback, *bake]
        if quick:
            cmds = {k: c for k, c in cmds.items() if k in QUICK}
        for c in cmds.values():  # warm the file cache and the .pyc files
            _run(c)
        times: dict[str, list[tuple[float, float]]] = {k: [] for k in cmds}
        for _ in range(repeats):
            for k, c in cmds.items():
                times[k].append(_run(c))
        imports = [] if quick else _slowest_imports(cmds["prtkit bake bunny --rays 32"][1:])
        help_imports = _slowest_imports(cmds["prtkit --help"][1:])
    load = os.getloadavg()[0]
    res: dict = {"load_average_1min": load, "cores": os.cpu_count()}
    base = min(w for w, _ in times["python -c pass"])
    best = {k: _report(res, k, rows, base) for k, rows in times.items()}
    ratios = {}
    for label in formats:
        ratios[label] = best[f"{label}: fast"] / best[f"{label}: trimesh"]
        print(f"  {label:12s} bake --rays 16 --order 3: fast / trimesh = {ratios[label]:.2f}")
    res["fast_over_trimesh"] = ratios
    res["bake_slowest_imports_s"] = dict(imports)
    res["help_slowest_imports_s"] = dict(help_imports)
    if imports:
        print("  the bake's slowest imports: " + ", ".join(f"{n} {s:.3f} s" for n, s in imports))
    print("  prtkit --help's slowest imports: " + ", ".join(f"{n} {s:.3f} s" for n, s in help_imports))
    print(f"  load average {load:.1f} on {os.cpu_count()} cores", flush=True)
    return res


if __name__ == "__main__":
    run(quick="--quick" in sys.argv[1:])
