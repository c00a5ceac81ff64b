"""UV atlases for texture-space bakes: the mesh's own TEXCOORD_0, checked, or one made by xatlas.

A texture bake stores transfer per texel of a ``W x H`` image, so every
surface point needs a unique place in it: a parametrisation into [0, 1]^2
whose triangles do not overlap.  :func:`check_uv_atlas` checks a mesh's own
UVs (glTF convention: u right, v down; texel (column c, row r) has its centre
at ((c + 0.5) / W, (r + 0.5) / H)); :func:`auto_atlas` builds one with xatlas
(Young, https://github.com/jpcy/xatlas), charts packed ``padding`` texels apart
so that the gutter dilation of one chart never reaches another
(docs/texture-space.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .mesh import Mesh, face_normals
from .native import in_child
from .params import MAX_TEXTURE, MIN_TEXTURE
from .texels import candidate_texels

ATLAS_MODES = ("auto", "uv0")
#: Interior margin (texels) of the overlap test: centres closer than this to an edge are shared edges, not overlaps.
OVERLAP_MARGIN = 1e-3


@dataclass
class Atlas:
    """A mesh with texture coordinates for a ``size`` (W, H) texture.

    mesh : the mesh to bake, with ``uvs`` (V', 2); for ``auto`` its vertices are
    the input's split along chart seams.  source_vertex : (V',) int64, the input
    vertex each one came from (the identity for ``uv0``).  kind : ``"uv0"`` or
    ``"auto"``; seconds : time spent building it; charts : chart count (auto).

    >>> import numpy as np
    >>> from prtkit.geometry.atlas import make_atlas
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> a = make_atlas(finish_mesh("t", p, np.array([[0, 1, 2]]), uvs=p[:, :2] * 0.5), 32, kind="uv0", padding=2)
    >>> float(a.mesh.uvs.max()), a.padding
    (0.5, 2)
    """

    mesh: Mesh
    source_vertex: np.ndarray
    size: tuple[int, int]
    kind: str
    padding: int
    seconds: float = 0.0
    charts: int = 0


def check_texture_size(size: int, what: str = "--texture") -> int:
    """``size`` as an int in MIN_TEXTURE..MAX_TEXTURE, else ValueError naming ``what``.

    >>> from prtkit.geometry.atlas import check_texture_size
    >>> check_texture_size(256)
    256
    >>> check_texture_size(3, "size")
    Traceback (most recent call last):
    ValueError: size: texture size must be an integer 16..8192, got 3
    """
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not MIN_TEXTURE <= size <= MAX_TEXTURE:
        raise ValueError(f"{what}: texture size must be an integer {MIN_TEXTURE}..{MAX_TEXTURE}, got {size!r}")
    return int(size)


def check_uv_atlas(mesh: Mesh, size: tuple[int, int], path="mesh") -> None:
    """Raise InputError naming ``path`` unless ``mesh.uvs`` is a valid atlas at ``size`` (W, H) texels.

    Valid: every UV in [0, 1]; every triangle with area in 3D has area in UV;
    no texel centre lies strictly inside two triangles (overlap is tested at
    the bake's resolution, so overlaps smaller than a texel pass unseen -- they
    do not change the bake either).

    >>> import numpy as np
    >>> from prtkit.geometry.atlas import check_uv_atlas
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> check_uv_atlas(finish_mesh("t.glb", p, np.array([[0, 1, 2]]), uvs=p[:, :2] * 0.5), (16, 16))
    >>> check_uv_atlas(finish_mesh("t.glb", p, np.array([[0, 1, 2]]), uvs=p[:, :2] * 2), (16, 16), "t.glb")
    Traceback (most recent call last):
    prtkit.errors.InputError: t.glb: ...
    """
    if mesh.uvs is None:
        raise InputError(path, "has no texture coordinates (TEXCOORD_0); use atlas='auto'")
    uv = mesh.uvs
    if np.any(uv < 0.0) or np.any(uv > 1.0):
        bad = int(np.argmax(np.any((uv < 0) | (uv > 1), axis=1)))
        raise InputError(path, f"vertex {bad} has texture coordinates outside 0..1 ({uv[bad, 0]:g}, {uv[bad, 1]:g})")
    w, h = size
    t = uv * (w, h)
    f = mesh.faces
    a = t[f]
    e1, e2 = a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]
    uv_area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    _, area3 = face_normals(mesh.positions, f)
    scale = max(mesh.bounds_diagonal(), 1e-300)
    flat = (uv_area <= 1e-9) & (area3 > (1e-12 * scale) ** 2)
    if np.any(flat):
        raise InputError(
            path, f"{int(flat.sum())} triangle(s) have zero area in UV (first: triangle {int(np.argmax(flat))})"
        )
    face, texel, dist, bary = candidate_texels(t, f, w, h, radius=0.0)
    inside = dist < -OVERLAP_MARGIN
    face, texel = face[inside], texel[inside]
    order = np.lexsort((face, texel))
    face, texel = face[order], texel[order]
    dup = np.flatnonzero(texel[1:] == texel[:-1])
    if dup.size:
        i = dup[0]
        c, r = int(texel[i] % w), int(texel[i] // w)
        raise InputError(
            path,
            f"texture coordinates overlap: triangles {int(face[i])} and {int(face[i + 1])} both cover texel "
            f"({c}, {r}) of {w}x{h} ({dup.size} shared texel(s)); use atlas='auto'",
        )


def xatlas_positions(mesh: Mesh, path="mesh") -> np.ndarray:
    """``mesh.positions`` as xatlas gets them: float32, moved and scaled by powers of two into a box of side 1..2.

    xatlas works in float32 with absolute tolerances: far from unit size its
    normals stop being unit length (a box at +-1e10 makes it assert, allocate
    without bound and ignore signals -- native code a Python signal handler
    cannot stop, so this check is the protection), and a mesh under ~0.1 gets
    no charts.  xatlas only needs the shape (the atlas keeps the input's
    positions through ``source_vertex``), and scaling by a power of two is
    exact, so a mesh of ordinary size gets the same atlas.  The offset is
    removed only for a mesh far from the origin for its size (float32 would
    round its shape away).  InputError naming ``path`` for non-finite
    positions or a mesh with no triangle of area at float32 precision.

    Scaled by a power of two (exact) into a box of side 1..2:

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> m = finish_mesh("t", np.array([[0.0, 0, 0], [40, 0, 0], [0, 40, 0]]), np.array([[0, 1, 2]]))
    >>> p = xatlas_positions(m)
    >>> p.dtype, float(p.max()), float(p.max()) / 40 == 2.0**-5
    (dtype('float32'), 1.25, True)
    """
    p = np.asarray(mesh.positions, dtype=np.float64)
    if p.size == 0 or len(mesh.faces) == 0:
        raise InputError(path, "has no triangles: xatlas cannot build a texture atlas of it")
    if not np.all(np.isfinite(p)):
        bad = int(np.argmax(~np.all(np.isfinite(p), axis=1)))
        raise InputError(path, f"vertex {bad} has a non-finite position: xatlas cannot build a texture atlas of it")
    lo, hi = p.min(axis=0), p.max(axis=0)
    extent = float(np.max(hi - lo))
    if not extent > 0.0 or not np.isfinite(extent):
        raise InputError(path, "has no extent (all vertices at one point): xatlas cannot build a texture atlas of it")
    _, k = np.frexp(extent)  # extent = m * 2**k, 0.5 <= m < 1: side 1..2 after scaling by 2**(1 - k)
    if float(np.max(np.maximum(np.abs(lo), np.abs(hi)))) > 8.0 * extent:
        # Far off the origin: remove the offset (rounded to a multiple of the scale's unit, so exactly).
        unit = np.ldexp(1.0, int(k) - 24)
        p = p - np.round((lo + hi) * 0.5 / unit) * unit
    pos = np.ascontiguousarray(np.ldexp(p, 1 - int(k)), dtype=np.float32)
    tri = pos[mesh.faces].astype(np.float64)
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if not np.any(area2 > 0.0):
        raise InputError(
            path, "has no triangle with area (at float32 precision): xatlas cannot build a texture atlas of it"
        )
    return pos


def _xatlas_build(pos: np.ndarray, faces: np.ndarray, size: int, padding: int):
    """(vertex map, indices, uvs, charts, width, height) of xatlas's atlas, or the problem as a string."""
    import xatlas

    # xatlas usually overshoots by 10-40 %: ask for more padding up front, so one (slow) build mostly suffices.
    pad = int(np.ceil(padding * 1.4))
    try:
        for _ in range(4):
            atlas = xatlas.Atlas()
            atlas.add_mesh(pos, faces)
            pack = xatlas.PackOptions()
            pack.padding = pad
            pack.bilinear = True
            pack.resolution = int(size)
            atlas.generate(pack_options=pack)
            wide = max(atlas.width, atlas.height)
            if atlas.atlas_count != 1 or wide <= 0:
                break
            # xatlas may overshoot the resolution it was asked for: the atlas is scaled down to fit, and
            # the gap between charts with it; a gap under min(padding, 2) texels (2: what the conservative
            # texels and one dilated ring need, module texels) asks for more padding and a rebuild.
            scale = min(1.0, size / wide)
            if pad * scale >= min(padding, 2) - 1e-9:
                break
            pad = int(np.ceil(padding / scale * 1.05))
        else:
            return f"xatlas cannot pack the charts into {size}x{size} texels with padding {padding}"
        if atlas.atlas_count != 1 or wide <= 0:
            return f"xatlas cannot pack the charts into one {size}x{size} texture"
        vmap, idx, uv = atlas[0]
        return np.asarray(vmap), np.asarray(idx), np.asarray(uv), int(atlas.chart_count), atlas.width, atlas.height
    except Exception as exc:  # xatlas raises RuntimeError and others on broken input
        return f"xatlas failed to build an atlas ({type(exc).__name__}: {exc})"


