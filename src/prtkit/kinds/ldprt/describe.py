"""``prtkit info`` for LDPRT bakes (``prtkit ldprt``; docs/ldprt.md): lobes, order, channels, vertices, the fit
error, the skin and its animation, and the sizes against the SH transfer the lobes replace."""

from __future__ import annotations

from pathlib import Path


def describe_ldprt(path, bake=None) -> dict:
    """What an LDPRT ``.npz`` or ``.glb`` holds, as a flat dict (the keys ``prtkit info --json`` prints).

    ``lobe_bytes`` is the float32 size of the axes and coefficients, V·N·(3 + C·order); ``sh_bytes`` the float32
    size of the SH transfer vectors they fit, V·C·order² (docs/ldprt.md, "Benchmarks": bytes per vertex).
    InputError naming the file for a file that is not a readable LDPRT bake.

    Examples
    --------
    The lobes' bytes, V N (3 + C order) floats, against the SH transfer's V C order^2:

    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.kinds.ldprt.model import LdprtBake, save_ldprt_npz
    >>> ax = np.tile([0, 1.0, 0], (3, 1, 1))
    >>> b = LdprtBake(np.eye(3), ax[:, 0], np.array([[0, 1, 2]]), ax, np.ones((3, 1, 1, 4)), np.full(3, -1), 4, "x")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_ldprt_npz(Path(d) / "l.npz", b)
    ...     info = describe_ldprt(Path(d) / "l.npz")
    >>> info["lobes"], info["lobe_bytes"] == 4 * 3 * 1 * (3 + 4), info["sh_bytes"] == 4 * 3 * 16, info["frame"]
    (1, True, True, 'neighbour edges')
    """
    from .glb import load_ldprt
    from .skin import load_animated_ldprt

    p = Path(path)
    is_glb = p.suffix.lower() == ".glb"
    anim = load_animated_ldprt(p) if is_glb else None
    ld = anim.bake if anim is not None else load_ldprt(p)
    v, n, c, order = ld.n_vertices, ld.lobes, ld.channels, ld.order
    raw_fit = ld.meta.get("fit")
    fit: dict = raw_fit if isinstance(raw_fit, dict) else {}
    d: dict = {
        "file": str(p),
        "kind": "LDPRT bake (zonal lobes)",
        "basis": "ldprt",
        "vertices": v,
        "faces": int(ld.faces.shape[0]),
        "order": order,
        "lobes": n,
        "channels": c,
        "mode": ld.mode,
        "frame": "uv tangents" if ld.uvs is not None else "neighbour edges",
    }
    if "relative_rms" in fit:
        d["fit_relative_rms"] = fit["relative_rms"]
    if "max_vertex_relative" in fit:
        d["fit_max_vertex_relative"] = fit["max_vertex_relative"]
    if anim is None:
        d["skin"] = "none (.npz: fit to a .glb with --skin to animate)"
    elif anim.scene is None:
        d["skin"] = "none (static mesh)"
    else:
        d["skin"] = f"{len(anim.joint_nodes)} joints"
        d["joints"] = int(len(anim.joint_nodes))
        d["animation_seconds"] = round(float(anim.duration), 6)
    d["lobe_bytes"] = 4 * v * n * (3 + c * order)
    d["sh_bytes"] = 4 * v * c * order * order
    d["file_bytes"] = p.stat().st_size
    d.update({k: val for k, val in ld.meta.items() if k != "fit" and k not in d})
    return d
