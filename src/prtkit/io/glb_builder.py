"""Writing a .glb: arrays collected into one binary buffer, a bufferView and an accessor each."""

from __future__ import annotations

import numpy as np


class GlbBuilder:
    """Collects arrays into one binary buffer with a bufferView and an accessor each (4-byte aligned).

    ``add`` returns the accessor index; :meth:`finish` puts the views,
    accessors and the buffer into a :class:`pygltflib.GLTF2`.

    Examples
    --------
    A one-triangle .glb reads back as written: the float positions (as float64), the
    uint32 indices and the mesh's extras.

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from prtkit.io.glb_builder import GlbBuilder
    >>> from prtkit.io.gltf import load_gltf, read_accessor
    >>> b = GlbBuilder()
    >>> pos = b.add(np.eye(3, dtype=np.float32), "VEC3", 5126, 34962, minmax=True)
    >>> idx = b.add(np.array([0, 1, 2], np.uint32), "SCALAR", 5125, 34963)
    >>> data = b.single_mesh({"POSITION": pos}, idx, {"prtkit": 1})
    >>> data[:4], len(data) % 4, b.accessors[pos].max
    (b'glTF', 0, [1.0, 1.0, 1.0])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "t.glb"
    ...     _ = p.write_bytes(data)
    ...     g = load_gltf(p)
    ...     print(read_accessor(g, p, pos, {}).tolist(), read_accessor(g, p, idx, {}).tolist(), g.meshes[0].extras)
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] [0, 1, 2] {'prtkit': 1}
    """

    def __init__(self) -> None:
        self.blob = bytearray()
        self.views: list = []
        self.accessors: list = []

    def add(
        self, arr: np.ndarray, kind: str, ctype: int, target: int | None, minmax: bool = False, normalized: bool = False
    ) -> int:
        """Append ``arr`` (4-byte aligned) with a bufferView (``target``: ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER or
        None) and an accessor of ``kind`` ("VEC3" ...) and ``ctype`` (5126 FLOAT ...); returns the accessor's index.

        >>> b = GlbBuilder()
        >>> b.add(np.zeros(3, np.uint8), "SCALAR", 5121, None), b.add(np.ones((2, 3), np.float32), "VEC3", 5126, 34962)
        (0, 1)
        >>> b.views[1].byteOffset, b.accessors[1].count  # the float data starts 4-byte aligned, after 3 bytes + 1
        (4, 2)
        """
        import pygltflib as g

        arr = np.ascontiguousarray(arr)
        while len(self.blob) % 4:
            self.blob.append(0)
        off = len(self.blob)
        self.blob.extend(arr.tobytes())
        self.views.append(g.BufferView(buffer=0, byteOffset=off, byteLength=arr.nbytes, target=target))
        acc = g.Accessor(bufferView=len(self.views) - 1, componentType=ctype, count=arr.shape[0], type=kind)
        if normalized:
            acc.normalized = True
        if minmax:
            acc.min = [float(x) for x in arr.min(0)]
            acc.max = [float(x) for x in arr.max(0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def single_mesh(self, attributes: dict[str, int], indices: int, extras: dict, name: str = "prtkit") -> bytes:
        """The .glb bytes of one scene, one node, one triangle mesh: ``attributes`` (name -> accessor, custom
        ``_names`` included), ``indices`` (an accessor) and the mesh's ``extras``.

        >>> import pygltflib as g
        >>> b = GlbBuilder()
        >>> pos = b.add(np.eye(3, dtype=np.float32), "VEC3", 5126, 34962, minmax=True)
        >>> idx = b.add(np.arange(3, dtype=np.uint32), "SCALAR", 5125, 34963)
        >>> gl = g.GLTF2.load_from_bytes(b.single_mesh({"POSITION": pos}, idx, {}))
        >>> gl.meshes[0].primitives[0].attributes.POSITION, gl.meshes[0].primitives[0].indices, gl.nodes[0].name
        (0, 1, 'prtkit')
        """
        import pygltflib as g

        gltf = g.GLTF2(
            asset=g.Asset(version="2.0", generator="prtkit"),
            scene=0,
            scenes=[g.Scene(nodes=[0])],
            nodes=[g.Node(mesh=0, name=name)],
            meshes=[
                g.Mesh(
                    name=name,
                    primitives=[g.Primitive(attributes=g.Attributes(), indices=indices, mode=4)],
                    extras=extras,
                )
            ],
        )
        prim = gltf.meshes[0].primitives[0]
        for key, accessor in attributes.items():  # custom attributes are not dataclass fields of pygltflib
            setattr(prim.attributes, key, accessor)
        return self.finish(gltf)

    def finish(self, gltf) -> bytes:
        """Attach the buffer to ``gltf`` and return the .glb bytes.

        >>> import pygltflib as g
        >>> b = GlbBuilder()
        >>> _ = b.add(np.arange(4, dtype=np.float32), "SCALAR", 5126, None)
        >>> data = b.finish(g.GLTF2(asset=g.Asset(version="2.0")))
        >>> data[:4], np.frombuffer(g.GLTF2.load_from_bytes(data).binary_blob(), np.float32).tolist()
        (b'glTF', [0.0, 1.0, 2.0, 3.0])
        """
        import pygltflib as g

        gltf.accessors, gltf.bufferViews = self.accessors, self.views
        gltf.buffers = [g.Buffer(byteLength=len(self.blob))]
        gltf.set_binary_blob(bytes(self.blob))
        return b"".join(gltf.save_to_bytes())
