"""Errors below the CLI name parameters, the CLI prints flags (docs/architecture.md, rule 4; prtkit.cli._params)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import trimesh

from prtkit.cli import main
from prtkit.cli._params import cli_message, flag_of
from prtkit.errors import InputError, ParameterError, PrtkitError


def test_parameter_error_message_and_attributes():
    exc = ParameterError("weighting", "expected one of none, area, transport, got 'cosine'")
    assert str(exc) == "weighting: expected one of none, area, transport, got 'cosine'"
    assert exc.parameter == "weighting" and exc.problem == "expected one of none, area, transport, got 'cosine'"
    # A user-facing error (the CLI prints it in one line) and a bad value (callers catching ValueError keep working).
    assert isinstance(exc, PrtkitError) and isinstance(exc, ValueError)
    back = pickle.loads(pickle.dumps(exc))  # e.g. raised in a worker process
    assert type(back) is ParameterError and (back.parameter, back.problem, str(back)) == (
        exc.parameter,
        exc.problem,
        str(exc),
    )


@pytest.mark.parametrize(
    "parameter,flag",
    [
        ("set_name", "--set"),
        ("eye", "--view"),
        ("preset", "--material-preset"),
        ("cube_size", "--cube-size"),
        ("sigma_s_prime", "--sigma-s-prime"),
        ("weighting", "--weighting"),
    ],
)
def test_flag_of(parameter, flag):
    assert flag_of(parameter) == flag


def test_cli_message():
    assert cli_message(ParameterError("set_name", "transfer set 'x' is not in this bake")) == (
        "--set: transfer set 'x' is not in this bake"
    )
    assert cli_message(ParameterError("lobes", "must be 1..4, got 0")) == "--lobes: must be 1..4, got 0"
    # API hints become CLI hints, in any error; other messages are left as they are.
    reproject = InputError("l.json", "light has order 3 but the bake has order 4; re-project the light at order 4")
    assert cli_message(reproject) == (
        "l.json: light has order 3 but the bake has order 4; re-project it with 'prtkit light SOURCE --order 4'"
    )
    wavelet = ParameterError(
        "light", "cube size 8 does not match; re-project the light at cube size 16 (basis wavelet)"
    )
    assert cli_message(wavelet) == (
        "--light: cube size 8 does not match; re-project it with 'prtkit light MAP --basis wavelet --cube-size 16'"
    )
    atlas = InputError("m.glb", "has no texture coordinates (TEXCOORD_0); use atlas='auto'")
    assert cli_message(atlas) == "m.glb: has no texture coordinates (TEXCOORD_0); use --atlas auto"
    resume = ParameterError("resume", "the checkpoint o.partial is of a different bake; bake again without resuming")
    assert cli_message(resume) == "--resume: the checkpoint o.partial is of a different bake; bake without --resume"
    assert cli_message(PrtkitError("x.npz: not a bake")) == "x.npz: not a bake"


def _bad_calls():
    from prtkit.kinds.sh.relight import relight_glossy_bake
    from prtkit.lights.checks import check_light
    from prtkit.lights.ops import parse_window
    from prtkit.scale.distributed import parse_scheduler
    from prtkit.transfer.material import parse_lobe
    from prtkit.transfer.multipole import Dipole
    from prtkit.wavelet import check_terms

    class DiffuseBake:  # material_of(bake) reads meta["material"]: none, a diffuse bake
        meta: dict = {}

    return {
        "window": lambda: parse_window("bogus"),
        "lobe": lambda: parse_lobe("ward:3"),
        "scheduler": lambda: parse_scheduler("local:0"),
        "light": lambda: check_light(np.zeros((16, 3)), 3),
        "sigma_a": lambda: Dipole.make([-1.0] * 3, [1.0] * 3),
        "preset": lambda: Dipole.preset("jade"),
        "terms": lambda: check_terms(0, 4),
        "eye": lambda: relight_glossy_bake(DiffuseBake(), np.zeros((9, 3)), (0.0, 0.0, 1.0)),
    }


@pytest.mark.parametrize("parameter", list(_bad_calls()))
def test_library_names_the_parameter_not_a_flag(parameter):
    with pytest.raises(ParameterError) as info:
        _bad_calls()[parameter]()
    assert info.value.parameter == parameter
    assert str(info.value).startswith(f"{parameter}: ") and "--" not in str(info.value)


def test_resuming_a_different_bake_names_resume(tmp_path):
    from prtkit.scale.checkpoint import Checkpoint

    out = tmp_path / "o.npz"
    Checkpoint.open(out, {"seed": 7}, resume=False).close()
    with pytest.raises(ParameterError, match=r"seed: 7 there, 8 now\); bake again without resuming") as info:
        Checkpoint.open(out, {"seed": 8}, resume=True)
    assert info.value.parameter == "resume" and "--" not in str(info.value)


def test_a_light_of_another_order_says_reproject_in_api_words(tmp_path):
    from prtkit.kinds.sh.relight import resolve_light
    from prtkit.lights import constant, save_light

    light = tmp_path / "l3.json"
    save_light(light, constant(1.0, 3))
    with pytest.raises(InputError, match="re-project the light at order 2$") as info:
        resolve_light(light, 2)
    assert "--" not in str(info.value) and "prtkit light" not in str(info.value)


def _error_line(capsys, argv) -> str:
    capsys.readouterr()
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("prtkit: error: "), err
    return err[len("prtkit: error: ") : -1]


def test_cli_prints_the_flag(tmp_path, capsys):
    out = tmp_path / "l.json"
    assert _error_line(capsys, ["light", "--constant", "1", "--window", "box:3", "-o", out]) == (
        "--window: unknown window 'box' (expected hanning, lanczos or none)"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    "args,line",
    [
        (["--material-preset", "jade"], "--material-preset: unknown 'jade' (known: "),
        (["--sigma-a=-0.1", "--sigma-s-prime", "1"], "--sigma-a: absorption must be finite and >= 0 (1/mm), got "),
    ],
)
def test_cli_dipole_errors_name_the_flag(tmp_path, capsys, args, line):
    mesh = tmp_path / "ball.obj"
    trimesh.creation.icosphere(1).export(mesh)
    out = tmp_path / "o.npz"
    assert _error_line(capsys, ["bake", mesh, "--mode", "subsurface", "-o", out, *args]).startswith(line)
    assert not out.exists()


def test_cli_reproject_hint_is_a_command(tmp_path, capsys):
    mesh, bake, light, out = tmp_path / "ball.obj", tmp_path / "b.npz", tmp_path / "l3.json", tmp_path / "r.npz"
    trimesh.creation.icosphere(1).export(mesh)
    assert main([str(a) for a in ["bake", mesh, "-o", bake, "--rays", "4", "--order", "2", "--quiet"]]) == 0
    assert main([str(a) for a in ["light", "--constant", "1", "--order", "3", "-o", light, "-q"]]) == 0
    assert _error_line(capsys, ["relight", bake, "--light", light, "-o", out]) == (
        f"{light}: light has order 3 but the bake has order 2; re-project it with 'prtkit light SOURCE --order 2'"
    )
    assert not out.exists()
