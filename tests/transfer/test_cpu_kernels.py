"""The same bake bytes whatever BLAS kernels the CPU runs (issue 32: bit-identity that depended on the CPU).

numpy's OpenBLAS picks its kernels by CPU (DYNAMIC_ARCH); they sum in different orders and fuse multiply-adds
or not, so a BLAS product over a block's rays gave other bytes on an AVX2 EPYC than on an AVX-512 Xeon.  The
same small bakes (diffuse shadowed and interreflected, streamed in ragged blocks, glossy, a lamp's SH and
wavelet source fields with per-corner emission and its self-lighting) run here in child
processes with OpenBLAS forced to each kernel this CPU can execute (``OPENBLAS_CORETYPE``), with numpy on its
baseline SIMD only, and with 1 or 2 BLAS threads; every run must give the bytes of the default run.  Kernels
the CPU lacks are skipped (a forced kernel it cannot run would crash): a machine narrows what it checks.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

#: OpenBLAS core type -> the CPU flags its kernels need (/proc/cpuinfo names).
CORETYPES = {"Prescott": {"pni"}, "Nehalem": {"ssse3", "sse4_2"}, "Sandybridge": {"avx"}, "Haswell": {"avx2", "fma"},
             "SkylakeX": {"avx512f", "avx512bw", "avx512vl"}}  # fmt: skip

SCRIPT = r"""
import hashlib, sys, tempfile
from pathlib import Path
import numpy as np
sys.path.insert(0, sys.argv[1])
from meshes import grid_plane, icosphere
from prtkit.kinds.sh.build import bake_mesh
from prtkit.scale.stream import bake_streamed
from prtkit.transfer import BakeOptions

from prtkit.transfer import GlossyMaterial

plane = grid_plane(6)
ball = icosphere(1, radius=0.4, center=(0, 0.5, 0))
h = hashlib.sha256()
# the vertex frames in float64 (a stacked 3 x 3 matmul here fused multiply-adds by OpenBLAS kernel)
from prtkit import sh
h.update(sh.euler_yxy_matrix(*np.random.default_rng(5).uniform(-4, 4, (3, 100000))).tobytes())
for mode in ("shadowed", "interreflected"):
    opt = BakeOptions(mode=mode, order=4, rays=37, bounces=1, channels=3, seed=3, quiet=True)
    bake = bake_mesh(plane, opt, blockers=[ball])
    for t in bake.sets.values():
        h.update(np.ascontiguousarray(t).tobytes())
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "s.npz"
        bake_streamed(plane, out, opt, blockers=[ball], block_rays=333)
        h.update(out.read_bytes())
gopt = BakeOptions(mode="shadowed", order=3, rays=16, seed=1, quiet=True)
g = bake_mesh(plane, gopt, material=GlossyMaterial.parse("phong:8"))
h.update(np.ascontiguousarray(g.transfer).tobytes())
# the lamps' bakes: SH and wavelet source fields (per-corner emission, as a texture gives) and the self-lighting
from prtkit.transfer.shadow_field import FieldOptions
from prtkit.transfer.source_field import bake_source_field
from prtkit.transfer.source_self import self_lighting
from prtkit.transfer.wavelet_field import WaveletFieldOptions
from prtkit.transfer.wavelet_source_field import bake_wavelet_source_field

corners = np.random.default_rng(2).uniform(0, 3, (len(ball.faces), 3, 3))
pos, tri = ball.positions, ball.faces
sf = bake_source_field(pos, tri, corners, FieldOptions(order=2, shells=2, n_theta=3, n_phi=4, rays=32))
h.update(sf.coeffs.tobytes())
wf = bake_wavelet_source_field(pos, tri, corners, WaveletFieldOptions(4, 24, shells=2, n_theta=3, n_phi=4))
for c in wf.channels:
    h.update(c.indices.tobytes() + c.values.tobytes())
h.update(self_lighting(pos, tri[:, ::-1], corners, pos[:8], -ball.normals[:8], rays=64).tobytes())
print(h.hexdigest())
"""


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    line = next((ln for ln in text.splitlines() if ln.startswith("flags")), "")
    return set(line.split(":", 1)[-1].split())


def _digest(env_extra: dict[str, str]) -> str:
    env = {**os.environ, **env_extra}
    tests = str(Path(__file__).resolve().parents[1])
    r = subprocess.run([sys.executable, "-c", SCRIPT, tests], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip()


@pytest.fixture(scope="module")
def default_digest() -> str:
    return _digest({})


@pytest.mark.parametrize("coretype", sorted(CORETYPES))
def test_each_blas_kernel_gives_the_same_bytes(coretype, default_digest):
    flags = _cpu_flags()
    if not flags:
        pytest.skip("no /proc/cpuinfo: cannot tell which kernels this CPU runs")
    if not CORETYPES[coretype] <= flags:
        pytest.skip(f"this CPU lacks {sorted(CORETYPES[coretype] - flags)} for OpenBLAS {coretype} kernels")
    assert _digest({"OPENBLAS_CORETYPE": coretype}) == default_digest


def test_numpys_narrowest_simd_gives_the_same_bytes(default_digest):
    # numpy's ufuncs dispatch to AVX2 or AVX-512 loops (X86_V3, X86_V4) by CPU: run on its baseline only.
    assert _digest({"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"}) == default_digest


@pytest.mark.parametrize("threads", ["1", "2"])
def test_blas_and_numba_threads_give_the_same_bytes(threads, default_digest):
    env = {"OPENBLAS_NUM_THREADS": threads, "NUMBA_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
    assert _digest(env) == default_digest