def auto_atlas(mesh: Mesh, size: int, padding: int, path="mesh") -> Atlas:
    """An xatlas atlas of ``mesh`` fitting a ``size`` x ``size`` texture, charts ``padding`` texels apart.

    xatlas is asked for ``size`` with 1.4 x ``padding`` but may return a
    somewhat larger atlas: it is then scaled down to fit, which narrows the
    gaps; the atlas is rebuilt with more padding only when a gap would fall
    under min(padding, 2) texels (the gap bilinear filtering needs).  UVs are expressed in the ``size``
    texture (so one atlas pixel is one texel).  InputError naming ``path`` when
    xatlas fails or cannot fit the charts.

    >>> import numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    >>> a = auto_atlas(finish_mesh("quad", p, np.array([[0, 1, 2], [0, 2, 3]])), 64, 2)
    >>> a.kind, a.size, bool(a.mesh.uvs.min() >= 0 and a.mesh.uvs.max() <= 1), sorted(set(a.source_vertex.tolist()))
    ('auto', (64, 64), True, [0, 1, 2, 3])
    """
    import time

    from ..errors import require_extra

    require_extra("xatlas", "texture bakes (a UV atlas)", "texture")
    t0 = time.perf_counter()
    pos = xatlas_positions(mesh, path)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.uint32)
    try:
        # In a child process: xatlas holds the thread until it returns, so a signal would wait for it.
        built = in_child(_xatlas_build, pos, faces, int(size), int(padding))
    except RuntimeError as exc:  # the child died (out of memory, killed)
        raise InputError(path, f"xatlas failed to build an atlas ({exc})") from None
    if isinstance(built, str):
        raise InputError(path, built)
    vmap, idx, uv, charts, w, h = built
    if len(idx) != len(faces) or len(uv) == 0:
        raise InputError(path, "xatlas failed to build an atlas (it returned no charts for some triangles)")
    src = np.asarray(vmap, dtype=np.int64)
    uvs = np.asarray(uv, dtype=float) * (w, h) / (size * max(1.0, max(w, h) / size))
    new = Mesh(
        mesh.positions[src],
        np.asarray(idx, dtype=np.int64),
        mesh.normals[src],
        None if mesh.albedo is None else mesh.albedo[src],
        name=mesh.name,
        stats=dict(mesh.stats),
        uvs=uvs,
    )
    return Atlas(new, src, (size, size), "auto", int(padding), time.perf_counter() - t0, charts)


