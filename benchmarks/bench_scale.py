"""Scale benchmark (issue 19): peak memory against vertex count, Dask throughput, batch against processes.

Side by side in one run, every bake a separate ``prtkit bake`` process:

* **Peak resident size** (``ru_maxrss`` of the child, from ``wait4``) of streamed
  bakes (``--stream``, order 4, grey, shadowed) against the vertex count, on
  synthetic meshes made of copies of the bunny subdivided by midpoints
  (``assets/meshes/bunny.ply``; written as .glb with normals), next to the
  budget of issue 19: 1 GB + 1.5 x the output's size.  ``PRTKIT_BENCH_SCALE``
  picks the sizes: ``quick`` (0.1M, 0.45M; the default of ``make bench``),
  ``full`` (1M, 4M, 10M at 256 rays; tens of minutes on 2 cores).
* **Dask throughput**: the same streamed bake with ``--scheduler local:1`` and
  ``local:2`` (rays per second of the whole process, cluster start included,
  and of the bake alone from its summary line), against the local threads.
* **Batch**: 100 small meshes (a sphere of 642 vertices, moved) in one
  ``prtkit bake A B C ... --out-dir`` against 100 separate ``prtkit bake`` processes.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
PRTKIT = [sys.executable, "-m", "prtkit"]

#: (vertex count target, rays) of each size set.
SIZES = {"quick": [(100_000, 64), (450_000, 64)], "full": [(1_000_000, 256), (4_000_000, 256), (10_000_000, 256)]}


def subdivide(positions: np.ndarray, faces: np.ndarray):
    """One midpoint subdivision (each triangle into four; shared edges get one new vertex)."""
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    mid = len(positions) + inverse.reshape(3, -1).T  # (F, 3): the midpoints of edges 01, 12, 20
    pos = np.vstack([positions, 0.5 * (positions[unique[:, 0]] + positions[unique[:, 1]])])
    a, b, c = faces.T
    ab, bc, ca = mid.T
    f = np.concatenate([np.c_[a, ab, ca], np.c_[ab, b, bc], np.c_[ca, bc, c], np.c_[ab, bc, ca]])
    return pos, f


def scale_mesh(target: int, path: Path) -> int:
    """Write ``path`` (.glb): copies of the bunny, subdivided until a copy has >= target/9 vertices,
    side by side in a row, enough copies for >= ``target`` vertices; returns the vertex count."""
    from prtkit.geometry import load_mesh
    from prtkit.geometry.mesh import angle_weighted_normals
    from prtkit.io.glb_builder import GlbBuilder

    m = load_mesh(BUNNY)
    pos, faces = m.positions, m.faces
    while len(pos) * 9 < target:
        pos, faces = subdivide(pos, faces)
    copies = -(-target // len(pos))
    normals = angle_weighted_normals(pos, faces)
    width = 1.2 * float(np.ptp(pos[:, 0]))
    allp = np.vstack([pos + (i * width, 0, 0) for i in range(copies)]).astype(np.float32)
    alln = np.tile(normals, (copies, 1)).astype(np.float32)
    allf = np.vstack([faces + i * len(pos) for i in range(copies)]).astype(np.uint32)
    import pygltflib as g

    b = GlbBuilder()
    attrs = {
        "POSITION": b.add(allp, "VEC3", g.FLOAT, g.ARRAY_BUFFER, minmax=True),
        "NORMAL": b.add(alln, "VEC3", g.FLOAT, g.ARRAY_BUFFER),
    }
    idx = b.add(allf.reshape(-1, 1), "SCALAR", g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER)
    path.write_bytes(b.single_mesh(attrs, idx, {}, name="bunnies"))
    return len(allp)


def timed_process(cmd: list[str]) -> tuple[float, float, str]:
    """(wall seconds, peak resident bytes, stderr) of a child process, measured with wait4."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read() if proc.stderr else ""
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {err.strip()[-300:]}")
    return seconds, usage.ru_maxrss * 1024.0, err


def bake_seconds(stderr: str) -> float | None:
    """The seconds of the bake itself, from prtkit's summary line."""
    m = re.search(r"\) in ([0-9.]+) s", stderr)
    return float(m.group(1)) if m else None


def _child(mesh_path: str, out: str, rays: int, resume: bool = False) -> None:
    """In a child: load, then bake streamed with the peak (VmHWM) reset in between, so the bake's own
    peak is told apart from the mesh loader's; prints both and the seconds of each, as JSON."""
    import gc
    import json

    from prtkit.geometry import load_mesh
    from prtkit.scale.stream import bake_streamed
    from prtkit.transfer import BakeOptions

    t0 = time.perf_counter()
    mesh = load_mesh(mesh_path)
    load_s, load_peak = time.perf_counter() - t0, _vm("VmHWM")
    gc.collect()  # what bake_streamed does first: the loader's reference cycles go
    Path("/proc/self/clear_refs").write_text("5")  # resets VmHWM to the current resident size
    base = _vm("VmRSS")
    t0 = time.perf_counter()
    r = bake_streamed(mesh, out, BakeOptions(mode="shadowed", order=4, rays=rays), source=mesh_path, resume=resume)
    bake_s = time.perf_counter() - t0
    print(json.dumps(dict(load_peak=load_peak, load_s=load_s, rss_after_load=base, bake_peak=_vm("VmHWM"),
                          bake_s=bake_s, resumed_blocks=r.resumed_blocks, blocks=r.blocks)))  # fmt: skip


