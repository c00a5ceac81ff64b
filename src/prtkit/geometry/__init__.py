"""Geometry: meshes (loading, checks, normals) and ray casting on Embree."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_names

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

if not TYPE_CHECKING:  # mypy reads the imports above; at run time each name loads on first use
    __getattr__, __dir__ = lazy_names(
        __name__,
        {
            "mesh": "MESH_SUFFIXES Mesh angle_weighted_normals combine face_normals finish_mesh load_mesh",
            "raycast": "RayScene default_threads ray_epsilon",
            "spheres": "SphereSet fit_spheres",
            "subdivide": "Refinement mesh_edges refine_edges refined_mesh subdivide_uniform",
            "tangents": "edge_frames edge_neighbours frames_from_tangents uv_tangents vertex_frames",
        },
        __all__,
    )
