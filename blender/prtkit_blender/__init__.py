"""prtkit in Blender: bake the active object's PRT transfer and relight it under the world's HDRI.

A panel in the 3D view's sidebar (N, tab "PRT"): mode, order, rays, channels -> **Bake** stores the
transfer as mesh attributes (``_prt0``, ... FLOAT_COLOR per vertex, the .glb layout) and its metadata in
the mesh's ``prtkit`` custom property; **Relight** projects the world's Environment Texture image to SH,
turned by the rotation slider about the up axis, and writes prtkit's T . L into the colour attribute
``prtkit_radiance`` (linear, times 2^exposure), shown in Solid mode with Attribute colour and, through the
material ``prtkit_radiance`` (a Color Attribute node feeding an Emission shader), in Material Preview and
renders.  Moving the slider relights again.  Relight also takes a prtkit ``.glb`` bake imported with
Blender's glTF importer (its ``extras.prtkit`` becomes the ``prtkit`` property as an ID property group, not
JSON text).  The numpy side is :mod:`.core`; docs/blender.md.
"""

from __future__ import annotations

import json

import bpy
import numpy as np

from . import core

COLOR_ATTRIBUTE = "prtkit_radiance"
META_KEY = "prtkit"
#: The material that shows ``COLOR_ATTRIBUTE`` in renders: Color Attribute -> Emission -> Material Output.
MATERIAL = "prtkit_radiance"


def _mesh_arrays(obj):
    """World-space vertex positions (V, 3) and triangles (F, 3) of a mesh object (Blender's frame)."""
    me = obj.data
    co = np.empty(len(me.vertices) * 3, np.float64)
    me.vertices.foreach_get("co", co)
    m = np.array(obj.matrix_world, dtype=np.float64)
    co = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
    me.calc_loop_triangles()
    tris = np.empty(len(me.loop_triangles) * 3, np.int64)
    me.loop_triangles.foreach_get("vertices", tris)
    return co, tris.reshape(-1, 3)


def _set_attribute(me, name: str, values: np.ndarray) -> None:
    """A POINT-domain FLOAT_COLOR attribute ``name`` holding values (V, 4), replacing any of that name."""
    old = me.attributes.get(name)
    if old is not None:
        me.attributes.remove(old)
    a = me.attributes.new(name, "FLOAT_COLOR", "POINT")
    a.data.foreach_set("color", np.ascontiguousarray(values, dtype=np.float32).ravel())


def _get_attribute(me, name: str) -> np.ndarray:
    a = me.attributes.get(name)
    if a is None or a.domain != "POINT" or a.data_type != "FLOAT_COLOR":
        raise ValueError(f"mesh {me.name} has no per-vertex colour attribute {name} (bake again)")
    buf = np.empty(len(a.data) * 4, np.float32)
    a.data.foreach_get("color", buf)
    return buf.reshape(-1, 4)


def _plain(x):
    """ID properties (IDPropertyGroup / IDPropertyArray, as Blender's glTF importer stores extras) as plain Python."""
    if hasattr(x, "to_dict"):
        x = x.to_dict()
    elif hasattr(x, "to_list"):
        x = x.to_list()
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def read_metadata(me) -> dict:
    """The bake metadata of mesh ``me``: the add-on's (JSON text in the ``prtkit`` property) or a prtkit
    ``.glb`` bake's ``extras.prtkit`` as Blender's glTF importer keeps it (an ID property group), as
    ``{"order", "channels", "attributes", ...}``; ValueError when it holds no bake the add-on can relight."""
    if META_KEY not in me:
        raise ValueError(f"mesh {me.name} holds no prtkit bake (press Bake, or import a prtkit .glb bake)")
    raw = me[META_KEY]
    try:
        meta = json.loads(raw) if isinstance(raw, (str, bytes)) else _plain(raw)
    except ValueError:
        meta = None
    if not isinstance(meta, dict):
        raise ValueError(f"mesh {me.name}: its {META_KEY} property is not prtkit bake metadata")
    if "attributes" not in meta:  # a prtkit .glb bake (docs/format-bake.md): the mode's set of attributes
        if meta.get("compression"):
            raise ValueError(f"mesh {me.name}: a compressed (CPCA) prtkit bake; import a dense bake's .glb")
        material = (meta.get("meta") or {}).get("material")
        if isinstance(material, dict) and material.get("type") == "glossy":
            raise ValueError(f"mesh {me.name}: a glossy prtkit bake; the add-on relights diffuse bakes")
        if meta.get("mode") in (meta.get("quantization") or {}):
            raise ValueError(f"mesh {me.name}: a quantised bake (--glb-bits 16/8), dropped by Blender's importer; "
                             "bake with --glb-bits 32")  # fmt: skip
        meta["attributes"] = (meta.get("sets") or {}).get(meta.get("mode"))
    try:
        order, channels, names = int(meta["order"]), int(meta["channels"]), meta["attributes"]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"mesh {me.name}: prtkit bake metadata lacks order, channels or attributes") from None
    if not 1 <= order <= 8 or channels not in (1, 3) or not isinstance(names, list) or not names:
        raise ValueError(f"mesh {me.name}: prtkit bake metadata: order {order}, channels {channels}, sets {names}")
    meta.update(order=order, channels=channels, attributes=[str(n) for n in names])
    return meta


