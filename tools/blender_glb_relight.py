"""Relight a prtkit .glb bake in Blender after Blender's own glTF importer, and render it (tests/test_blender_addon.py).

    .venv-blender/bin/python tools/blender_glb_relight.py OUT.json BAKE.glb HDRI.exr ADDON_PARENT_DIR ANGLE

Imports BAKE.glb with ``bpy.ops.import_scene.gltf`` (which keeps ``extras.prtkit`` as the mesh's ``prtkit``
ID property group), registers the add-on, gives the world an Environment Texture with HDRI, relights the
imported object through the panel's operator at rotation ANGLE, then renders it with Cycles on the CPU
(64 x 64, 4 samples, transparent film, Standard view) from a camera at Blender (0, -4, 0) looking along +Y,
into a linear EXR.  Dumps the vertex positions (Blender's frame), the relit colours, the radiance material's
node links and the rendered pixels (RGBA, rows bottom-up).
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import bpy
import numpy as np

SIZE = 64


def _render(scene, path: str) -> np.ndarray:
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    cam.location = (0.0, -4.0, 0.0)
    cam.rotation_euler = (math.pi / 2, 0.0, 0.0)  # looks along +Y
    r = scene.render
    r.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 4
    scene.cycles.use_denoising = False
    r.resolution_x = r.resolution_y = SIZE
    r.resolution_percentage = 100
    r.film_transparent = True  # the object's pixels are the opaque ones
    scene.view_settings.view_transform = "Standard"
    r.image_settings.file_format = "OPEN_EXR"
    r.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    return np.array(img.pixels[:], dtype=np.float64).reshape(SIZE, SIZE, 4)


def main(out: str, glb: str, hdri: str, addon_parent: str, angle: str) -> int:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sys.path.insert(0, addon_parent)
    import prtkit_blender as addon

    addon.register()
    bpy.ops.import_scene.gltf(filepath=glb)
    (obj,) = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    me = obj.data
    stored_type = type(me[addon.META_KEY]).__name__  # IDPropertyGroup, not str
    scene = bpy.context.scene
    world = bpy.data.worlds.new("prtkit test")
    world.use_nodes = True
    scene.world = world
    env = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(hdri)
    world.node_tree.links.new(env.outputs["Color"], world.node_tree.nodes["Background"].inputs["Color"])
    bpy.context.view_layer.objects.active = obj
    s = scene.prtkit
    s.live = False
    s.rotation = float(angle)
    assert bpy.ops.prtkit.relight() == {"FINISHED"}
    a = me.attributes[addon.COLOR_ATTRIBUTE]
    buf = np.empty(len(a.data) * 4, np.float32)
    a.data.foreach_get("color", buf)
    co = np.empty(len(me.vertices) * 3, np.float64)
    me.vertices.foreach_get("co", co)
    mat = me.materials[0]
    attr_nodes = [n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeVertexColor"]
    links = [
        [lk.from_node.bl_idname, lk.from_socket.name, lk.to_node.bl_idname, lk.to_socket.name]
        for lk in mat.node_tree.links
    ]
    with tempfile.TemporaryDirectory() as tmp:
        pixels = _render(scene, str(Path(tmp) / "render.exr"))
    result = {
        "stored_type": stored_type,
        "meta": addon.read_metadata(me),
        "positions": co.tolist(),
        "radiance": buf.reshape(-1, 4)[:, :3].astype(float).ravel().tolist(),
        "active_color": me.color_attributes.active_color.name,
        "materials": [m.name for m in me.materials],
        "attribute_layers": [n.layer_name for n in attr_nodes],
        "links": links,
        "pixels": pixels.ravel().tolist(),
    }
    addon.unregister()
    with open(out, "w") as fh:
        json.dump(result, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:6]))
