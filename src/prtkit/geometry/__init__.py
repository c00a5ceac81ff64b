"""Geometry: meshes (loading, checks, normals) and ray casting on Embree."""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as mypy and IDEs see them; at run time each loads on first use
    from .mesh import MESH_SUFFIXES, Mesh, angle_weighted_normals, combine, face_normals, finish_mesh, load_mesh
    from .raycast import RayScene, default_threads, ray_epsilon
    from .spheres import SphereSet, fit_spheres
    from .subdivide import Refinement, mesh_edges, refine_edges, refined_mesh, subdivide_uniform
    from .tangents import edge_frames, edge_neighbours, frames_from_tangents, uv_tangents, vertex_frames

__all__ = [
    "edge_frames",
    "edge_neighbours",
    "frames_from_tangents",
    "uv_tangents",
    "vertex_frames",
    "MESH_SUFFIXES",
    "Mesh",
    "angle_weighted_normals",
    "combine",
    "face_normals",
    "finish_mesh",
    "load_mesh",
    "SphereSet",
    "fit_spheres",
    "RayScene",
    "default_threads",
    "ray_epsilon",
    "Refinement",
    "mesh_edges",
    "refine_edges",
    "refined_mesh",
    "subdivide_uniform",
]

#: public name -> the submodule defining it, imported when the name is first used (PEP 562): importing
#: the package costs nothing numerical (``prtkit --help`` builds its parsers from such packages).
_SOURCE = {
    name: module
    for module, names in {
        "mesh": "MESH_SUFFIXES Mesh angle_weighted_normals combine face_normals finish_mesh load_mesh",
        "raycast": "RayScene default_threads ray_epsilon",
        "spheres": "SphereSet fit_spheres",
        "subdivide": "Refinement mesh_edges refine_edges refined_mesh subdivide_uniform",
        "tangents": "edge_frames edge_neighbours frames_from_tangents uv_tangents vertex_frames",
    }.items()
    for name in names.split()
}


if not TYPE_CHECKING:  # mypy sees the imports above and nothing else

    def __getattr__(name: str) -> object:
        if name not in _SOURCE:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        value = getattr(import_module(f"{__name__}.{_SOURCE[name]}"), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
