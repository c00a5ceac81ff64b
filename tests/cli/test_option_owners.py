"""Each option has one owner (docs/architecture.md, rule 3): the CLI reads its defaults and ranges from the
library, errors below cli/ name the parameter, ``sh.order_of`` derives every order, caches key on every
option that changes a bake."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from meshes import grid_plane, icosphere
from prtkit import transfer
from prtkit.cli import build_parser
from prtkit.cli.cmd_bake import sh_order
from prtkit.errors import ParameterError
from prtkit.geometry import finish_mesh
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.scene import DEFAULT_SPHERES, prepare_scene
from prtkit.kinds.sh.build import bake_mesh
from prtkit.kinds.wavelet.relight import DEFAULT_TERMS
from prtkit.scale.stream import bake_fingerprint
from prtkit.sh import order_of
from prtkit.transfer import GLOSSY_ORDER, ORDER, RESULT_FIELDS, BakeOptions, check_glossy_order

BAKE_ARGV = ["bake", "m.obj", "-o", "m.npz"]


def _action(command: str, flag: str):
    """The argparse action of ``prtkit COMMAND FLAG``."""
    sub = build_parser(command).get_default("_subparsers")[command]
    (action,) = [a for a in sub._actions if flag in a.option_strings]
    return action


def _quad():
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    return finish_mesh("quad", corners, np.array([[0, 2, 1], [0, 3, 2]]))


# --- the CLI takes its defaults and ranges from the owners ------------------------------------------------


def test_bake_order_default_is_the_owners():
    args = build_parser("bake").parse_args(BAKE_ARGV)
    # --order's default depends on --material, so argparse leaves it unset and sh_order asks the owner.
    assert args.order is None
    assert sh_order(args) == ORDER.default == BakeOptions().order
    glossy = build_parser("bake").parse_args([*BAKE_ARGV, "--material", "glossy"])
    assert sh_order(glossy) == GLOSSY_ORDER.default
    assert sh_order(build_parser("bake").parse_args([*BAKE_ARGV, "--order", "2"])) == 2


def test_bake_order_follows_its_owner(monkeypatch):
    # Not a copy of the owner's value: change the owner and the CLI follows.
    monkeypatch.setattr(transfer, "ORDER", dataclasses.replace(ORDER, default=ORDER.default + 1))
    assert sh_order(build_parser("bake").parse_args(BAKE_ARGV)) == ORDER.default + 1


def test_bake_order_range_and_help_are_the_owners(capsys):
    parser = build_parser("bake")
    assert parser.parse_args([*BAKE_ARGV, "--order", str(ORDER.hi)]).order == ORDER.hi
    with pytest.raises(SystemExit):
        parser.parse_args([*BAKE_ARGV, "--order", str(ORDER.hi + 1)])
    assert f"--order: must be {ORDER.lo}..{ORDER.hi}" in capsys.readouterr().err
    order = _action("bake", "--order")
    assert f"{ORDER.lo}..{ORDER.hi} (default {ORDER.default})" in order.help
    assert f"(default {GLOSSY_ORDER.default})" in order.help


def test_bake_flags_default_to_bake_options():
    args = build_parser("bake").parse_args(BAKE_ARGV)
    d = BakeOptions()
    assert (args.mode, args.bounces, args.channels, args.seed) == (d.mode, d.bounces, d.channels, d.seed)
    animate = build_parser("animate").parse_args(["animate", "s.glb", "--light", "l.json", "-o", "o.npz"])
    assert (animate.order, animate.rays, animate.mode, animate.seed) == (d.order, d.rays, d.mode, d.seed)
    assert animate.spheres == DEFAULT_SPHERES


def test_terms_help_is_the_wavelet_kinds_default():
    for command in ("light", "relight", "render"):
        assert f"default {DEFAULT_TERMS}" in _action(command, "--terms").help, command


# --- a bad order through the library names ``order``, never a flag -----------------------------------------


@pytest.mark.parametrize(
    "call",
    [
        lambda: BakeOptions(order=ORDER.hi + 1).check(),
        lambda: BakeOptions(order=0).check(),
        lambda: bake_mesh(_quad(), BakeOptions(mode="unshadowed", order=ORDER.hi + 1)),
        lambda: ORDER.check(2.5),
        lambda: check_glossy_order(GLOSSY_ORDER.lo - 1),
    ],
)
def test_a_bad_order_names_the_parameter(call):
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.parameter == "order"
    assert str(info.value).startswith("order: ") and "--" not in str(info.value)


def test_the_order_check_says_the_owners_range():
    with pytest.raises(ParameterError, match=rf"^order: must be {ORDER.lo}\.\.{ORDER.hi}, got {ORDER.hi + 1}$"):
        BakeOptions(order=ORDER.hi + 1).check()


# --- sh.order_of ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("n, order", [(1, 1), (4, 2), (9, 3), (16, 4), (np.int64(25), 5), (32 * 32, 32)])
def test_order_of_squares(n, order):
    assert order_of(n) == order
    assert type(order_of(n)) is int


@pytest.mark.parametrize("n", [0, 2, -1, 15, 17, -4])
def test_order_of_refuses_what_is_no_square(n):
    with pytest.raises(ValueError, match="n_coefficients"):
        order_of(n)


# --- caches and checkpoints key on every option that changes a bake ------------------------------------------


def test_result_fields_cover_every_option_but_threads_and_quiet():
    names = {f.name for f in dataclasses.fields(BakeOptions)}
    assert set(RESULT_FIELDS) == names - {"threads", "quiet"}
    fp = bake_fingerprint(_quad(), BakeOptions())
    assert set(RESULT_FIELDS) <= set(fp)


def _tiny_scene(tmp_path):
    plane, ball = grid_plane(2, 4.0), icosphere(1, 0.5)
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("ball", ball.positions, ball.faces, color=(1, 1, 1), translation=(0, 1.0, 0)),
    ]
    path = tmp_path / "scene.glb"
    path.write_bytes(scene_glb(specs))
    return path


@pytest.mark.parametrize("change", [{"channels": 3}, {"max_distance": 0.25}])
def test_a_prepared_scene_is_not_reused_for_other_options(tmp_path, change):
    path = _tiny_scene(tmp_path)
    base = BakeOptions(mode="shadowed", order=2, rays=8)
    first = prepare_scene(path, base, spheres=1)
    assert first.stats["cache"] == "miss"
    assert prepare_scene(path, base, spheres=1).stats["cache"] == "hit"
    other = dataclasses.replace(base, **change)
    second = prepare_scene(path, other, spheres=1)
    assert second.stats["cache"] == "miss"
    fresh = prepare_scene(path, other, spheres=1, cache=False)
    for a, b in zip(second.objects, fresh.objects):
        assert np.array_equal(a.transfer, b.transfer)


def test_iteration_defaults_come_from_their_owners():
    """compress --iterations and ldprt --iterations: the CLI's defaults are the library's constants."""
    from prtkit.cli import build_parser
    from prtkit.compress.cpca import ITERATIONS, cpca
    from prtkit.sh.zonal_fit import FIT_ITERATIONS, fit_zonal

    assert build_parser("compress").parse_args(["compress", "b.npz", "-o", "c.npz"]).iterations == ITERATIONS
    assert build_parser("ldprt").parse_args(["ldprt", "b.npz", "-o", "l.npz"]).iterations == FIT_ITERATIONS
    assert inspect.signature(cpca).parameters["iterations"].default == ITERATIONS
    assert inspect.signature(fit_zonal).parameters["iterations"].default == FIT_ITERATIONS
