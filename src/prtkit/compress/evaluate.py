"""How good is a compression: exit-radiance error under realistic lights, not just coefficient error."""

from __future__ import annotations

import numpy as np

from .. import sh
from ..lights import load_environment, project_environment
from ..relight import relight, relight_glossy
from ..resources import bundled_hdris, hdri_dir
from .matrix import relight_compressed


def evaluation_lights(order: int, rotations: int = 4, seed: int = 0, folder=None) -> list[tuple[str, np.ndarray]]:
    """SH lights (order**2, 3) from the bundled HDRIs (or those in ``folder``), each at ``rotations``
    random orientations (seeded).

    Examples
    --------
    A constant map gives the same light at every orientation: only its DC term
    2 sqrt(pi) L (here from a map in a temporary folder instead of the bundled ones).

    >>> import os, tempfile
    >>> import numpy as np
    >>> from prtkit.compress.evaluate import evaluation_lights
    >>> from prtkit.io.images import write_image
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_image(os.path.join(d, "grey.hdr"), np.ones((4, 8, 3), np.float32))
    ...     lights = evaluation_lights(2, rotations=2, folder=d)
    >>> [name for name, _ in lights], lights[0][1].shape
    (['grey@0', 'grey@1'], (4, 3))
    >>> all(np.allclose(L, [[2 * np.sqrt(np.pi)] * 3] + [[0.0] * 3] * 3) for _, L in lights)
    True
    """
    from scipy.spatial.transform import Rotation

    paths = list(bundled_hdris(folder).values())
    if not paths:
        raise FileNotFoundError(f"no environment maps in {folder or hdri_dir()}")
    rots = Rotation.random(rotations, random_state=seed).as_matrix()
    out = []
    for p in paths:
        L = project_environment(load_environment(p), order)
        for i, R in enumerate(rots):
            out.append((f"{p.stem}@{i}", sh.rotate(L, R)))
    return out


def radiance_error(reference_transfer, compressed, lights, glossy=None) -> dict:
    """RMS and worst error of exit radiance, relative to the mean exit radiance, over ``lights``.

    For glossy transfer matrices pass ``glossy=(normals, positions, material)``: the radiance is
    compared toward three eye points around the mesh.

    rms_rel = sqrt(mean |B - B_ref|^2) / mean(B_ref); worst_rel = max |B - B_ref| / mean(B_ref),
    each over all vertices, colours and lights (relative to the mean, not per vertex, so dark
    shadowed vertices do not turn tiny absolute errors into huge ratios).

    Examples
    --------
    An exact compression has no error; the count of lights comes back.

    >>> import numpy as np
    >>> from prtkit.compress import compress_transfer
    >>> from prtkit.compress.evaluate import radiance_error
    >>> from prtkit.lights import constant, directional
    >>> T = np.random.default_rng(0).random((6, 1, 4)).astype(np.float32)
    >>> ct = compress_transfer(T, clusters=1, pca_components=4)
    >>> err = radiance_error(T, ct, [("c", constant(1.0, 2)), ("d", directional([0, 1, 0], order=2))])
    >>> err["lights"], err["rms_rel"] < 1e-5, err["worst_rel"] < 1e-5
    (2, True, True)
    """
    sq, worst, mean = [], [], []
    for _, L in lights:
        if glossy is None:
            ref, got = relight(reference_transfer, L), compressed.relight(L)
            pairs = [(ref, got)]
        else:
            # Matrices: exit radiance is view dependent; compare toward a few eye points around the mesh.
            normals, positions, material = glossy
            centre = positions.mean(0)
            radius = 3 * float(np.linalg.norm(positions - centre, axis=1).max())
            eyes = [centre + radius * np.array(e) for e in ((0, 0.3, 1), (1, 0.3, 0), (-0.6, 0.5, -0.6))]
            pairs = [
                (
                    relight_glossy(reference_transfer, L, normals, positions, e, material),
                    relight_compressed(compressed, L, normals, positions, e, material),
                )
                for e in eyes
            ]
        for ref, got in pairs:
            d = got - ref
            sq.append(np.mean(d * d))
            worst.append(np.max(np.abs(d)))
            mean.append(np.mean(np.abs(ref)))
    m = float(np.mean(mean))
    return {"rms_rel": float(np.sqrt(np.mean(sq)) / m), "worst_rel": float(np.max(worst) / m), "lights": len(lights)}