def make_atlas(mesh: Mesh, size: int, kind: str = "auto", padding: int = 4, path="mesh") -> Atlas:
    """The atlas of a texture bake: ``kind`` ``"uv0"`` (the mesh's own UVs, checked) or ``"auto"`` (xatlas).

    size : texture width = height in texels, 16..8192; padding : texels between
    charts (auto) and gutter rings dilated around each chart (both kinds), >= 1.

    >>> import numpy as np
    >>> from prtkit.geometry.atlas import make_atlas
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> a = make_atlas(finish_mesh("t", p, np.array([[0, 1, 2]]), uvs=p[:, :2] * 0.5), 16, kind="uv0")
    >>> a.kind, a.size, a.source_vertex.tolist()
    ('uv0', (16, 16), [0, 1, 2])
    """
    import time

    size = check_texture_size(size)
    if kind not in ATLAS_MODES:
        raise ValueError(f"atlas: expected one of {', '.join(ATLAS_MODES)}, got {kind!r}")
    if isinstance(padding, bool) or not isinstance(padding, (int, np.integer)) or not 1 <= padding <= 64:
        raise ValueError(f"padding: must be an integer 1..64 texels, got {padding!r}")
    if kind == "auto":
        return auto_atlas(mesh, size, padding, path)
    t0 = time.perf_counter()
    check_uv_atlas(mesh, (size, size), path)
    ident = np.arange(mesh.n_vertices, dtype=np.int64)
    return Atlas(mesh, ident, (size, size), "uv0", int(padding), time.perf_counter() - t0)
