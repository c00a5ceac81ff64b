"""The viewer-ready dynamic scene: ``prtkit animate SCENE --light MAP -o OUT.glb`` (docs/dynamic.md, docs/viewer.md).

The page (viewer/src/kinds/dynamic/dynamic_view.ts) shades every frame itself from the
current node transforms, so this file holds what the per-frame shading of
:func:`prtkit.kinds.dynamic.scene.shade_frame` needs and nothing it computes:

* the scene's nodes, default scene and node animations (re-emitted from the
  parsed channels, LINEAR / STEP / CUBICSPLINE kept), its
  KHR_lights_punctual block (the light nodes keep their extension, so the
  page finds their animated world transforms in its own scene graph);
* per mesh one primitive with the *prepared* mesh (the bake's vertex order):
  ``POSITION``, ``NORMAL``, ``indices``, the transfer T (V, C, n^2) in the
  mesh's own frame as VEC4 float attributes ``_prt0 ... _prt{q-1}``
  (channel-major, C n^2 values zero-padded to 4 q), the albedo ``_albedo``
  (VEC3, for a white bake; absent for an interreflected one, whose T holds
  the colour);
* in the root ``extras.prtkit_dynamic``: the format, order, channels, mode,
  the objects (node, mesh, each mesh's blocker spheres in its own frame),
  the OL log-visibility table of :func:`prtkit.sh.exponentiation.log_visibility_table`
  (alphas 0..pi/2 evenly spaced, per-band zonal coefficients) and the
  non-zero Gaunt coefficients G_ijk (:func:`prtkit.sh.gaunt_tensor`), each
  mesh's ``center`` (the bounding-box centre of
  :attr:`prtkit.kinds.dynamic.scene.SceneObject.center`, its frame) and ``lights``: the
  scene's point and spot lights as :func:`prtkit.io.gltf_scene.read_scene`
  parses them (node, kind, ``color`` = colour x intensity in W/sr, the spot's
  ``inner`` / ``outer`` half-angles in radians; ``range`` is ignored, as
  in Python).  The page shades them as ``shade_frame`` does, by SH gradients
  at each object's centre (Annen et al. 2004).  The OL factors a(s), b(s) are
  closed forms, computed in the page.

With shadow fields (``dynamic_scene_glb(prepared, fields)``, ``prtkit animate --shadows fields -o OUT.glb``)
the block's ``method`` is ``"fields"``, each casting mesh names its ``field`` (an index into ``fields``; -1
for a receiver only) and ``fields`` lists each distinct occlusion field
(:class:`prtkit.transfer.shadow_field.OcclusionField`) once: ``coeffs``, the accessor of its (S, T, P, n^2)
float32 coefficients (flat, SCALAR), ``grid`` = [S, T, P, n^2], ``radii`` (S), ``center`` (3) and
``bound``.  The page looks them up as :func:`prtkit.kinds.dynamic.fields.shade_frame_fields` does.

With source radiance fields as well (``dynamic_scene_glb(prepared, fields, sources)``, the emissive meshes of
:func:`prtkit.kinds.dynamic.sources.prepare_sources`) each mesh names its ``source`` (an index into
``sources``; -1 for one that emits nothing) and ``sources`` lists each distinct
:class:`prtkit.transfer.source_field.SourceField` once, its channels stored as three occlusion-field tables:
``coeffs`` = [r, g, b], the accessors of the (S, T, P, n^2) float32 coefficients of each channel (flat,
SCALAR), and ``grid``, ``radii``, ``center``, ``bound`` as a field's.  The page adds what
:func:`prtkit.kinds.dynamic.sources.shade_frame_sources` does to the distant light's radiance.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

from ...errors import ParameterError, PrtkitError

FORMAT = "prtkit-dynamic-scene"
VERSION = 1
#: The page evaluates the SH basis in closed form up to this order (as prtkit.sh.sphere_blockers._fast_basis).
MAX_VIEW_ORDER = 4


def dynamic_scene_glb(
    prepared, fields: list | None = None, sources: list | None = None, extend=None, self_light=None
) -> bytes:
    """The .glb bytes of a :class:`prtkit.kinds.dynamic.scene.PreparedScene` for ``prtkit view`` (module docstring).

    fields : the objects' occlusion fields (:func:`prtkit.kinds.dynamic.fields.prepare_fields`, one per
    object, None for a receiver only) to shadow with instead of the sphere sets.  sources : the objects'
    source radiance fields (:func:`prtkit.kinds.dynamic.sources.prepare_sources`, None for one that emits
    nothing); the page shadows them by the fields, so a source needs ``fields`` (ParameterError naming
    ``shadows`` otherwise).  extend : ``extend(builder, first)`` (``first[m]`` the first object of mesh m) adds
    another shading's data and returns its ``method``, one dict per mesh (``meshes``, merged into each mesh's
    entry) and the rest of its block (:mod:`.wavelet_fields_glb`).  self_light : (V, 3) in node order, the
    sources' glow and own light (:func:`prtkit.kinds.dynamic.self_light.scene_self_light`), stored per mesh as the
    attribute ``_selfLight`` (VEC3 float; the mesh entry's ``selfLight`` true) for meshes where it is not zero,
    which the page adds to every frame.  PrtkitError for an order above :data:`MAX_VIEW_ORDER`.

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> from prtkit.kinds.dynamic.scene import BakeOptions, prepare_scene
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    ...     _ = (Path(d) / "view.glb").write_bytes(dynamic_scene_glb(ps))
    ...     info = dynamic_info(Path(d) / "view.glb")
    >>> info["format"], info["version"], info["order"], len(info["objects"])
    ('prtkit-dynamic-scene', 1, 2, 1)
    """
    import pygltflib as g

    from ...io.glb_builder import GlbBuilder
    from ...sh import gaunt_tensor
    from ...sh.exponentiation import log_visibility_table

    scene = prepared.scene
    order = prepared.order
    if order > MAX_VIEW_ORDER:
        raise PrtkitError(f"{scene.path}: the viewer shades orders up to {MAX_VIEW_ORDER}, not {order}")
    b = GlbBuilder()
    mesh_of: dict[int, int] = {}
    meshes: list = []
    objects: list[dict] = []
    mesh_extras: list[dict] = []
    channels = 0
    mesh_at = dict(scene.mesh_nodes)  # node -> mesh (one dict: a scan per object is quadratic in the nodes)
    if fields is not None and len(fields) != len(prepared.objects):
        raise ValueError(f"fields: expected one per object ({len(prepared.objects)}), got {len(fields)}")
    field_of: dict[int, int] = {}  # id(field) -> its index: instances share one field
    field_extras: list[dict] = []
    if sources is not None and len(sources) != len(prepared.objects):
        raise ValueError(f"sources: expected one per object ({len(prepared.objects)}), got {len(sources)}")
    if sources is not None and all(s is None for s in sources):
        sources = None  # nothing emits: the file of a scene without sources
    if sources is not None and fields is None:
        raise ParameterError("shadows", "the viewer shades emissive meshes (source fields) with shadow fields only")
    source_of: dict[int, int] = {}
    source_extras: list[dict] = []
    first: list[int] = []
    starts = np.cumsum([0] + [o.mesh.n_vertices for o in prepared.objects])
    if self_light is not None and np.shape(self_light) != (int(starts[-1]), 3):
        raise ValueError(f"self_light: expected shape ({int(starts[-1])}, 3), got {np.shape(self_light)}")
    for k, o in enumerate(prepared.objects):
        mi = mesh_at[o.node]
        if mi not in mesh_of:
            mesh_of[mi] = len(meshes)
            first.append(k)
            t = np.asarray(o.transfer, np.float32)
            channels = t.shape[1]
            flat = t.reshape(len(t), -1)
            q = -(-flat.shape[1] // 4)
            flat = np.pad(flat, ((0, 0), (0, 4 * q - flat.shape[1])))
            attrs = {
                "POSITION": b.add(o.mesh.positions.astype(np.float32), "VEC3", 5126, 34962, minmax=True),
                "NORMAL": b.add(o.mesh.normals.astype(np.float32), "VEC3", 5126, 34962),
            }
            for j in range(q):
                attrs[f"_prt{j}"] = b.add(np.ascontiguousarray(flat[:, 4 * j : 4 * j + 4]), "VEC4", 5126, 34962)
            if o.albedo is not None:
                attrs["_albedo"] = b.add(np.asarray(o.albedo, np.float32), "VEC3", 5126, 34962)
            own = None if self_light is None else np.asarray(self_light, np.float32)[starts[k] : starts[k + 1]]
            if own is not None and own.any():
                attrs["_selfLight"] = b.add(np.ascontiguousarray(own), "VEC3", 5126, 34962)
            idx = b.add(np.asarray(o.mesh.faces, np.uint32).ravel(), "SCALAR", 5125, 34963)
            prim = g.Primitive(attributes=g.Attributes(), indices=idx, mode=4)
            for key, acc in attrs.items():  # custom attributes are not dataclass fields of pygltflib
                setattr(prim.attributes, key, acc)
            meshes.append(g.Mesh(name=o.mesh.name, primitives=[prim]))
            s = o.spheres
            mesh_extras.append(
                {
                    "vertices": int(o.mesh.n_vertices),
                    "albedo": o.albedo is not None,
                    "selfLight": "_selfLight" in attrs,
                    "centers": [] if s is None else np.asarray(s.centers, float).ravel().tolist(),
                    "radii": [] if s is None else np.asarray(s.radii, float).tolist(),
                    "center": np.asarray(o.center, float).tolist(),
                }
            )
            f = fields[k] if fields is not None else None
            if fields is not None:
                if f is not None and id(f) not in field_of:
                    field_of[id(f)] = len(field_extras)
                    coeffs = np.ascontiguousarray(f.coeffs, dtype=np.float32)
                    field_extras.append(
                        {
                            "coeffs": b.add(coeffs.ravel(), "SCALAR", 5126, None),
                            "grid": [int(n) for n in coeffs.shape],
                            "radii": np.asarray(f.radii, float).tolist(),
                            "center": np.asarray(f.center, float).tolist(),
                            "bound": float(f.bound),
                        }
                    )
                mesh_extras[-1]["field"] = field_of[id(f)] if f is not None else -1
            if sources is not None:
                mesh_extras[-1]["source"] = _add_source(b, sources[k], source_of, source_extras)
        objects.append({"node": int(o.node), "mesh": mesh_of[mi]})
    nodes = []
    for i, src in enumerate(scene.gltf.nodes):
        node = g.Node(
            name=src.name or f"node {i}",
            children=list(src.children or []),
            translation=src.translation,
            rotation=src.rotation,
            scale=src.scale,
            matrix=src.matrix,
            extensions=src.extensions or {},
        )
        if src.mesh is not None and src.mesh in mesh_of:
            node.mesh = mesh_of[src.mesh]
        nodes.append(node)
    samplers, chans = [], []
    for c in scene.channels:
        tin = b.add(np.asarray(c.times, np.float32), "SCALAR", 5126, None)
        b.accessors[tin].min, b.accessors[tin].max = [float(c.times[0])], [float(c.times[-1])]
        vals = np.asarray(c.values, np.float32)
        out = b.add(vals.reshape(-1, vals.shape[-1]), "VEC4" if vals.shape[-1] == 4 else "VEC3", 5126, None)
        samplers.append(g.AnimationSampler(input=tin, output=out, interpolation=c.interpolation))
        target = g.AnimationChannelTarget(node=int(c.node), path=c.path)
        chans.append(g.AnimationChannel(sampler=len(samplers) - 1, target=target))
    method, more = "ol" if fields is None else "fields", {}
    if extend is not None:
        more = dict(extend(b, first))
        method = more.pop("method")
        for entry, extra in zip(mesh_extras, more.pop("meshes"), strict=True):
            entry.update(extra)
    table = log_visibility_table(order, "ol")
    gt = gaunt_tensor(order, order, order)
    nz = np.argwhere(np.abs(gt) > 1e-12)
    if scene.gltf.scenes:  # read_scene checked the index
        roots = list(scene.gltf.scenes[scene.gltf.scene or 0].nodes or [])
    else:  # no scenes (glTF allows it): the root nodes, as read_scene walks them
        roots = [i for i in scene.order if scene.parents[i] < 0]
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="prtkit animate"),
        scene=0,
        scenes=[g.Scene(nodes=roots)],
        nodes=nodes,
        meshes=meshes,
        animations=[g.Animation(name="animation", samplers=samplers, channels=chans)] if chans else [],
        extras={
            "prtkit_dynamic": {
                "format": FORMAT,
                "version": VERSION,
                "order": order,
                "channels": int(channels),
                "method": method,
                "objects": objects,
                "meshes": mesh_extras,
                "log_visibility": {
                    "alpha_max": float(table.alphas[-1]),
                    "size": int(table.alphas.size),
                    "zonal": table.zonal.ravel().tolist(),
                },
                "gaunt": {"ijk": nz.ravel().tolist(), "values": gt[tuple(nz.T)].tolist()},
                **({"fields": field_extras} if fields is not None else {}),
                **({"sources": source_extras} if sources is not None else {}),
                **more,
                "lights": [
                    {
                        "node": int(sl.node),
                        "kind": sl.kind,
                        "color": np.asarray(sl.color, float).tolist(),
                        "inner": float(sl.inner),
                        "outer": float(sl.outer),
                    }
                    for sl in scene.lights
                ],
            }
        },
    )
    ext = scene.gltf.extensions or {}
    if "KHR_lights_punctual" in ext:
        gltf.extensionsUsed = ["KHR_lights_punctual"]
        gltf.extensions = {"KHR_lights_punctual": ext["KHR_lights_punctual"]}
    return b.finish(gltf)


def _add_source(b, src, index: dict[int, int], extras: list[dict]) -> int:
    """The index of ``src`` (a SourceField or None: -1) in ``extras``, its three channel tables added once."""
    if src is None:
        return -1
    if id(src) not in index:
        index[id(src)] = len(extras)
        coeffs = np.asarray(src.coeffs, dtype=np.float32)
        extras.append(
            {
                "coeffs": [b.add(np.ascontiguousarray(coeffs[..., c]).ravel(), "SCALAR", 5126, None) for c in range(3)],
                "grid": [int(n) for n in coeffs.shape[:4]],
                "radii": np.asarray(src.radii, float).tolist(),
                "center": np.asarray(src.center, float).tolist(),
                "bound": float(src.bound),
            }
        )
    return index[id(src)]


def dynamic_info(path) -> dict | None:
    """The ``extras.prtkit_dynamic`` block of a .glb, or None when it is not a dynamic scene (or not a .glb).

    Examples
    --------
    Any other file, .glb or not, readable or not, is no dynamic scene:

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "x.glb").write_bytes(b"glTF" + bytes(16))
    ...     dynamic_info(Path(d) / "x.glb"), dynamic_info(Path(d) / "missing.glb")
    (None, None)
    """
    try:
        with open(path, "rb") as f:
            head = f.read(20)
            if len(head) < 20 or head[:4] != b"glTF":
                return None
            length, kind = struct.unpack("<II", head[12:20])
            if kind != 0x4E4F534A or length > 1 << 28:
                return None
            doc = json.loads(f.read(length))
        info = doc.get("extras", {}).get("prtkit_dynamic")
    except (OSError, ValueError, AttributeError):
        return None
    return info if isinstance(info, dict) and info.get("format") == FORMAT else None


def check_dynamic_view(baked: Path, light: Path | None) -> None:
    """``prtkit view`` of a dynamic scene: a known version, and a usable light (a JSON of the scene's order).

    Examples
    --------
    A light JSON must have the scene's order:

    >>> import tempfile, trimesh
    >>> from prtkit.io.gltf_scene import NodeSpec, scene_glb
    >>> from prtkit.kinds.dynamic.scene import BakeOptions, prepare_scene
    >>> from prtkit.lights import constant, save_light
    >>> ball = trimesh.creation.icosphere(0, radius=0.5)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "s.glb").write_bytes(scene_glb([NodeSpec("ball", ball.vertices, ball.faces)]))
    ...     ps = prepare_scene(Path(d) / "s.glb", BakeOptions(mode="unshadowed", order=2), spheres=1, cache=False)
    ...     _ = (Path(d) / "view.glb").write_bytes(dynamic_scene_glb(ps))
    ...     save_light(Path(d) / "o2.json", constant(1.0, order=2))
    ...     save_light(Path(d) / "o3.json", constant(1.0, order=3))
    ...     check_dynamic_view(Path(d) / "view.glb", Path(d) / "o2.json")
    ...     try:
    ...         check_dynamic_view(Path(d) / "view.glb", Path(d) / "o3.json")
    ...     except PrtkitError as exc:
    ...         print(str(exc).split(": ", 1)[1])
    light has order 3 but the scene was prepared at order 2
    """
    info = dynamic_info(baked)
    assert info is not None
    if info.get("version") != VERSION:
        raise PrtkitError(f"{baked}: dynamic scene version {info.get('version')!r}, this prtkit reads {VERSION}")
    if info.get("method") == "wavelet_fields":  # its block checked; lit by a map (no SH light)
        from .wavelet_glb_read import read_wavelet_scene

        read_wavelet_scene(baked)
        if light is not None and light.suffix.lower() == ".json":
            raise PrtkitError(f"{light}: an SH light; a scene of wavelet shadow fields is lit by an environment map")
    if light is None:
        return
    if light.suffix.lower() == ".json":
        from ...lights import load_light
        from ...sh import order_of

        n = order_of(load_light(light).shape[0])  # load_light checked it is order**2
        if n != info.get("order"):
            raise PrtkitError(f"{light}: light has order {n} but the scene was prepared at order {info.get('order')}")
    else:
        from ...lights import load_environment

        load_environment(light)


__all__ = ["FORMAT", "MAX_VIEW_ORDER", "VERSION", "check_dynamic_view", "dynamic_info", "dynamic_scene_glb"]
