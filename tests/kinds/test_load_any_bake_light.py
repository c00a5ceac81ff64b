"""``load_any_bake`` and ``load_bake`` (the library, not only the CLI) refuse a wavelet light .npz in one
line naming it, instead of reading it as a wavelet bake."""

from __future__ import annotations

import pytest

from prtkit.cli import main
from prtkit.errors import InputError
from prtkit.kinds.registry import load_any_bake, load_bake
from prtkit.resources import hdri_dir


def test_a_wavelet_light_is_not_a_bake(tmp_path, capsys):
    light = tmp_path / "wl.npz"
    args = ["light", str(hdri_dir() / "venice_sunset_512.exr"), "--basis", "wavelet", "--cube-size", "4"]
    assert main([*args, "--terms", "8", "-o", str(light)]) == 0
    capsys.readouterr()
    with pytest.raises(InputError, match="is a wavelet light, not a bake") as exc:
        load_any_bake(light)
    assert str(light) in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(InputError, match="is a wavelet light, not a bake"):
        load_bake(light)  # the SH reader too (it would list the members a bake has and the light lacks)