def _vm(key: str) -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return float(line.split()[1]) * 1024
    return float("nan")


def peak_memory(tmp: Path, sizes) -> list[dict]:
    import json

    rows = []
    for target, rays in sizes:
        mesh = tmp / f"scale_{target}.glb"
        v = scale_mesh(target, mesh)
        out = tmp / f"scale_{target}.npz"
        cmd = [sys.executable, "-m", "benchmarks.bench_scale", "--child", str(mesh), str(out), str(rays)]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, cwd=ROOT)
        text = proc.stdout.read() if proc.stdout else ""
        _, status, usage = os.wait4(proc.pid, 0)
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed")
        row = json.loads(text.strip().splitlines()[-1])
        size = out.stat().st_size
        # ru_maxrss is the kernel's high-water mark, which the child reset after loading: the whole
        # process's peak is the larger of the two phases'.
        peak = max(usage.ru_maxrss * 1024.0, row["load_peak"], row["bake_peak"])
        row.update(vertices=v, rays=rays, seconds=time.perf_counter() - t0, process_peak=peak)
        row.update(output_bytes=size, budget=1e9 + 1.5 * size)
        rows.append(row)
        print(
            f"  {v:>10,} vertices x {rays} rays: output {size / 1e9:.2f} GB, budget {row['budget'] / 1e9:.2f} GB; "
            f"process peak {row['process_peak'] / 1e9:.2f} GB (loading the mesh: {row['load_peak'] / 1e9:.2f} GB "
            f"in {row['load_s']:.0f} s), bake and write: peak {row['bake_peak'] / 1e9:.2f} GB "
            f"({row['bake_peak'] / row['budget']:.0%} of the budget) in {row['bake_s']:.0f} s",
            flush=True,
        )
        out.unlink()
        mesh.unlink()
    return rows


def dask_throughput(tmp: Path) -> dict:
    mesh = tmp / "dask.glb"
    v = scale_mesh(100_000, mesh)
    rays = 64
    res = {}
    for label, extra in (
        ("threads", []),
        ("dask_1", ["--scheduler", "local:1"]),
        ("dask_2", ["--scheduler", "local:2"]),
    ):
        out = tmp / f"{label}.npz"
        cmd = [*PRTKIT, "bake", str(mesh), "-o", str(out), "--rays", str(rays), "--stream", *extra]
        seconds, _, err = timed_process(cmd)
        bake = bake_seconds(err) or seconds
        res[label] = dict(seconds=seconds, bake_seconds=bake, mrays_per_s=v * rays / bake / 1e6)
        print(f"  {label:8s}: {seconds:5.1f} s whole, bake {bake:5.1f} s = {v * rays / bake / 1e6:.2f} Mrays/s")
    same = (tmp / "threads.npz").read_bytes() == (tmp / "dask_2.npz").read_bytes()
    res["identical"] = same
    res["dask2_over_dask1"] = res["dask_1"]["bake_seconds"] / res["dask_2"]["bake_seconds"]
    print(f"  2 workers / 1 worker: {res['dask2_over_dask1']:.2f}x; dask output identical to threads: {same}")
    return res


def batch_vs_processes(tmp: Path, n: int = 100) -> dict:
    import trimesh

    folder = tmp / "small"
    folder.mkdir()
    sphere = trimesh.creation.icosphere(subdivisions=3)
    paths = []
    for i in range(n):
        p = folder / f"m{i:03d}.ply"
        trimesh.Trimesh(sphere.vertices + (0, i * 0.01, 0), sphere.faces, process=False).export(p)
        paths.append(str(p))
    common = ["--rays", "32", "--quiet"]
    (tmp / "batch").mkdir()
    t0 = time.perf_counter()
    subprocess.run([*PRTKIT, "bake", *paths, "--out-dir", str(tmp / "batch"), *common], check=True)
    batch = time.perf_counter() - t0
    (tmp / "single").mkdir()
    t0 = time.perf_counter()
    for p in paths:
        subprocess.run([*PRTKIT, "bake", p, "-o", str(tmp / "single" / (Path(p).stem + ".npz")), *common], check=True)
    single = time.perf_counter() - t0
    print(f"  {n} meshes: one batch {batch:.1f} s, {n} processes {single:.1f} s: {single / batch:.1f}x (target >= 5x)")
    return dict(meshes=n, batch_seconds=batch, processes_seconds=single, speedup=single / batch)


def run(scale: str | None = None) -> dict:
    scale = scale or os.environ.get("PRTKIT_BENCH_SCALE", "quick")
    with tempfile.TemporaryDirectory(prefix="prtkit-bench-scale-") as d:
        tmp = Path(d)
        print(f"peak resident size of streamed bakes ({scale}):")
        memory = peak_memory(tmp, SIZES[scale])
        print("dask throughput (100k vertices, 64 rays):")
        dask = dask_throughput(tmp)
        print("batch against separate processes:")
        batch = batch_vs_processes(tmp)
    return {"memory": memory, "dask": dask, "batch": batch}


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        _child(sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5:6] == ["resume"])
    else:
        print(run(sys.argv[1] if len(sys.argv) > 1 else None))
