"""Geometry: meshes (loading, checks, normals) and ray casting on Embree."""

from .mesh import MESH_SUFFIXES, Mesh, angle_weighted_normals, combine, face_normals, finish_mesh, load_mesh
from .raycast import RayScene, default_threads, ray_epsilon

__all__ = [
    "MESH_SUFFIXES",
    "Mesh",
    "angle_weighted_normals",
    "combine",
    "face_normals",
    "finish_mesh",
    "load_mesh",
    "RayScene",
    "default_threads",
    "ray_epsilon",
]