def radiance_material():
    """The material ``prtkit_radiance`` (made once, then left as the user edits it): Color Attribute
    ``prtkit_radiance`` -> Emission -> Material Output, so a render shows the relit radiance as it is (linear,
    unlit: the world's light is already in it)."""
    mat = bpy.data.materials.get(MATERIAL)
    if mat is not None:
        return mat
    mat = bpy.data.materials.new(MATERIAL)
    nt = mat.node_tree
    if nt is None:  # Blender before 5.0: node materials are opt-in
        mat.use_nodes = True
        nt = mat.node_tree
    nt.nodes.clear()
    attr = nt.nodes.new("ShaderNodeVertexColor")
    attr.layer_name = COLOR_ATTRIBUTE
    attr.location = (-400, 0)
    emit = nt.nodes.new("ShaderNodeEmission")
    emit.inputs["Strength"].default_value = 1.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    out.location = (250, 0)
    nt.links.new(attr.outputs["Color"], emit.inputs["Color"])
    nt.links.new(emit.outputs["Emission"], out.inputs["Surface"])
    return mat


def _show_radiance(me) -> None:
    """Give mesh ``me`` the radiance material in every slot (one slot if it had none); a material it replaces
    keeps a fake user, so saving the file keeps it."""
    mat = radiance_material()
    if not len(me.materials):
        me.materials.append(mat)
        return
    for i, old in enumerate(me.materials):
        if old is not None and old != mat:
            old.use_fake_user = True
        me.materials[i] = mat


def world_environment_pixels(world) -> np.ndarray:
    """The pixels (H, W, 4), rows bottom-up, of the first Environment Texture image of ``world``'s nodes."""
    if world is None or not getattr(world, "use_nodes", True) or world.node_tree is None:
        raise ValueError("the scene's world has no node tree with an Environment Texture")
    for node in world.node_tree.nodes:
        if node.type == "TEX_ENVIRONMENT" and node.image is not None:
            img = node.image
            w, h = img.size
            if w < 2 or h < 2:
                raise ValueError(f"environment image {img.name} is empty ({w}x{h})")
            px = np.empty(w * h * 4, np.float32)
            img.pixels.foreach_get(px)
            return px.reshape(h, w, 4)
    raise ValueError("the world has no Environment Texture node with an image")


def bake_object(obj, settings) -> dict:
    """Bake ``obj`` with prtkit and store the transfer as attributes; returns the stored metadata."""
    if obj is None or obj.type != "MESH":
        raise ValueError("select a mesh object to bake")
    pos, tris = _mesh_arrays(obj)
    b = core.bake(
        pos, tris, mode=settings.mode, order=settings.order, rays=settings.rays, channels=int(settings.channels)
    )
    me = obj.data
    for name in [a.name for a in me.attributes if a.name.startswith("_prt")]:
        me.attributes.remove(me.attributes[name])
    cols = core.pack_transfer(b.transfer)
    for i, col in enumerate(cols):
        _set_attribute(me, f"_prt{i}", col)
    meta = {
        "format": "prtkit-blender",
        "convention": b.convention,
        "frame": "glTF (x, y, z) = Blender world (x, z, -y), world space at bake time",
        "order": int(b.order),
        "channels": int(b.transfer.shape[1]),
        "mode": b.mode,
        "attributes": [f"_prt{i}" for i in range(len(cols))],
        "rays": int(settings.rays),
        "matrix_world": [list(r) for r in obj.matrix_world],
    }
    me[META_KEY] = json.dumps(meta)
    return meta


