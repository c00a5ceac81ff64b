"""Sphere sets: a closed mesh approximated by K spheres, the blockers of SH exponentiation.

Ren et al. 2006 ("Real-time soft shadows in dynamic scenes using spherical
harmonic exponentiation", section 6) replace each moving occluder by a set of
spheres, whose visibility is a tabulated zonal function.  prtkit fits a set
in three deterministic steps (the seed drives every random choice):

1. **labelled samples**: random points in a cube around the bounding box, each marked inside when
   each of three random rays first hits a back face (so the mesh should be closed; an open mesh has
   no inside and is refused);
2. **centres**: k-means (k-means++ start, scipy) of the inside samples, so the centres spread
   through the volume like a coarse medial axis;
3. **radii**, ``fit="volume"`` (default): coordinate descent minimising the sampled volume of the
   symmetric difference between the union of spheres and the mesh (volume outside the mesh plus
   inside volume missed).  ``fit="cover"`` instead assigns surface samples greedily to the sphere
   whose volume grows least and makes every one covered: conservative, the shadows come out too big.

All lengths are in the mesh's units and frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .mesh import Mesh
from .params import MAX_SPHERES
from .raycast import RayScene


@dataclass(frozen=True)
class SphereSet:
    """K spheres: centres (K, 3) and radii (K,), in the mesh's frame.

    >>> import numpy as np
    >>> from prtkit.geometry.spheres import SphereSet
    >>> s = SphereSet(np.array([[0.0, 0, 0]]), np.array([1.0]))
    >>> s.contains(np.array([[0.5, 0, 0], [2.0, 0, 0]])).tolist()
    [True, False]
    """

    centers: np.ndarray
    radii: np.ndarray

    def __len__(self) -> int:
        return int(self.radii.size)

    def transformed(self, matrix: np.ndarray) -> SphereSet:
        """The set under a 4x4 rigid (or uniformly scaled) transform.

        >>> s = SphereSet(np.array([[1.0, 0, 0]]), np.array([0.5]))
        >>> m = np.diag([2.0, 2.0, 2.0, 1.0])
        >>> m[:3, 3] = [0.0, 1.0, 0.0]
        >>> t = s.transformed(m)
        >>> t.centers.tolist(), t.radii.round(12).tolist()
        ([[2.0, 1.0, 0.0]], [1.0])
        """
        m = np.asarray(matrix, dtype=float)
        scale = float(np.cbrt(abs(np.linalg.det(m[:3, :3]))))
        return SphereSet(self.centers @ m[:3, :3].T + m[:3, 3], self.radii * scale)

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Bool (N,): is each point inside at least one sphere (within ``tol``)?

        >>> s = SphereSet(np.array([[0.0, 0, 0], [3.0, 0, 0]]), np.array([1.0, 1.0]))
        >>> s.contains(np.array([[3.5, 0, 0], [1.5, 0, 0]])).tolist(), s.contains(np.array([[1.5, 0, 0]]), 0.5).tolist()
        ([True, False], [True])
        """
        d = np.linalg.norm(np.asarray(points)[:, None, :] - self.centers[None], axis=2)
        inside: np.ndarray = (d <= self.radii[None] + tol).any(axis=1)
        return inside


