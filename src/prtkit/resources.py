"""Files that ship inside the package: the bundled HDRIs and meshes, and the built web viewer.

Found with :mod:`importlib.resources`, so they work from a source checkout,
an editable install and a wheel alike; nothing here names a path of the
checkout.  ``$PRTKIT_VIEWER_DIST`` names another built viewer folder.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from .errors import PrtkitError

#: Environment variable naming another built viewer folder (holding index.html).
VIEWER_DIST_ENV = "PRTKIT_VIEWER_DIST"
HDRI_SUFFIXES = (".exr", ".hdr")
#: The suffixes of the bundled meshes (any mesh file prtkit reads could be one; ``geometry.MESH_SUFFIXES``).
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
VIEWER_BUILD_HINT = "run make demo or cd viewer && npm ci && npm run build"


def data_dir(name: str) -> Path:
    """Folder ``prtkit/data/<name>`` of the installed package (it may not exist).

    Examples
    --------
    >>> from prtkit.resources import data_dir
    >>> data_dir("hdri").parts[-3:]
    ('prtkit', 'data', 'hdri')
    """
    return Path(str(resources.files("prtkit") / "data" / name))


def hdri_dir() -> Path:
    """Folder of the bundled CC0 HDRIs (provenance in its README.md).

    Examples
    --------
    >>> from prtkit.resources import hdri_dir
    >>> (hdri_dir() / "README.md").is_file()
    True
    """
    return data_dir("hdri")


def bundled_hdris(folder: str | os.PathLike | None = None) -> dict[str, Path]:
    """Bundled environment maps {stem: path} (*.exr, *.hdr), sorted by name; ``folder`` overrides the place.

    Examples
    --------
    >>> from prtkit.resources import bundled_hdris
    >>> sorted(bundled_hdris())
    ['lebombo_512', 'studio_small_03_512', 'venice_sunset_512']
    >>> bundled_hdris("/no/such/folder")
    {}
    """
    d = Path(folder) if folder is not None else hdri_dir()
    if not d.is_dir():
        return {}
    return {p.stem: p for p in sorted(d.iterdir()) if p.suffix.lower() in HDRI_SUFFIXES and p.is_file()}


def mesh_dir() -> Path:
    """Folder of the bundled meshes (provenance and licence in its README.md).

    Examples
    --------
    >>> from prtkit.resources import mesh_dir
    >>> mesh_dir().name, (mesh_dir() / "README.md").is_file()
    ('meshes', True)
    """
    return data_dir("meshes")


def bundled_meshes(folder: str | os.PathLike | None = None) -> dict[str, Path]:
    """Bundled meshes {stem: path} (``bunny_5k``: the Stanford Bunny at 5,000 triangles), sorted by name;
    ``folder`` overrides the place.

    Examples
    --------
    >>> from prtkit.resources import bundled_meshes
    >>> path = bundled_meshes()["bunny_5k"]
    >>> path.name
    'bunny_5k.ply'
    """
    d = Path(folder) if folder is not None else mesh_dir()
    if not d.is_dir():
        return {}
    return {p.stem: p for p in sorted(d.iterdir()) if p.suffix.lower() in MESH_SUFFIXES and p.is_file()}


def viewer_dist(dist: str | os.PathLike | None = None) -> Path:
    """The built web viewer: ``dist``, else ``$PRTKIT_VIEWER_DIST``, else the package's own; PrtkitError if absent.

    Examples
    --------
    A folder without ``index.html`` is not a built viewer.

    >>> import tempfile
    >>> from prtkit.resources import viewer_dist
    >>> with tempfile.TemporaryDirectory() as d:
    ...     viewer_dist(d)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prtkit.errors.PrtkitError: the web viewer is not built (.../index.html is missing): run make demo or ...
    """
    d = Path(dist or os.environ.get(VIEWER_DIST_ENV) or data_dir("viewer"))
    if not (d / "index.html").is_file():
        raise PrtkitError(f"the web viewer is not built ({d / 'index.html'} is missing): {VIEWER_BUILD_HINT}")
    return d.resolve()
