"""Dense T.L relight: the same bits from the numba kernels and numpy, on any CPU and thread count.

The relight of a bake is a product every command writes (relight, render's vertex colours, the viewer's
files): its bytes must not depend on the machine.  Before, the numba kernels ran with fastmath (LLVM
summed each vertex's row in SIMD partial sums of the CPU's width and fused multiply-adds) and numpy used a
BLAS product (summed in an order OpenBLAS's CPU-specific kernels choose).  The reference is a float64 sum
written here; the children change the CPU features numba and numpy may use, and the thread count.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

import children
from prtkit.relight import kernels

CASES = [(1, 2), (1, 5), (3, 3), (3, 6)]  # (channels, order)


def _data(channels, order, v=6000, seed=0):
    rng = np.random.default_rng(seed + 10 * order + channels)
    t = rng.normal(size=(v, channels, order * order)).astype(np.float32)
    light = rng.normal(size=(order * order, 3)).astype(np.float32)
    return t, light


@pytest.mark.parametrize("channels, order", CASES)
def test_numba_and_numpy_give_the_same_bits_close_to_float64(channels, order):
    t, light = _data(channels, order)
    by_numpy = kernels.dense(t, light, "numpy")
    by_numba = kernels.dense(t, light, "numba")
    if kernels._KERNELS is None:
        pytest.skip(f"numba is not usable here: {kernels._FAILED}")
    assert by_numba.tobytes() == by_numpy.tobytes()
    t64 = t.astype(np.float64)
    ref = np.einsum("vck,kc->vc", np.broadcast_to(t64, (len(t), 3, order * order)) if channels == 1 else t64, light)
    bound = np.einsum("vck,kc->vc", np.abs(np.broadcast_to(t64, ref.shape + (order * order,))), np.abs(light))
    assert np.all(np.abs(by_numpy - ref) <= bound * order * order * 2.0**-23)


CHILD = """
import hashlib, sys
import numpy as np
sys.path.insert(0, {tests!r})
from relight.test_dense_bits import CASES, _data
from prtkit.relight import kernels
h = hashlib.sha256()
for channels, order in CASES:
    t, light = _data(channels, order)
    for backend in ("numpy", "numba"):
        h.update(kernels.dense(t, light, backend).tobytes())
print(h.hexdigest())
"""


def _digest(extra):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_NUM_THREADS", "NUMBA_CPU_NAME")}
    env.update(extra)
    tests = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = children.start(
        [sys.executable, "-c", CHILD.format(tests=tests)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env=env,
    )  # fmt: skip
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-2000:]
    return out.strip()


def test_the_same_bytes_with_other_cpu_features_and_threads():
    h = hashlib.sha256()
    for channels, order in CASES:
        t, light = _data(channels, order)
        for backend in ("numpy", "numba"):
            h.update(kernels.dense(t, light, backend).tobytes())
    other = {
        "NUMBA_CPU_NAME": "generic",  # no AVX: other vector widths, no FMA
        "NUMBA_NUM_THREADS": "1",
        "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4",
        "OPENBLAS_CORETYPE": "Prescott",
    }
    assert _digest(other) == h.hexdigest()