def relight_object(obj, scene, settings) -> np.ndarray:
    """Relight ``obj``'s stored transfer under the world HDRI into ``prtkit_radiance``; returns (V, 3)."""
    me = obj.data
    meta = read_metadata(me)
    columns = [_get_attribute(me, n) for n in meta["attributes"]]
    transfer = core.unpack_transfer(columns, meta["channels"], meta["order"])
    light = core.env_light(world_environment_pixels(scene.world), meta["order"], settings.rotation)
    rad = core.relight(transfer, light, settings.exposure)
    rgba = np.ones((len(rad), 4), np.float32)
    rgba[:, :3] = rad
    _set_attribute(me, COLOR_ATTRIBUTE, rgba)
    me.color_attributes.active_color = me.color_attributes[COLOR_ATTRIBUTE]
    _show_radiance(me)
    return rad


def _rotation_changed(self, context):
    obj = context.active_object if context else None
    if self.live and obj is not None and obj.type == "MESH" and META_KEY in obj.data:
        try:
            relight_object(obj, context.scene, self)
        except ValueError:
            pass  # no HDRI yet: the Relight button reports it


class PRTKIT_PG_settings(bpy.types.PropertyGroup):
    mode: bpy.props.EnumProperty(
        name="Mode",
        items=[
            ("unshadowed", "Unshadowed", "cosine only"),
            ("shadowed", "Shadowed", "visibility x cosine"),
            ("interreflected", "Interreflected", "shadowed plus one bounce"),
        ],
        default="shadowed",
    )
    order: bpy.props.IntProperty(name="Order", default=3, min=1, max=8, description="SH order n (n^2 coefficients)")
    rays: bpy.props.IntProperty(name="Rays", default=256, min=1, max=65536, description="rays per vertex")
    channels: bpy.props.EnumProperty(name="Channels", items=[("1", "Grey", ""), ("3", "RGB", "")], default="1")
    rotation: bpy.props.FloatProperty(
        name="Rotation", default=0.0, min=-360.0, max=360.0, update=_rotation_changed,
        description="turn the environment about the up axis (degrees)",
    )  # fmt: skip
    exposure: bpy.props.FloatProperty(name="Exposure", default=0.0, min=-16, max=16, update=_rotation_changed)
    live: bpy.props.BoolProperty(name="Live", default=True, description="relight when the rotation changes")


class PRTKIT_OT_bake(bpy.types.Operator):
    """Bake the active object's PRT transfer with prtkit"""

    bl_idname = "prtkit.bake"
    bl_label = "Bake PRT"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            meta = bake_object(context.active_object, context.scene.prtkit)
        except (ValueError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"baked {meta['mode']} order {meta['order']} into {len(meta['attributes'])} attributes")
        return {"FINISHED"}


class PRTKIT_OT_relight(bpy.types.Operator):
    """Relight the baked object under the world's HDRI into the colour attribute prtkit_radiance"""

    bl_idname = "prtkit.relight"
    bl_label = "Relight"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            self.report({"ERROR"}, "select a baked mesh object")
            return {"CANCELLED"}
        try:
            relight_object(obj, context.scene, context.scene.prtkit)
        except (ValueError, RuntimeError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return {"FINISHED"}


class PRTKIT_PT_panel(bpy.types.Panel):
    bl_label = "prtkit PRT"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "PRT"

    def draw(self, context):
        s = context.scene.prtkit
        col = self.layout.column()
        for prop in ("mode", "order", "rays", "channels"):
            col.prop(s, prop)
        col.operator(PRTKIT_OT_bake.bl_idname)
        col.separator()
        col.prop(s, "rotation", slider=True)
        col.prop(s, "exposure")
        col.prop(s, "live")
        col.operator(PRTKIT_OT_relight.bl_idname)


CLASSES = (PRTKIT_PG_settings, PRTKIT_OT_bake, PRTKIT_OT_relight, PRTKIT_PT_panel)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.prtkit = bpy.props.PointerProperty(type=PRTKIT_PG_settings)


def unregister():
    del bpy.types.Scene.prtkit
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
