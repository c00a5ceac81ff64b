"""CPU relighting: the seed's dot product, per vertex.

For diffuse transfer T (V, C, n^2) and an SH light L (n^2, 3) the exit
radiance of vertex v in colour c is

    B[v, c] = sum_k T[v, c', k] L[k, c]      with c' = c for 3-channel
                                              transfer, c' = 0 for 1-channel

(Sloan, Kautz & Snyder 2002, eq. 2; the seed's "PRTとは(4)" loop).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError, PrtkitError


def relight(transfer, light) -> np.ndarray:
    """Exit radiance (V, 3) float32 from transfer (V, C, n^2) and light (n^2, 3).

    The orders must match: a light of another order is an error (re-project
    it with ``prtkit light --order N``), because silently truncating or
    zero-padding hides a mistake in the pipeline.
    """
    t = np.asarray(transfer)
    L = np.asarray(light, dtype=np.float32)
    if t.ndim != 3 or t.shape[1] not in (1, 3):
        raise ValueError(f"transfer: expected shape (V, 1|3, order**2), got {t.shape}")
    if L.ndim != 2 or L.shape[1] != 3:
        raise ValueError(f"light: expected shape (order**2, 3), got {L.shape}")
    if L.shape[0] != t.shape[2]:
        raise ValueError(
            f"light: order {int(round(L.shape[0] ** 0.5))} does not match the transfer's order "
            f"{int(round(t.shape[2] ** 0.5))}"
        )
    if t.shape[1] == 1:
        return (t[:, 0, :].astype(np.float32, copy=False) @ L).astype(np.float32)
    # One matrix product against a block-diagonal light (C*n^2, 3) runs at BLAS speed;
    # the equivalent einsum measured 3x slower (benchmarks/bench_cost_table.py).
    n2 = t.shape[2]
    block = np.zeros((3 * n2, 3), np.float32)
    for c in range(3):
        block[c * n2 : (c + 1) * n2, c] = L[:, c]
    return t.reshape(t.shape[0], 3 * n2).astype(np.float32, copy=False) @ block


def relight_bake(bake, light, set_name: str | None = None) -> np.ndarray:
    """Exit radiance (V, 3) of a :class:`prtkit.io.bakefile.Bake`; a compressed bake is relit
    straight from its CPCA form (Sloan 2003 eq. 4), without decompressing."""
    if bake.compressed is not None and (set_name is None or set_name == bake.mode):
        n2 = bake.order**2
        L = np.asarray(light)
        if L.shape[0] != n2:
            raise ValueError(
                f"light: order {int(round(L.shape[0] ** 0.5))} does not match the transfer's order {bake.order}"
            )
        return bake.compressed.relight(L)
    return relight(bake.transfer_set(set_name), light)


def resolve_light(path, order: int, rotate=None) -> np.ndarray:
    """An SH light (order**2, 3) from a light JSON or an environment map, optionally rotated.

    A JSON light must already have ``order``; an environment map is projected
    at ``order`` (exact solid-angle weights).  ``rotate`` is (yaw, pitch, roll)
    degrees or a 3x3 matrix.
    """
    from ..lights import load_environment, project_environment
    from ..lights.io import load_light
    from ..lights.ops import rotate_light

    p = Path(path)
    if p.suffix.lower() == ".json":
        L = load_light(p)
        n = int(round(L.shape[0] ** 0.5))
        if n != order:
            raise InputError(
                p,
                f"light has order {n} but the bake has order {order}; "
                f"re-project it with 'prtkit light SOURCE --order {order}'",
            )
    else:
        if not p.exists():
            raise InputError(p, "no such file")
        L = project_environment(load_environment(p), order)
    if rotate is not None:
        L = rotate_light(L, rotate)
    return L


__all__ = ["relight", "resolve_light", "PrtkitError"]
