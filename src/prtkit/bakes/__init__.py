"""Deprecated: the bake kinds moved to :mod:`prtkit.kinds`, the orchestration to :mod:`prtkit.scale`.

``from prtkit.bakes import X`` and ``import prtkit.bakes.<module>`` keep working for one release, with a
DeprecationWarning that names the new place (docs/architecture.md, "Bake kinds").
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

#: old name -> the module that holds it now
MOVED: dict[str, str] = {
    "AdaptiveLevel": "prtkit.kinds.sh.adaptive",
    "BAKE_SUFFIXES": "prtkit.kinds.common.meta",
    "BASIS_SH": "prtkit.kinds.common.meta",
    "BASIS_WAVELET": "prtkit.kinds.common.meta",
    "BATCH_FORMATS": "prtkit.scale.batch",
    "Bake": "prtkit.kinds.sh.model",
    "BatchResult": "prtkit.scale.batch",
    "CONVENTION": "prtkit.kinds.common.meta",
    "DEFAULT_TERMS": "prtkit.kinds.wavelet.relight",
    "DaskRunner": "prtkit.scale.distributed",
    "FORMAT": "prtkit.kinds.common.meta",
    "LdprtBake": "prtkit.kinds.ldprt.model",
    "STREAM_BYTES": "prtkit.scale.stream",
    "StreamResult": "prtkit.scale.stream",
    "TextureBake": "prtkit.kinds.texture.model",
    "VERSION": "prtkit.kinds.common.meta",
    "WaveletBake": "prtkit.kinds.wavelet.model",
    "bake_adaptive": "prtkit.kinds.sh.adaptive",
    "bake_batch": "prtkit.scale.batch",
    "bake_mesh": "prtkit.kinds.sh.build",
    "bake_streamed": "prtkit.scale.stream",
    "bake_texture_mesh": "prtkit.kinds.texture.model",
    "bake_wavelet_mesh": "prtkit.kinds.wavelet.build",
    "batch_outputs": "prtkit.scale.batch",
    "check_sh_light": "prtkit.kinds.sh.relight",
    "compress_bake": "prtkit.kinds.sh.compressed",
    "fit_ldprt": "prtkit.kinds.ldprt.model",
    "is_ldprt_file": "prtkit.kinds.ldprt.glb",
    "is_matrix_bake": "prtkit.kinds.sh.model",
    "is_texture_bake_file": "prtkit.kinds.texture.glb",
    "is_wavelet_glb": "prtkit.kinds.wavelet.glb",
    "ldprt_as_bake": "prtkit.kinds.ldprt.model",
    "lightmap": "prtkit.kinds.texture.model",
    "load_any_bake": "prtkit.kinds.registry",
    "load_bake": "prtkit.kinds.registry",
    "load_glb": "prtkit.kinds.sh.glb",
    "load_ldprt": "prtkit.kinds.ldprt.glb",
    "load_ldprt_glb": "prtkit.kinds.ldprt.glb",
    "load_ldprt_npz": "prtkit.kinds.ldprt.model",
    "load_npz": "prtkit.kinds.sh.npz",
    "load_texture_bake": "prtkit.kinds.texture.glb",
    "load_texture_glb": "prtkit.kinds.texture.glb",
    "load_texture_npz": "prtkit.kinds.texture.model",
    "load_wavelet_glb": "prtkit.kinds.wavelet.glb",
    "load_wavelet_npz": "prtkit.kinds.wavelet.files",
    "material_of": "prtkit.kinds.sh.model",
    "npz_basis": "prtkit.kinds.common.members",
    "pose_frames": "prtkit.kinds.ldprt.model",
    "relight_bake": "prtkit.kinds.sh.relight",
    "relight_glossy_bake": "prtkit.kinds.sh.relight",
    "relight_ldprt_bake": "prtkit.kinds.ldprt.model",
    "relight_texture_bake": "prtkit.kinds.texture.model",
    "relight_wavelet_bake": "prtkit.kinds.wavelet.relight",
    "resolve_light": "prtkit.kinds.sh.relight",
    "resolve_wavelet_light": "prtkit.kinds.wavelet.relight",
    "save_bake": "prtkit.kinds.registry",
    "save_colored_glb": "prtkit.kinds.wavelet.files",
    "save_glb": "prtkit.kinds.sh.glb",
    "save_ldprt_glb": "prtkit.kinds.ldprt.glb",
    "save_ldprt_npz": "prtkit.kinds.ldprt.model",
    "save_npz": "prtkit.kinds.sh.npz",
    "save_texture_glb": "prtkit.kinds.texture.glb",
    "save_texture_npz": "prtkit.kinds.texture.model",
    "save_wavelet_glb": "prtkit.kinds.wavelet.glb",
    "save_wavelet_npz": "prtkit.kinds.wavelet.files",
    "should_stream": "prtkit.scale.stream",
    "texture_summary": "prtkit.kinds.texture.model",
    "transfer_image": "prtkit.kinds.texture.model",
    "validate": "prtkit.kinds.sh.model",
    "validate_wavelet": "prtkit.kinds.wavelet.model",
    "wavelet_summary": "prtkit.kinds.wavelet.model",
}

#: old submodule (prtkit.bakes.<name>) -> its module now
MODULES: dict[str, str] = {
    "adaptive": "prtkit.kinds.sh.adaptive",
    "batch": "prtkit.scale.batch",
    "build": "prtkit.kinds.sh.build",
    "checkpoint": "prtkit.scale.checkpoint",
    "compressed": "prtkit.kinds.sh.compressed",
    "cpca_blocks": "prtkit.kinds.common.cpca_blocks",
    "distributed": "prtkit.scale.distributed",
    "files": "prtkit.kinds.registry",
    "glb": "prtkit.kinds.sh.glb",
    "glossy_glb": "prtkit.kinds.sh.glossy_glb",
    "ldprt": "prtkit.kinds.ldprt.model",
    "ldprt_glb": "prtkit.kinds.ldprt.glb",
    "model": "prtkit.kinds.sh.model",
    "npz": "prtkit.kinds.sh.npz",
    "relight": "prtkit.kinds.sh.relight",
    "scene": "prtkit.kinds.dynamic.scene",
    "stream": "prtkit.scale.stream",
    "texture": "prtkit.kinds.texture.model",
    "texture_glb": "prtkit.kinds.texture.glb",
    "wavelet_files": "prtkit.kinds.wavelet.files",
    "wavelet_glb": "prtkit.kinds.wavelet.glb",
    "wavelet_model": "prtkit.kinds.wavelet.model",
}


def __getattr__(name: str):
    if name not in MOVED:
        raise AttributeError(f"module 'prtkit.bakes' has no attribute {name!r}")
    target = MOVED[name]
    warnings.warn(f"prtkit.bakes.{name} moved to {target}.{name}", DeprecationWarning, stacklevel=2)
    return getattr(importlib.import_module(target), name)


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """``import prtkit.bakes.<old module>``: the module's new home, with a DeprecationWarning."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname.startswith(__name__ + ".") and fullname.rsplit(".", 1)[1] in MODULES:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        new = MODULES[spec.name.rsplit(".", 1)[1]]
        warnings.warn(f"{spec.name} moved to {new}", DeprecationWarning, stacklevel=2)
        return importlib.import_module(new)

    def exec_module(self, module) -> None:
        pass


if not any(isinstance(f, _Alias) for f in sys.meta_path):
    sys.meta_path.append(_Alias())
