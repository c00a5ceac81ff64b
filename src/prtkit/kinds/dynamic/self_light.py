"""What each light source in a dynamic scene shows of its own light: its glow and its emitters lighting the rest
of it (the inside of a reflector), per vertex, fixed in its frame (:mod:`prtkit.transfer.source_self`).

The source radiance fields (:mod:`.sources`, :mod:`.wavelet_sources`) light the *other* objects; this adds, at
every frame, the same radiance to the source's own vertices: glow + albedo x self-lighting.  Rigid, so baked
once per run (not cached: a few rays per source vertex).  Not shadowed by the other objects.

Example
-------
>>> import numpy as np, tempfile, trimesh, pathlib
>>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
>>> from prtkit.kinds.dynamic.scene import prepare_scene
>>> from prtkit.transfer import BakeOptions
>>> ball = trimesh.creation.icosphere(1, radius=0.5)
>>> path = pathlib.Path(tempfile.mkdtemp()) / "plain.glb"
>>> _ = path.write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
>>> ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=1), spheres=1, cache=False)
>>> float(np.abs(scene_self_light(ps)).max())  # nothing emits: nothing added
0.0
"""

from __future__ import annotations

import numpy as np

from ...transfer.source_self import SELF_LIGHT_RAYS, self_lighting, vertex_glow
from .scene import PreparedScene
from .sources import given_emission


def scene_self_light(prepared: PreparedScene, rays: int = SELF_LIGHT_RAYS, emission: list | None = None) -> np.ndarray:
    """(V, 3), every vertex in node order: for the vertices of each source, its glow plus its albedo times its
    own emitters' light (``rays`` per vertex); zero elsewhere.  emission : the scene's
    (:func:`~prtkit.kinds.dynamic.sources.scene_emission`) when the caller has read it, else read here.
    InputError naming the scene for a bad emissive material; ParameterError naming ``rays``."""
    out = []
    for o, e in zip(prepared.objects, given_emission(prepared, emission)):
        b = np.zeros((o.mesh.n_vertices, 3))
        if e is not None:
            emitted, two = e
            m = o.mesh
            lit = self_lighting(m.positions, m.faces, emitted, m.positions, m.normals, rays, double_sided=two)
            albedo = m.albedo if m.albedo is not None else 1.0  # the material's colour, whatever the bake holds
            b = vertex_glow(m.positions, m.faces, emitted) + lit * albedo
        out.append(b)
    return np.vstack(out) if out else np.zeros((0, 3))


__all__ = ["scene_self_light"]
