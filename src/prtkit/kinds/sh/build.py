"""Baking a mesh into a :class:`~prtkit.kinds.sh.Bake`: the one place a bake and its metadata are assembled.

The bakers of :mod:`prtkit.transfer` return arrays; :func:`bake_mesh` picks
the baker (diffuse, glossy or subsurface), runs it and records what a file
needs to say how it was made (docs/format-bake.md, ``meta``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ...geometry.mesh import Mesh
from ...transfer import (
    GLOSSY_ORDER,
    ORDER,
    BakeOptions,
    Dipole,
    GlossyMaterial,
    bake_diffuse,
    bake_glossy,
    bake_subsurface,
)
from .model import Bake


def bake_mesh(
    mesh: Mesh,
    options: BakeOptions | None = None,
    *,
    material: GlossyMaterial | None = None,
    dipole: Dipole | None = None,
    length_scale: float = 1.0,
    blockers: Sequence[Mesh] = (),
    albedo=None,
    store_all: bool = False,
    source: str | None = None,
    blocker_sources: list[str] | None = None,
    preset: str | None = None,
) -> Bake:
    """Bake ``mesh`` and return the Bake (transfer of ``options.mode``; all sets with ``store_all``).

    material : a :class:`~prtkit.transfer.GlossyMaterial` makes a glossy bake of
        transfer matrices (docs/glossy.md); otherwise diffuse transfer vectors.
    dipole, length_scale : the subsurface material and millimetres per mesh
        unit, for ``options.mode == "subsurface"`` (docs/subsurface.md).
    blockers : meshes that shadow and reflect but get no transfer.
    albedo : diffuse albedo override (1 or 3 linear values) of a diffuse bake.
    source, blocker_sources, preset : names recorded in ``meta`` (the mesh's and blockers' files, the
        subsurface preset); blockers are otherwise named by their meshes' names.

    The baker's statistics (timings aside) are in ``bake.stats``; they are not written to files.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.geometry import finish_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> bake_mesh(quad, BakeOptions(mode="unshadowed", order=2)).transfer.shape
    (4, 1, 4)
    """
    opt = (options or BakeOptions(order=GLOSSY_ORDER.default if material is not None else ORDER.default)).check()
    blockers = list(blockers)
    meta: dict = {"seed": opt.seed}
    if opt.device != "cpu":  # recorded when not Embree: such a bake is not byte-identical to a CPU bake
        meta["tracer"] = opt.device
    if material is not None:
        if albedo is not None:
            raise ValueError("albedo: a glossy material takes its diffuse colour instead")
        result = bake_glossy(mesh, material, opt, blockers=blockers)
        meta.update(material=material.to_meta(), frame="global")
    elif opt.mode == "subsurface":
        if dipole is None:
            raise ValueError("dipole: the subsurface mode needs a Dipole material")
        result = bake_subsurface(mesh, dipole, length_scale, opt, blockers=blockers)
        meta["subsurface"] = {
            "preset": preset,
            "sigma_a": dipole.sigma_a.tolist(),
            "sigma_s_prime": dipole.sigma_s_prime.tolist(),
            "eta": dipole.eta,
            "length_scale_mm": length_scale,
            "cutoff_mm": result.stats["cutoff_mm"],
            "tolerance": result.stats["tolerance"],
            # Thin parts use the multipole; the per-vertex energy cap's reach says how crude that was.
            "thin_limit_mm": result.stats.get("thin_limit_mm"),
            "thin_vertices": result.stats.get("thin_vertices"),
            "capped": result.stats.get("capped"),
            # Fresnel transmittance at entry and the single-scattering share (Jensen et al. 2001).
            **{
                k: result.stats.get(k)
                for k in ("fresnel", "single_scattering", "diffusion_scale", "single_total", "constant_light_total")
            },
        }
    else:
        result = bake_diffuse(mesh, opt, blockers=blockers, albedo=albedo)
    finish_meta(meta, mesh, opt, material is None, albedo, source, blockers, blocker_sources)
    sets = dict(result.sets) if store_all else {opt.mode: result.transfer}
    bake = Bake(mesh.positions, mesh.normals, mesh.faces, result.transfer, opt.order, opt.mode, sets, meta)
    bake.stats = dict(result.stats)
    return bake


def finish_meta(meta, mesh, opt, diffuse, albedo, source, blockers, blocker_sources) -> dict:
    """Add what every SH bake's ``meta`` records (albedo, bounces, rays, source, blockers, max_distance, how the
    normals were made: ``normals``, ``crease_angle``).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.geometry import finish_mesh
    >>> tri = finish_mesh("tri", np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]))
    >>> m = finish_meta({}, tri, BakeOptions(mode="shadowed", rays=64), True, None, "/data/tri.obj", [], None)
    >>> m["albedo"], m["bounces"], m["rays"], m["source"], m["blockers"]
    ('1', 0, 64, 'tri.obj', [])
    """
    if diffuse:
        meta["albedo"] = "override" if albedo is not None else ("mesh colours" if mesh.albedo is not None else "1")
    meta["bounces"] = opt.bounces if opt.mode in ("interreflected", "subsurface") else 0
    meta["rays"] = opt.rays if opt.mode != "unshadowed" else 0
    if source is not None:
        meta["source"] = Path(source).name
    meta["blockers"] = [Path(b).name for b in blocker_sources] if blocker_sources else [b.name for b in blockers]
    if opt.max_distance is not None:
        meta["max_distance"] = opt.max_distance
    if "normals" in mesh.stats:  # "from file", or computed and split at a crease angle (docs/baking.md)
        meta["normals"] = mesh.stats["normals"]
    if "crease_angle" in mesh.stats:
        meta["crease_angle"] = mesh.stats["crease_angle"]
    return meta
