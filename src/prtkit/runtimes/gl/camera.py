"""Cameras for the offscreen renderer: OpenGL view and projection matrices, orbit framing, turntables.

Conventions (docs/rendering.md): glTF frame, +Y up; YAW degrees about +Y with
0 = the camera on +Z looking toward -Z and positive yaw toward +X; PITCH
degrees of elevation; DIST in units of the bounding radius.  Matrices are
OpenGL's: column vectors, right-handed eye space looking down -Z, clip z in
[-w, w], window depth (z_ndc + 1) / 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Default vertical field of view (degrees).
DEFAULT_FOV = 35.0
#: Margin of the "auto" camera: the bounding sphere fills 1/MARGIN of the shorter side.
AUTO_MARGIN = 1.08
#: Default camera angles of "auto": a little above, from the front.
AUTO_YAW, AUTO_PITCH = 0.0, 15.0


def bounding_sphere(positions) -> tuple[np.ndarray, float]:
    """(centre (3,), radius) of positions (V, 3): the box centre and the farthest vertex from it.

    Not the minimal enclosing sphere (it can be a little larger), but cheap,
    deterministic, and what "auto" framing and DIST units refer to.

    Examples
    --------
    The box centre, and the distance to its farthest vertex.

    >>> import numpy as np
    >>> from prtkit.runtimes.gl.camera import bounding_sphere
    >>> c, r = bounding_sphere([[0.0, 0, 0], [2, 0, 0], [0, 2, 0]])
    >>> c.tolist(), bool(np.isclose(r, np.sqrt(2)))
    ([1.0, 1.0, 0.0], True)
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
        raise ValueError(f"positions: expected shape (V, 3) with V > 0, got {p.shape}")
    c = 0.5 * (p.min(0) + p.max(0))
    r = float(np.sqrt(((p - c) ** 2).sum(1).max()))
    return c, (r if r > 0 else 1.0)


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """OpenGL view matrix (4, 4): world -> eye space, the eye looking down -Z with ``up`` on screen up.

    Examples
    --------
    The eye maps to the origin and the target onto -Z, at its distance.

    >>> import numpy as np
    >>> from prtkit.runtimes.gl.camera import look_at
    >>> v = look_at([3.0, 0, 4], [0.0, 0, 0])
    >>> bool(np.allclose(v @ [3.0, 0, 4, 1], [0, 0, 0, 1])), bool(np.allclose(v @ [0.0, 0, 0, 1], [0, 0, -5, 1]))
    (True, True)
    >>> bool(np.allclose(v[:3, :3] @ v[:3, :3].T, np.eye(3)))
    True
    """
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    n = np.linalg.norm(s)
    if n < 1e-9:
        raise ValueError("camera: the view direction is parallel to up (+Y); use |pitch| < 90")
    s /= n
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL projection matrix (4, 4) (gluPerspective): clip z in [-w, w] between near and far.

    Examples
    --------
    Points at the near and far distances land on NDC z = -1 and +1.

    >>> import numpy as np
    >>> from prtkit.runtimes.gl.camera import perspective
    >>> P = perspective(90.0, 1.0, 1.0, 10.0)
    >>> near, far = P @ [0, 0, -1.0, 1], P @ [0, 0, -10.0, 1]
    >>> round(float(near[2] / near[3]), 10), round(float(far[2] / far[3]), 10)
    (-1.0, 1.0)
    """
    t = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = t / aspect, t
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


@dataclass(frozen=True)
class Camera:
    """A perspective pinhole camera for a width x height image, looking from ``eye`` at ``target``, +Y up.

    ``fov_y`` is the vertical field of view in degrees; ``near``/``far`` are
    eye-space distances.  The matrices are float64 (uploaded as float32).

    Examples
    --------
    The target projects to the image centre; a point behind the eye is not in front.

    >>> from prtkit.runtimes.gl.camera import Camera
    >>> cam = Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), width=64, height=32)
    >>> xy, depth, front = cam.project([[0.0, 0, 0], [0.0, 0, 10]])
    >>> xy[0].tolist(), bool(0 < depth[0] < 1), front.tolist()
    ([32.0, 16.0], True, [True, False])
    """

    eye: tuple
    target: tuple
    width: int
    height: int
    fov_y: float = DEFAULT_FOV
    near: float = 0.01
    far: float = 100.0

    @property
    def view(self) -> np.ndarray:
        """The 4x4 world-to-eye matrix (:func:`look_at`): the eye at the origin, looking down -Z.

        Examples
        --------
        >>> cam = Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), width=64, height=32)
        >>> (cam.view @ [0.0, 0.0, 0.0, 1.0]).tolist()  # the target, 5 in front of the eye
        [0.0, 0.0, -5.0, 1.0]
        """
        return look_at(self.eye, self.target)

    @property
    def projection(self) -> np.ndarray:
        """The 4x4 OpenGL perspective matrix (:func:`perspective`) of ``fov_y``, the aspect ratio, near and far.

        Examples
        --------
        >>> cam = Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), width=64, height=32, fov_y=90.0)
        >>> p = cam.projection
        >>> round(float(p[1, 1]), 12), round(float(p[0, 0]), 12)  # cot(fov_y / 2) and that / aspect
        (1.0, 0.5)
        """
        return perspective(self.fov_y, self.width / self.height, self.near, self.far)

    @property
    def view_projection(self) -> np.ndarray:
        """``projection @ view``: world points to clip space.

        Examples
        --------
        >>> cam = Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), width=64, height=32)
        >>> bool(np.allclose(cam.view_projection, cam.projection @ cam.view))
        True
        """
        return self.projection @ self.view

    def project(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Project world points (N, 3): (pixel_xy (N, 2), window depth (N,), in_front (N,) bool).

        pixel_xy is (x from the left edge, y from the top edge) in pixels, so
        the pixel in row i, column j covers [j, j+1) x [i, i+1); depth is the
        GL window depth in [0, 1] the depth buffer holds.

        With a 90 degree field of view, a point at 45 degrees above the view axis lands on the top edge:

        >>> cam = Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), width=64, height=32, fov_y=90.0)
        >>> xy, depth, front = cam.project([[0.0, 2.0, 3.0]])
        >>> (xy.round(9) + 0.0).tolist(), front.tolist()
        ([[32.0, 0.0]], [True])
        """
        p = np.asarray(points, dtype=np.float64)
        clip = np.c_[p, np.ones(len(p))] @ self.view_projection.T
        w = clip[:, 3]
        ndc = clip[:, :3] / w[:, None]
        x = (ndc[:, 0] + 1.0) * 0.5 * self.width
        y = (1.0 - ndc[:, 1]) * 0.5 * self.height
        return np.c_[x, y], (ndc[:, 2] + 1.0) * 0.5, w > 0


