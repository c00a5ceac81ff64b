"""Write shared test vectors for the web viewer's JavaScript SH rotation.

    .venv/bin/python tools/make_sh_vectors.py [-o viewer/tests/sh_rotation_vectors.json]

Random rotations and coefficient vectors at orders 1..6 (plus a few special
rotations) with their rotated results from :func:`prtkit.sh.rotate`, and
yaw/pitch/roll triples with :func:`prtkit.sh.euler_yxz`.  The node test
viewer/tests/sh_rotation.test.mjs compares viewer/src/sh_rotation.js with
them to 1e-5 (tests/viewer/test_viewer.py regenerates the file in a temporary
folder first, so the comparison is always against the current Python code).
Deterministic: the same seed writes the same bytes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from prtkit import sh

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "viewer" / "tests" / "sh_rotation_vectors.json"
ORDERS = range(1, 7)


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def special_rotations() -> list[np.ndarray]:
    return [
        np.eye(3),
        sh.euler_yxz(180.0),
        sh.euler_yxz(90.0),
        sh.euler_yxz(0.0, 90.0),
        sh.euler_yxz(0.0, 0.0, -90.0),
        sh.euler_yxz(37.0, -89.9, 12.0),
        np.diag([-1.0, 1.0, -1.0]),
    ]


def build(seed: int = 0, per_order: int = 6) -> dict:
    rng = np.random.default_rng(seed)
    cases = []
    for order in ORDERS:
        rots = special_rotations() + [random_rotation(rng) for _ in range(per_order)]
        for R in rots:
            c = rng.normal(size=(order * order, 3))
            cases.append({"order": order, "R": R.tolist(), "coeffs": c.tolist(), "rotated": sh.rotate(c, R).tolist()})
    eulers = []
    for ypr in [(0, 0, 0), (90, 0, 0), (0, 90, 0), (0, 0, 90), (180, 0, 0), (-30, 20, 10)] + [
        tuple(rng.uniform(-180, 180, 3)) for _ in range(6)
    ]:
        eulers.append({"ypr": [float(v) for v in ypr], "R": sh.euler_yxz(*ypr).tolist()})
    return {
        "description": "prtkit.sh.rotate / euler_yxz reference vectors for viewer/src/sh_rotation.js "
        "(written by tools/make_sh_vectors.py)",
        "convention": "prtkit-sh-v1; R row-major 3x3; coeffs rows k = l(l+1)+m, 3 channels; "
        "rotated = coefficients of f(R^T w)",
        "seed": seed,
        "tolerance": 1e-5,
        "cases": cases,
        "euler_yxz": eulers,
        "pi": math.pi,
    }


def main(argv=None) -> int:
    from _vectors import vectors_main

    return vectors_main(
        __doc__.splitlines()[0],
        DEFAULT_OUT,
        build,
        lambda doc: f"{len(doc['cases'])} rotation cases, orders {ORDERS.start}..{ORDERS.stop - 1}",
        argv,
    )


if __name__ == "__main__":
    raise SystemExit(main())
