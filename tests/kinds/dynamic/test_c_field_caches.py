"""The SH and wavelet shadow-field caches (``SCENE.fields.npz``, ``SCENE.wfields.npz``; kinds.dynamic.fields and
kinds.dynamic.wavelet_field_cache): what both hold (the version, per field J its key, centre, bound, radii and
look-up error) checked by one reader, each cache's own tables by its own; every member a rewriting tool could
break refused in one line naming the file, by the library and by ``prtkit info``, and a sound cache read back
exactly (the fields' arrays equal to the baked ones, bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from hostile import run_prtkit
from prtkit.errors import InputError
from prtkit.io.npz import deterministic_npz
from prtkit.kinds.dynamic.fields import OtherVersion, fields_npz, load_fields_cache
from prtkit.kinds.dynamic.wavelet_field_cache import OtherVersion as WaveletOtherVersion
from prtkit.kinds.dynamic.wavelet_field_cache import load_wavelet_fields_cache, wavelet_fields_npz
from prtkit.transfer.shadow_field import FieldOptions, bake_occlusion_field
from prtkit.transfer.wavelet_field import WaveletFieldOptions, bake_wavelet_field

BALL = trimesh.creation.icosphere(0, radius=0.5)


@pytest.fixture(scope="module")
def caches(tmp_path_factory):
    """(folder, {"sh": (members, reader, field), "wavelet": ...}): one field under key "k" in each cache."""
    d = tmp_path_factory.mktemp("field_caches")
    sh = bake_occlusion_field(BALL.vertices, BALL.faces, FieldOptions(2, shells=2, n_theta=3, n_phi=4, rays=16))
    wf = bake_wavelet_field(BALL.vertices, BALL.faces, WaveletFieldOptions(2, 8, shells=2, n_theta=3, n_phi=4))
    out = {}
    for name, blob, reader, field in (
        ("sh", fields_npz({"k": sh}, {"k": 0.25}), load_fields_cache, sh),
        ("wavelet", wavelet_fields_npz({"k": wf}, {"k": 0.5}), load_wavelet_fields_cache, wf),
    ):
        (d / f"good.{name}.npz").write_bytes(blob)
        with np.load(d / f"good.{name}.npz") as z:
            out[name] = ({k: z[k] for k in z.files}, reader, field)
    return d, out


def test_sound_caches_read_back_exactly(caches):
    d, c = caches
    members, reader, sh = c["sh"]
    got, err = reader(d / "good.sh.npz")["k"]
    assert err == 0.25 and got.coeffs.tobytes() == np.asarray(sh.coeffs, np.float32).tobytes()
    assert np.array_equal(got.radii, sh.radii) and np.array_equal(got.center, sh.center) and got.bound == sh.bound
    members, reader, wf = c["wavelet"]
    got, err = reader(d / "good.wavelet.npz")["k"]
    assert err == 0.5 and got.size == wf.size and np.array_equal(got.indices, wf.indices)
    assert got.values.tobytes() == wf.values.tobytes() and np.array_equal(got.radii, wf.radii)
    assert np.array_equal(got.center, wf.center) and got.bound == wf.bound
    assert set(members) == {"version", "key_0", "center_0", "bound_0", "radii_0", "indices_0", "values_0", "size_0",
                            "error_0"}  # fmt: skip


def _set(name, value):
    return lambda m: {**m, name: value(m[name]) if callable(value) else value}


def _drop(name):
    return lambda m: {k: v for k, v in m.items() if k != name}


#: Edits of what both caches hold: (edit, words of the refusal).
COMMON = {
    "no version": (_drop("version"), "cache version None, this prtkit reads"),
    "other version": (_set("version", np.array(99)), "cache version 99, this prtkit reads"),
    "version text": (_set("version", np.array("2")), "'version'"),
    "a stray member": (lambda m: {**m, "notes": np.zeros(2)}, "holds arrays prtkit never writes ('notes')"),
    "a stray field member": (lambda m: {**m, "colour_0": np.zeros(2)}, "never writes ('colour_0')"),
    "no radii": (_drop("radii_0"), "field 0 lacks radii"),
    "no key": (_drop("key_0"), "field 0 lacks key"),
    "a member of no field": (lambda m: {**m, "radii_1": m["radii_0"]}, "field 1 lacks"),
    "key not text": (_set("key_0", np.array(7)), "'key_0' has shape () of type int64, expected a short text"),
    "key of keys": (_set("key_0", np.array(["a", "b"])), "'key_0' has shape (2,)"),
    "key too long": (_set("key_0", np.array("x" * 300)), "'key_0' has shape () of type <U300"),
    "NaN radius": (_set("radii_0", lambda r: np.full_like(r, np.nan)), "'radii_0' contains NaN or Inf"),
    "radii falling": (_set("radii_0", lambda r: r[::-1].copy()), "'radii_0' must be positive and increasing"),
    "negative radius": (_set("radii_0", lambda r: -r), "'radii_0' must be positive and increasing"),
    "radii count": (_set("radii_0", np.ones(5)), "'radii_0' has shape (5,) of type float64, expected floats of shape"),
    "integer bound": (_set("bound_0", np.array(3)), "'bound_0' has shape () of type int64, expected floats"),
    "Inf bound": (_set("bound_0", np.array(np.inf)), "'bound_0' contains NaN or Inf"),
    "flat centre": (_set("center_0", np.zeros(2)), "'center_0' has shape (2,) of type float64, expected floats"),
    "NaN error": (_set("error_0", np.array(np.nan)), "'error_0' contains NaN or Inf"),
    "error list": (_set("error_0", np.zeros(2)), "'error_0' has shape (2,)"),
}
#: ... and of each cache's own tables.
OWN = {
    "sh": {
        "wavelet tables": (lambda m: {**m, "size_0": np.array(2)}, "never writes ('size_0')"),
        "no coeffs": (_drop("coeffs_0"), "field 0 lacks coeffs"),
        "coeffs 3-D": (_set("coeffs_0", lambda a: a[..., 0]), "expected (shells, theta, phi, n^2)"),
        "coeffs not n^2": (_set("coeffs_0", lambda a: a[..., :3]), "expected (shells, theta, phi, n^2)"),
        "NaN coeffs": (_set("coeffs_0", lambda a: np.full_like(a, np.nan)), "'coeffs_0' contains NaN or Inf"),
        "integer coeffs": (_set("coeffs_0", lambda a: a.astype(np.int32)), "'coeffs_0' has shape"),
    },
    "wavelet": {
        "SH tables": (lambda m: {**m, "coeffs_0": np.zeros((2, 3, 4, 4))}, "never writes ('coeffs_0')"),
        "no size": (_drop("size_0"), "field 0 lacks size"),
        "no values": (_drop("values_0"), "field 0 lacks values"),
        "size 3": (_set("size_0", np.array(3)), "'size_0' is 3, not a cube size"),
        "size text": (_set("size_0", np.array("2")), "'size_0'"),
        "int64 indices": (_set("indices_0", lambda a: a.astype(np.int64)), "must be int32 and floats of one shape"),
        "values of another shape": (_set("values_0", lambda a: a[..., :4]), "must be int32 and floats of one shape"),
        "integer values": (_set("values_0", lambda a: a.astype(np.int32)), "must be int32 and floats of one shape"),
        "index past 6 N^2": (_set("indices_0", lambda a: a + 24), "'indices_0' must lie in 0..23"),
        "negative index": (_set("indices_0", lambda a: a - 30), "'indices_0' must lie in 0..23"),
        "NaN values": (_set("values_0", lambda a: np.full_like(a, np.nan)), "'values_0' contains NaN or Inf"),
    },
}
CASES = [(b, k) for b in ("sh", "wavelet") for k in sorted(COMMON)] + [(b, k) for b in OWN for k in sorted(OWN[b])]


@pytest.mark.parametrize("basis, case", CASES)
def test_a_broken_cache_is_refused_in_one_line(caches, tmp_path, basis, case):
    d, c = caches
    members, reader, _ = c[basis]
    edit, words = COMMON[case] if case in COMMON else OWN[basis][case]
    suffix = ".fields.npz" if basis == "sh" else ".wfields.npz"
    bad = tmp_path / f"bad{suffix}"
    bad.write_bytes(deterministic_npz(edit(dict(members))))
    with pytest.raises(InputError, match=None) as exc:
        reader(bad)
    msg = str(exc.value)
    assert words in msg and str(bad) in msg and "\n" not in msg, msg
    if "version" in case and case != "version text":
        assert isinstance(exc.value, OtherVersion if basis == "sh" else WaveletOtherVersion)


@pytest.mark.parametrize("basis", ["sh", "wavelet"])
def test_info_refuses_a_broken_cache_and_a_link_in_one_line(caches, tmp_path, basis):
    d, c = caches
    members, reader, _ = c[basis]
    suffix = ".fields.npz" if basis == "sh" else ".wfields.npz"
    bad = tmp_path / f"bad{suffix}"
    bad.write_bytes(deterministic_npz({**members, "radii_0": -members["radii_0"]}))
    r = run_prtkit(["info", bad])
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 2 and len(lines) == 1 and str(bad) in lines[0] and "positive and increasing" in lines[0]
    link = tmp_path / f"link{suffix}"
    link.symlink_to(d / f"good.{basis}.npz")
    with pytest.raises(InputError, match="is a symbolic link"):
        reader(link)