def orbit_camera(
    positions,
    width: int,
    height: int,
    yaw: float = AUTO_YAW,
    pitch: float = AUTO_PITCH,
    dist: float | None = None,
    fov_y: float = DEFAULT_FOV,
) -> Camera:
    """A camera on a sphere around the mesh's bounding sphere (centre c, radius r), looking at c, +Y up.

    eye = c + dist r (sin(yaw) cos(pitch), sin(pitch), cos(yaw) cos(pitch)),
    angles in degrees (yaw 0 = on +Z; pitch = elevation).  ``dist`` None
    frames the bounding sphere: r / sin(half the smaller field of view),
    times :data:`AUTO_MARGIN`.

    Examples
    --------
    Yaw 90 and pitch 0 put the eye on +X of the bounding sphere's centre, at ``dist`` radii.

    >>> import numpy as np
    >>> from prtkit.runtimes.gl.camera import orbit_camera
    >>> cam = orbit_camera([[-1.0, 0, 0], [1, 0, 0]], 64, 64, yaw=90.0, pitch=0.0, dist=3.0)
    >>> np.round(cam.eye, 10).tolist(), [float(x) for x in cam.target]
    ([3.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    >>> orbit_camera([[0.0, 0, 0]], 8, 8, pitch=90.0)
    Traceback (most recent call last):
    ...
    ValueError: camera: pitch must be in (-90, 90) degrees, got 90
    """
    if not (-90.0 < pitch < 90.0):
        raise ValueError(f"camera: pitch must be in (-90, 90) degrees, got {pitch:g}")
    c, r = bounding_sphere(positions)
    if dist is None:
        half_y = math.radians(fov_y) / 2.0
        half_x = math.atan(math.tan(half_y) * width / height)
        dist = AUTO_MARGIN / math.sin(min(half_x, half_y))
    if not (dist > 0 and math.isfinite(dist)):
        raise ValueError(f"camera: distance must be positive, got {dist:g}")
    y, p = math.radians(yaw), math.radians(pitch)
    d = np.array([math.sin(y) * math.cos(p), math.sin(p), math.cos(y) * math.cos(p)])
    eye = c + dist * r * d
    # Depth range around the sphere, with room so nothing on the sphere is clipped.
    near = max((dist - 1.0) * r * 0.9, dist * r * 1e-3)
    far = (dist + 1.0) * r * 1.1
    return Camera(tuple(eye), tuple(c), int(width), int(height), fov_y, near, far)


def turntable_yaws(n: int, start: float = 0.0) -> list[float]:
    """Camera yaws (degrees) of an n-frame turntable: start + 360 i / n, i = 0 .. n-1 (one full turn, no repeat).

    Examples
    --------
    >>> from prtkit.runtimes.gl.camera import turntable_yaws
    >>> turntable_yaws(4, start=10.0)  # one turn, 360 not repeated
    [10.0, 100.0, 190.0, 280.0]
    """
    if n < 1:
        raise ValueError(f"turntable: need at least 1 frame, got {n}")
    return [start + 360.0 * i / n for i in range(n)]