def _surface_samples(mesh: Mesh, n: int, rng: np.random.Generator) -> np.ndarray:
    tri = mesh.positions[mesh.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if area.sum() <= 0:
        return mesh.positions.copy()
    f = rng.choice(len(tri), size=n, p=area / area.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    pts = tri[f, 0] + u[:, None] * (tri[f, 1] - tri[f, 0]) + v[:, None] * (tri[f, 2] - tri[f, 0])
    return np.vstack([mesh.positions, pts])


def labelled_samples(mesh: Mesh, n: int, rng: np.random.Generator, pad: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points (n, 3) in the cube around the bounding box (its longest side grown by ``pad`` at each
    end), and whether each is inside (n,).

    Inside means each of 3 random rays first hits a back face (a closed, outward-facing mesh).

    >>> import itertools
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> signs = itertools.product((1, -1), repeat=3)  # an octahedron, faces outward:
    >>> f = [[0 if a > 0 else 3, 1 if b > 0 else 4, 2 if c > 0 else 5][:: a * b * c] for a, b, c in signs]
    >>> octahedron = finish_mesh("octahedron", np.vstack([np.eye(3), -np.eye(3)]), np.array(f))
    >>> pts, inside = labelled_samples(octahedron, 300, np.random.default_rng(0))
    >>> pts.shape, bool((inside == (abs(pts).sum(1) < 1.0)).mean() > 0.98)  # inside: |x| + |y| + |z| < 1
    ((300, 3), True)
    """
    lo, hi = mesh.positions.min(0), mesh.positions.max(0)
    if np.any(hi - lo <= 1e-9 * max(float(np.abs(hi).max()), 1.0)):
        return np.zeros((0, 3)), np.zeros(0, dtype=bool)  # flat: no volume
    # A cube around the box, not the box itself: a sphere reaching out of a thin box's flat sides
    # must meet outside samples there, or nothing would stop it growing.
    side = float((hi - lo).max()) * (1 + 2 * pad)
    pts = 0.5 * (lo + hi) - 0.5 * side + rng.random((n, 3)) * side
    scene = RayScene(mesh.positions, mesh.faces)
    votes = np.zeros(n, dtype=int)
    for _ in range(3):
        d = rng.normal(size=(n, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        prim, _, _, _ = scene.intersect(pts, d)
        hit = prim >= 0
        back = np.zeros(n, dtype=bool)
        back[hit] = np.einsum("ij,ij->i", scene.face_normal[prim[hit]], d[hit]) > 0
        votes += back
    return pts, votes == 3


def interior_samples(mesh: Mesh, n: int = 4000, seed: int = 0) -> np.ndarray:
    """The inside points (M, 3) among ``n`` samples of the bounding box (see :func:`labelled_samples`).

    >>> import itertools, numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> signs = itertools.product((1, -1), repeat=3)  # an octahedron, faces outward:
    >>> f = [[0 if a > 0 else 3, 1 if b > 0 else 4, 2 if c > 0 else 5][:: a * b * c] for a, b, c in signs]
    >>> octahedron = finish_mesh("octahedron", np.vstack([np.eye(3), -np.eye(3)]), np.array(f))
    >>> pts = interior_samples(octahedron, 400)
    >>> pts.shape[1], bool((abs(pts).sum(1) <= 1.0).all())  # |x| + |y| + |z| <= 1 inside
    (3, True)
    """
    pts, inside = labelled_samples(mesh, n, np.random.default_rng(seed), pad=0.0)
    return pts[inside]


def _volume_radii(centers: np.ndarray, pts: np.ndarray, inside: np.ndarray, passes: int = 4) -> np.ndarray:
    """Radii minimising the sampled symmetric difference of the union of spheres and the mesh's inside.

    Coordinate descent: each radius in turn is set to the best prefix of its sorted distances to the
    samples no other sphere covers (+1 per inside sample, -1 per outside one).
    """
    dist = np.linalg.norm(pts[:, None, :] - centers[None], axis=2)
    score = np.where(inside, 1.0, -1.0)
    radii = np.zeros(len(centers))
    count = np.zeros(len(pts), dtype=int)
    for _ in range(passes):
        for i in range(len(centers)):
            mine = dist[:, i] <= radii[i]
            free = (count - mine) == 0
            d = dist[free, i]
            if d.size == 0:
                continue
            order = np.argsort(d, kind="stable")
            cum = np.cumsum(score[free][order])
            j = int(np.argmax(cum))
            radii[i] = float(d[order[j]]) if cum[j] > 0 else 0.0
            count += (dist[:, i] <= radii[i]).astype(int) - mine
    return radii


def _cover_radii(mesh: Mesh, centers: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    surf = _surface_samples(mesh, max(2000, 50 * len(centers)), rng)
    dist = np.linalg.norm(surf[:, None, :] - centers[None], axis=2)
    radii = np.zeros(len(centers))
    # Farthest points first: each goes to the sphere whose volume grows least.
    for j in np.argsort(-dist.min(axis=1)):
        grow = np.maximum(dist[j], radii) ** 3 - radii**3
        i = int(np.argmin(grow))
        radii[i] = max(radii[i], dist[j, i])
    return radii


FITS = ("volume", "cover")


def fit_spheres(
    mesh: Mesh, k: int, seed: int = 0, samples: int = 4000, name: str = "mesh", fit: str = "volume"
) -> SphereSet:
    """Fit ``k`` spheres (1..MAX_SPHERES) to a closed mesh; deterministic for a given ``seed``.

    fit : ``"volume"`` (default) minimises the sampled volume of the symmetric difference between the
    union of spheres and the mesh (volume outside the mesh plus inside volume missed);
    ``"cover"`` makes every surface sample covered (conservative: larger, shadows too big).
    Spheres that end up empty are dropped, so the set may hold fewer than ``k``.  Raises
    InputError (naming ``name``) for k < 1, an empty mesh or a mesh without interior.

    One sphere fitted to the octahedron of vertices (+-1, 0, 0), ... sits at its centre:

    >>> import itertools, numpy as np
    >>> from prtkit.geometry.mesh import finish_mesh
    >>> signs = itertools.product((1, -1), repeat=3)  # an octahedron, faces outward:
    >>> f = [[0 if a > 0 else 3, 1 if b > 0 else 4, 2 if c > 0 else 5][:: a * b * c] for a, b, c in signs]
    >>> octahedron = finish_mesh("octahedron", np.vstack([np.eye(3), -np.eye(3)]), np.array(f))
    >>> s = fit_spheres(octahedron, 1, samples=500)
    >>> len(s), bool(abs(s.centers[0]).max() < 0.2), bool(0.4 < s.radii[0] < 1.0)
    (1, True, True)
    """
    from scipy.cluster.vq import kmeans2

    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= MAX_SPHERES:
        raise InputError(name, f"sphere count must be 1..{MAX_SPHERES}, got {k!r}")
    if fit not in FITS:
        raise ValueError(f"fit: expected one of {', '.join(FITS)}, got {fit!r}")
    if mesh.n_faces == 0:
        raise InputError(name, "mesh has no triangles to fit spheres to")
    rng = np.random.default_rng(seed)
    pts, inside = labelled_samples(mesh, max(samples, 400 * int(k)), rng)
    if inside.sum() < k:
        raise InputError(name, f"mesh has no interior for {k} spheres (is it closed and facing outward?)")
    centers, _ = kmeans2(pts[inside], k, seed=rng, minit="++")
    radii = _volume_radii(centers, pts, inside) if fit == "volume" else _cover_radii(mesh, centers, rng)
    keep = radii > 0
    return SphereSet(np.ascontiguousarray(centers[keep]), radii[keep])


__all__ = ["FITS", "MAX_SPHERES", "SphereSet", "fit_spheres", "interior_samples", "labelled_samples"]
