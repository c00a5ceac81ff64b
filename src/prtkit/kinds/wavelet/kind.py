"""The wavelet kind in the registry: sparse Haar-wavelet transfer on the cube (docs/wavelet.md)."""

from __future__ import annotations

from pathlib import Path

from ...errors import PrtkitError
from ..base import BakeKind, refuse_params
from ..common.members import npz_basis
from ..common.meta import BASIS_WAVELET
from ..common.suffix import by_suffix
from .files import load_wavelet_npz, save_wavelet_npz
from .glb import is_wavelet_glb, load_wavelet_glb, save_wavelet_glb
from .model import WaveletBake, wavelet_summary
from .relight import relight_wavelet_bake, resolve_wavelet_light


def sniff(path: Path) -> bool:
    """Whether ``path`` declares a wavelet bake (an .npz's ``basis``, a .glb's extras); False if unreadable.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.geometry import finish_mesh
    >>> from prtkit.kinds.wavelet.build import BakeOptions, bake_wavelet_mesh
    >>> corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    >>> quad = finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))
    >>> b = bake_wavelet_mesh(quad, BakeOptions(mode="unshadowed"), cube_size=8)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save(Path(d) / "w.npz", b)
    ...     _ = (Path(d) / "junk.glb").write_bytes(b"not a glb")
    ...     sniff(Path(d) / "w.npz"), sniff(Path(d) / "junk.glb")
    (True, False)
    """
    try:
        if path.suffix.lower() == ".npz":
            return npz_basis(path) == BASIS_WAVELET
        return path.suffix.lower() == ".glb" and is_wavelet_glb(path)
    except (PrtkitError, OSError, ValueError):
        return False  # unreadable: the SH reader, last in the order, says why


def load(path) -> WaveletBake:
    """Read a wavelet bake (.npz or .glb, by suffix); InputError naming the file otherwise.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.wavelet import sparse_from_dense
    >>> t = sparse_from_dense(np.ones((3, 1, 24)), 8)
    >>> b = WaveletBake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save(Path(d) / "w.glb", b)
    ...     back = load(Path(d) / "w.glb")
    >>> back.cube_size, bool(np.allclose(back.transfer.to_dense(), 1.0))
    (2, True)
    """
    return by_suffix(path, load_wavelet_npz, load_wavelet_glb)(path)


def save(path, bake: WaveletBake) -> None:
    """Write a wavelet bake as .npz or .glb (by suffix), atomically.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.wavelet import sparse_from_dense
    >>> t = sparse_from_dense(np.ones((3, 1, 24)), 8)
    >>> b = WaveletBake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), t, "unshadowed")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save(Path(d) / "w.npz", b)
    ...     load(Path(d) / "w.npz").transfer.nnz == t.nnz
    True
    """
    by_suffix(path, save_wavelet_npz, save_wavelet_glb)(path, bake)


def describe(path, bake: WaveletBake) -> dict:
    """What ``prtkit info`` prints for a wavelet bake: sizes, cube size, bits, sparsity, and its ``meta``.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.wavelet import sparse_from_dense
    >>> T = np.zeros((3, 1, 24)); T[:, 0, 0] = 1.0  # one coefficient of 24 per vertex
    >>> b = WaveletBake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), sparse_from_dense(T, 8), "x")
    >>> d = describe("w.npz", b)
    >>> d["vertices"], d["cube_size"], d["nonzero"], d["nonzero_fraction"]
    (3, 2, 3, 0.041667)
    """
    return {
        "file": str(path),
        "kind": "PRT bake",
        "vertices": bake.n_vertices,
        "faces": int(bake.faces.shape[0]),
        **wavelet_summary(bake),
        **{k: v for k, v in bake.meta.items() if k not in ("basis", "cube_size", "bits")},
    }


def relight(
    bake: WaveletBake, light, *, rotate=None, eye=None, set_name=None, terms=None, weighting=None, material=None
):
    """Exit radiance (V, 3) of a wavelet bake under ``light`` (an environment map, resampled on the bake's cube
    after ``rotate``, or a wavelet light .npz of its cube size), cut to ``terms`` by ``weighting``; with a
    ``material`` (:func:`~prtkit.kinds.wavelet.triple.triple_material`) the shadowed bake is shaded with it toward
    ``eye`` by triple products (docs/wavelet.md, "Triple products"; ``terms`` then also cuts V and the BRDF).

    Examples
    --------
    Transfer 1 on the first coefficient under a light of (1, 2, 3) there gives (1, 2, 3):

    >>> import tempfile
    >>> import numpy as np
    >>> from prtkit.lights.wavelet import SparseLight, save_wavelet_light
    >>> from prtkit.wavelet import sparse_from_dense
    >>> T = np.zeros((3, 1, 24)); T[:, 0, 0] = 1.0
    >>> b = WaveletBake(np.eye(3), np.tile([0, 0, 1.0], (3, 1)), np.array([[0, 1, 2]]), sparse_from_dense(T, 8), "x")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     save_wavelet_light(Path(d) / "l.npz", SparseLight(2, np.array([0]), np.array([[1.0, 2.0, 3.0]])))
    ...     rgb = relight(b, Path(d) / "l.npz")
    >>> np.round(rgb, 4).tolist()[0]
    [1.0, 2.0, 3.0]
    """
    if material is not None:
        from .triple import check_triple_bake, relight_triple_bake  # here: the BRDF modules load for this route only

        refuse_params("wavelet bake", "SH bakes", set_name=set_name)
        check_triple_bake(bake, eye, need_eye=True)  # before the light is read
        sparse_light = resolve_wavelet_light(light, bake, terms, weighting, rotate)
        return relight_triple_bake(bake, sparse_light, material, eye, terms)
    refuse_params("wavelet bake", "SH bakes", eye=eye, set_name=set_name)
    return relight_wavelet_bake(bake, resolve_wavelet_light(light, bake, terms, weighting, rotate))


KIND = BakeKind(
    name="wavelet",
    label="wavelet bake",
    model=WaveletBake,
    sniff=sniff,
    load=load,
    save=save,
    describe=describe,
    relight=relight,
    capabilities=frozenset({"relight", "render", "view", "material"}),
    doc="docs/wavelet.md",
)
