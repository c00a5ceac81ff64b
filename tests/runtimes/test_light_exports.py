"""SH light exports (prtkit.lights.exports) against independent re-implementations of each engine.

Each engine's evaluation is re-written here from its source (quoted beside it), reading the exported
file as the engine would (the three.js JSON's ``sh`` array, cmgen's sh.txt through the loader's
``sscanf("(%f,%f,%f)")``, the Unity floats), and compared at 200 random normals with prtkit's own
radiance (:func:`prtkit.sh.reconstruct`) and irradiance (:func:`prtkit.lights.irradiance`) of a light
that has no symmetry: a coloured directional light from an oblique direction plus a coloured
hemisphere about a tilted axis.  Errors are relative to the largest value over normals and channels.

The three.js test also runs the real three (viewer/node_modules, r187) through
``node --test viewer/tests/three_lightprobe.test.mjs``: ``ObjectLoader().parse`` of the exported JSON
and its ``sh.getIrradianceAt`` / ``getAt`` against numbers written here.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from prtkit import sh
from prtkit.lights import directional, hemisphere, irradiance
from prtkit.runtimes.engines.engine_bases import FRAMES, engine_map
from prtkit.runtimes.engines.exports import (
    EXPORT_FORMATS,
    dropped_bands,
    export_text,
    filament_coefficients,
    to_engine_order,
    to_filament,
    to_three,
    to_unity,
    to_unity_csharp,
    unity_coefficients,
)

ROOT = Path(__file__).resolve().parents[2]
NODE = shutil.which("node")
REL = 1e-6


def _light(order: int = 3) -> np.ndarray:
    sun = directional((0.3, 0.8, -0.5), (1.0, 0.8, 0.6), order)
    sky = hemisphere((0.2, 0.3, 0.5), (0.06, 0.04, 0.02), order, up=(0.2, 1.0, 0.3))
    return sun + sky


def _normals(n: int = 200, seed: int = 0) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _rel(got, want) -> float:
    return float(np.max(np.abs(np.asarray(got) - want)) / np.max(np.abs(want)))


def _prtkit(light):
    n = _normals()
    return n, sh.reconstruct(light, n), sh.reconstruct(irradiance(light), n)


# ---------------------------------------------------------------------------- three.js


def _three_get_at(c, n):
    # three.js r187 src/math/SphericalHarmonics3.js, getAt( normal, target ):
    #   target.copy( coeff[ 0 ] ).multiplyScalar( 0.282095 );
    #   target.addScaledVector( coeff[ 1 ], 0.488603 * y );  ... coeff[ 2 ] * z, coeff[ 3 ] * x
    #   target.addScaledVector( coeff[ 4 ], 1.092548 * ( x * y ) );  coeff[ 5 ] ( y * z )
    #   target.addScaledVector( coeff[ 6 ], 0.315392 * ( 3.0 * z * z - 1.0 ) );
    #   target.addScaledVector( coeff[ 7 ], 1.092548 * ( x * z ) );
    #   target.addScaledVector( coeff[ 8 ], 0.546274 * ( x * x - y * y ) );
    x, y, z = n
    return (
        c[0] * 0.282095
        + c[1] * (0.488603 * y)
        + c[2] * (0.488603 * z)
        + c[3] * (0.488603 * x)
        + c[4] * (1.092548 * (x * y))
        + c[5] * (1.092548 * (y * z))
        + c[6] * (0.315392 * (3.0 * z * z - 1.0))
        + c[7] * (1.092548 * (x * z))
        + c[8] * (0.546274 * (x * x - y * y))
    )


def _three_irradiance_at(c, n):
    # three.js r187 getIrradianceAt( normal, target ) (the same constants as the GLSL shGetIrradianceAt):
    #   target.copy( coeff[ 0 ] ).multiplyScalar( 0.886227 ); // π * 0.282095
    #   target.addScaledVector( coeff[ 1 ], 2.0 * 0.511664 * y ); // ( 2 * π / 3 ) * 0.488603  (z, x likewise)
    #   target.addScaledVector( coeff[ 4 ], 2.0 * 0.429043 * x * y ); // ( π / 4 ) * 1.092548  (yz likewise)
    #   target.addScaledVector( coeff[ 6 ], 0.743125 * z * z - 0.247708 ); // ( π / 4 ) * 0.315392 * 3
    #   target.addScaledVector( coeff[ 7 ], 2.0 * 0.429043 * x * z );
    #   target.addScaledVector( coeff[ 8 ], 0.429043 * ( x * x - y * y ) ); // ( π / 4 ) * 0.546274
    x, y, z = n
    return (
        c[0] * 0.886227
        + c[1] * (2.0 * 0.511664 * y)
        + c[2] * (2.0 * 0.511664 * z)
        + c[3] * (2.0 * 0.511664 * x)
        + c[4] * (2.0 * 0.429043 * x * y)
        + c[5] * (2.0 * 0.429043 * y * z)
        + c[6] * (0.743125 * z * z - 0.247708)
        + c[7] * (2.0 * 0.429043 * x * z)
        + c[8] * (0.429043 * (x * x - y * y))
    )


def _three_coefficients(doc):
    # ObjectLoader: case 'LightProbe': new SphericalHarmonics3().fromArray( data.sh ), and fromArray reads
    # coefficients[ i ].fromArray( array, offset + ( i * 3 ) ) for i < 9.
    arr = doc["object"]["sh"]
    assert len(arr) == 27
    return [np.array(arr[3 * i : 3 * i + 3]) for i in range(9)]


def test_three_matches_prtkit():
    L = _light()
    doc = json.loads(json.dumps(to_three(L)))  # through JSON, as a file would go
    c = _three_coefficients(doc)
    n, rad, irr = _prtkit(L)
    got_irr = np.array([_three_irradiance_at(c, d) for d in n])
    got_rad = np.array([_three_get_at(c, d) for d in n])
    e_irr, e_rad = _rel(got_irr, irr), _rel(got_rad, rad)
    print(f"three: irradiance rel {e_irr:.2e}, radiance rel {e_rad:.2e}")
    # The coefficients are fitted to getIrradianceAt as written, so it is exact; getAt's six-digit constants
    # are not exactly getIrradianceAt's divided by A_l (0.886227 vs pi * 0.282095 ...), hence ~1e-6 there.
    assert e_irr < 1e-9
    assert e_rad < REL


def test_three_json_layout():
    doc = to_three(_light())
    assert doc["metadata"] == {"version": 4.7, "type": "Object", "generator": "Object3D.toJSON"}
    obj = doc["object"]
    assert obj["type"] == "LightProbe" and obj["intensity"] == 1.0 and obj["color"] == 0xFFFFFF
    assert obj["matrix"] == [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    assert to_three(_light()) == doc  # deterministic (the uuid comes from the numbers)
    assert to_three(2 * _light())["object"]["uuid"] != obj["uuid"]
    with pytest.raises(ValueError, match="intensity"):
        to_three(_light(), intensity=float("nan"))


@pytest.mark.skipif(NODE is None, reason="node is not installed (the viewer needs Node 20)")
def test_three_real_objectloader(tmp_path):
    if not (ROOT / "viewer" / "node_modules" / "three").is_dir():
        pytest.skip("viewer/node_modules is missing (cd viewer && npm ci)")
    L = _light()
    n, rad, irr = _prtkit(L)
    cases = {"probe": to_three(L), "normals": n.tolist(), "radiance": rad.tolist(), "irradiance": irr.tolist()}
    path = tmp_path / "three_cases.json"
    path.write_text(json.dumps(cases))
    r = subprocess.run(
        [NODE, "--test", "viewer/tests/three_lightprobe.test.mjs"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PRTKIT_THREE_LIGHTPROBE": str(path)},
    )
    print(r.stdout[-2000:])
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "# pass 3" in r.stdout and "# skipped 0" in r.stdout


# ---------------------------------------------------------------------------- Filament


def _read_sh_txt(text: str) -> np.ndarray:
    # filament samples/common IBL::loadFromDirectory: for (float3& band : mBands) { std::getline(shReader, line);
    #     int n = sscanf(line.c_str(), "(%f,%f,%f)", &band.r, &band.g, &band.b); if (n != 3) return false; }
    num = r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
    lines = text.splitlines()
    bands = []
    for line in lines[:9]:
        m = re.match(rf"\({num},{num},{num}\)", line)
        assert m, f"sscanf would not read {line!r}"
        bands.append([float(v) for v in m.groups()])
    return np.array(bands)


def _filament_irradiance_sh(sh9, n):
    # filament shaders/src/light_indirect.fs (SPHERICAL_HARMONICS_BANDS 3):
    #   vec3 Irradiance_SphericalHarmonics(const vec3 n) { return max(
    #         frameUniforms.iblSH[0]
    #       + frameUniforms.iblSH[1] * (n.y) + frameUniforms.iblSH[2] * (n.z) + frameUniforms.iblSH[3] * (n.x)
    #       + frameUniforms.iblSH[4] * (n.y * n.x) + frameUniforms.iblSH[5] * (n.y * n.z)
    #       + frameUniforms.iblSH[6] * (3.0 * n.z * n.z - 1.0) + frameUniforms.iblSH[7] * (n.z * n.x)
    #       + frameUniforms.iblSH[8] * (n.x * n.x - n.y * n.y), 0.0); }
    x, y, z = n
    s = sh9
    v = s[0] + s[1] * y + s[2] * z + s[3] * x + s[4] * (y * x) + s[5] * (y * z)
    v = v + s[6] * (3.0 * z * z - 1.0) + s[7] * (z * x) + s[8] * (x * x - y * y)
    return np.maximum(v, 0.0)


def _factorial(n: int, d: int = 1) -> float:
    # libs/ibl CubemapSH.cpp: "returns n! / d!"
    return math.factorial(max(1, n)) / math.factorial(max(1, d))


def _kml(m: int, l: int) -> float:
    # CubemapSH::Kml: sqrt((2*l + 1) / 4*pi) * sqrt( (l-|m|)! / (l+|m|)! ) = sqrt(K) * (M_2_SQRTPI * 0.25)
    m = abs(m)
    return math.sqrt((2 * l + 1) * _factorial(l - m, l + m)) * (2.0 / math.sqrt(math.pi) * 0.25)


def _ki(bands: int = 3) -> np.ndarray:
    # CubemapSH::Ki: K[SHindex(0, l)] = Kml(0, l); K[SHindex(+-m, l)] = F_SQRT2 * Kml(m, l)
    k = np.empty(bands * bands)
    for l in range(bands):
        k[l * (l + 1)] = _kml(0, l)
        for m in range(1, l + 1):
            k[l * (l + 1) + m] = k[l * (l + 1) - m] = math.sqrt(2.0) * _kml(m, l)
    return k


def _compute_sh_basis(s, bands: int = 3) -> np.ndarray:
    # CubemapSH::computeShBasis, line by line (non-normalised: Legendre P(l,m) with the Condon-Shortley
    # (1 - 2m) factor, divided by sin^m, then times (cos, sin)(m phi) sin^m by the Cm/Sm recursion).
    shb = np.zeros(bands * bands)
    idx = lambda m, l: l * (l + 1) + m  # noqa: E731  (SHindex)
    pml_2, pml_1 = 0.0, 1.0
    shb[0] = pml_1
    for l in range(1, bands):
        pml = ((2 * l - 1.0) * pml_1 * s[2] - (l - 1.0) * pml_2) / l
        pml_2, pml_1 = pml_1, pml
        shb[idx(0, l)] = pml
    pmm = 1.0
    for m in range(1, bands):
        pmm = (1.0 - 2 * m) * pmm
        pml_2 = pmm
        pml_1 = (2 * m + 1.0) * pmm * s[2]
        shb[idx(-m, m)] = shb[idx(m, m)] = pml_2
        if m + 1 < bands:
            shb[idx(-m, m + 1)] = shb[idx(m, m + 1)] = pml_1
            for l in range(m + 2, bands):
                pml = ((2 * l - 1.0) * pml_1 * s[2] - (l + m - 1.0) * pml_2) / (l - m)
                pml_2, pml_1 = pml_1, pml
                shb[idx(-m, l)] = shb[idx(m, l)] = pml
    cm, sm = s[0], s[1]
    for m in range(1, bands + 1):
        for l in range(m, bands):
            shb[idx(-m, l)] *= sm
            shb[idx(m, l)] *= cm
        cm, sm = cm * s[0] - sm * s[1], sm * s[0] + cm * s[1]
    return shb


def _truncated_cos_sh(l: int) -> float:
    # CubemapSH::computeTruncatedCosSh: l=0: F_PI; l=1: 2*F_PI/3; odd: 0; else
    #   2*F_PI * ((l_2 & 1u) ? 1 : -1) / ((l + 2) * (l - 1)) * factorial(l, l_2) / (factorial(l_2) * (1 << l))
    if l == 0:
        return math.pi
    if l == 1:
        return 2 * math.pi / 3
    if l & 1:
        return 0.0
    l_2 = l // 2
    a0 = (1.0 if l_2 & 1 else -1.0) / ((l + 2) * (l - 1))
    a1 = _factorial(l, l_2) / (_factorial(l_2) * (1 << l))
    return 2 * math.pi * a0 * a1


# CubemapSH::preprocessSHForShader: SH[i] *= A[i] * F_1_PI with (float constants as written)
_SQRT_PI, _SQRT_3, _SQRT_5, _SQRT_15 = 1.7724538509, 1.7320508076, 2.2360679775, 3.8729833462
_PRE_A = [
    1.0 / (2.0 * _SQRT_PI),
    -_SQRT_3 / (2.0 * _SQRT_PI),
    _SQRT_3 / (2.0 * _SQRT_PI),
    -_SQRT_3 / (2.0 * _SQRT_PI),
    _SQRT_15 / (2.0 * _SQRT_PI),
    -_SQRT_15 / (2.0 * _SQRT_PI),
    _SQRT_5 / (4.0 * _SQRT_PI),
    -_SQRT_15 / (2.0 * _SQRT_PI),
    _SQRT_15 / (4.0 * _SQRT_PI),
]
# IndirectLight::Builder::radiance: irradiance[i] = sh[i] * A[i], static_assert'ed to these six digits.
_BUILDER_RADIANCE_A = [0.282095, -0.325735, 0.325735, -0.325735, 0.273137, -0.273137, 0.078848, -0.273137, 0.136569]


def test_filament_irradiance_form_matches_prtkit():
    L = _light()
    text = to_filament(L)
    assert text.splitlines()[0].endswith("// L00, irradiance, pre-scaled base")
    assert text.splitlines()[1].endswith("// L1-1, irradiance, pre-scaled base")
    ibl_sh = _read_sh_txt(text)
    n, _, irr = _prtkit(L)
    assert irr.min() > 0  # the shader's max(..., 0) does not bite for this light
    got = np.array([_filament_irradiance_sh(ibl_sh, d) for d in n])
    e = _rel(got, irr / math.pi)
    print(f"filament pre-scaled irradiance: rel {e:.2e}")
    assert e < REL  # 15 printed decimals


def test_filament_radiance_form_matches_prtkit():
    L = _light()
    text = to_filament(L, "radiance")
    assert text.splitlines()[4].endswith("// L2-2") and "irradiance" not in text
    rad_sh = _read_sh_txt(text)
    n, rad, irr = _prtkit(L)
    # CubemapSH::renderSH: c += sh[i] * (K[i] * SHb[i]) -- the radiance (before its final c *= F_1_PI).
    k = _ki()
    got = np.array([(k * _compute_sh_basis(d)) @ rad_sh for d in n])
    e_rad = _rel(got, rad)
    # cmgen --sh-shader: computeSH(irradiance=true) multiplies band l by computeTruncatedCosSh(l), then
    # preprocessSHForShader by A[i] / pi: that must give the pre-scaled irradiance file.
    pre = np.array([rad_sh[i] * _truncated_cos_sh(sh.band_of(i)) * _PRE_A[i] / math.pi for i in range(9)])
    e_pre = _rel(pre, _read_sh_txt(to_filament(L)))
    # IndirectLight::Builder::radiance(3, sh) -> the shader's irradiance: its A[] are rounded to six digits
    # (0.136569 for 0.13656855...), a few 1e-6 of the x^2 - y^2 term.
    built = np.array([rad_sh[i] * _BUILDER_RADIANCE_A[i] for i in range(9)])
    e_built = _rel([_filament_irradiance_sh(built, d) for d in n], irr / math.pi)
    print(f"filament radiance: rel {e_rad:.2e}; cmgen pre-scaling rel {e_pre:.2e}; Builder::radiance rel {e_built:.2e}")
    assert e_rad < REL
    assert e_pre < 1e-9
    assert e_built < 5e-6


# ---------------------------------------------------------------------------- Unity


def _unity_shader_constants(sh27):
    # SphericalHarmonicsL2 -> unity_SHAr..unity_SHC, GetShaderConstantsFromNormalizedSH (Unity's C++,
    # mirrored in the SRP/LookDev C#):
    #   outCoefficients[i].x = ambientProbe[i, 3]; .y = ambientProbe[i, 1]; .z = ambientProbe[i, 2];
    #   outCoefficients[i].w = ambientProbe[i, 0] - ambientProbe[i, 6];
    #   outCoefficients[i + 3].x = ambientProbe[i, 4]; .y = ambientProbe[i, 5]; .z = ambientProbe[i, 6] * 3f;
    #   outCoefficients[i + 3].w = ambientProbe[i, 7];
    #   outCoefficients[6] = (ambientProbe[0, 8], ambientProbe[1, 8], ambientProbe[2, 8], 1)
    p = lambda rgb, k: sh27[rgb * 9 + k]  # noqa: E731
    out = [None] * 7
    for i in range(3):
        out[i] = np.array([p(i, 3), p(i, 1), p(i, 2), p(i, 0) - p(i, 6)])
        out[i + 3] = np.array([p(i, 4), p(i, 5), p(i, 6) * 3.0, p(i, 7)])
    out[6] = np.array([p(0, 8), p(1, 8), p(2, 8), 1.0])
    return out


def _shade_sh9(consts, nu):
    # UnityCG.cginc: ShadeSH9 (half4 normal) with normal.w = 1:
    #   SHEvalLinearL0L1: x.r = dot(unity_SHAr, normal); (g, b likewise)
    #   SHEvalLinearL2:   half4 vB = normal.xyzz * normal.yzzx; x1.r = dot(unity_SHBr, vB);
    #                     half vC = normal.x*normal.x - normal.y*normal.y; x2 = unity_SHC.rgb * vC;
    shar, shag, shab, shbr, shbg, shbb, shc = consts
    n4 = np.array([nu[0], nu[1], nu[2], 1.0])
    vb = n4[[0, 1, 2, 2]] * n4[[1, 2, 2, 0]]
    vc = nu[0] * nu[0] - nu[1] * nu[1]
    l01 = np.array([shar @ n4, shag @ n4, shab @ n4])
    l2 = np.array([shbr @ vb, shbg @ vb, shbb @ vb]) + shc[:3] * vc
    return l01 + l2


def test_unity_matches_prtkit():
    L = _light()
    doc = json.loads(json.dumps(to_unity(L)))
    assert len(doc["sh"]) == 27
    consts = _unity_shader_constants(doc["sh"])
    n, rad, irr = _prtkit(L)
    # glTFast / UnityGLTF import glTF by negating X: a glTF normal n is the Unity normal (-x, y, z).
    nu = n * np.array([-1.0, 1.0, 1.0])
    got = np.array([_shade_sh9(consts, d) for d in nu])
    e_irr = _rel(got, irr / math.pi)
    # HDRP's DenormalizeSH multiplies sh[c, i] by 1 / kNormalizationConstants
    #   { 1/c0, -1/c1, 1/c1, -1/c1, 1/c2, -1/c2, 1/c3, -1/c2, 1/c4 }, c0 = 1/(2 sqrt(pi)), c1 = sqrt(3)/(3 sqrt(pi)),
    #   c2 = sqrt(15)/(8 sqrt(pi)), c3 = sqrt(5)/(16 sqrt(pi)), c4 = sqrt(15)/(16 sqrt(pi)) ("canonical values of SH"):
    # the radiance in the real orthonormal SH with the Condon-Shortley phase (Filament's computeShBasis x Ki).
    c0, c1, c2 = (
        1 / (2 * math.sqrt(math.pi)),
        math.sqrt(3) / (3 * math.sqrt(math.pi)),
        math.sqrt(15) / (8 * math.sqrt(math.pi)),
    )
    c3, c4 = math.sqrt(5) / (16 * math.sqrt(math.pi)), math.sqrt(15) / (16 * math.sqrt(math.pi))
    inv = np.array([1 / c0, -1 / c1, 1 / c1, -1 / c1, 1 / c2, -1 / c2, 1 / c3, -1 / c2, 1 / c4])
    canon = np.array(doc["sh"]).reshape(3, 9).T * inv[:, None]
    k = _ki()
    got_rad = np.array([(k * _compute_sh_basis(d)) @ canon for d in nu])
    e_rad = _rel(got_rad, rad)
    print(f"unity: ShadeSH9 vs irradiance/pi rel {e_irr:.2e}; DenormalizeSH radiance rel {e_rad:.2e}")
    assert e_irr < REL
    assert e_rad < REL


def test_unity_csharp_holds_the_same_floats():
    L = _light()
    text = to_unity_csharp(L)
    assert "public static SphericalHarmonicsL2 Create()" in text and "sh[rgb, k] = c[rgb, k];" in text
    block = text[text.index("float[,] c =") : text.index("};")]
    rows = re.findall(r"\{([^{}]*)\}", block)
    vals = np.array([[float(v.strip().rstrip("f")) for v in row.split(",")] for row in rows])
    assert vals.shape == (3, 9)
    np.testing.assert_allclose(vals, np.array(to_unity(L)["sh"]).reshape(3, 9), rtol=1e-8, atol=1e-12)
    with pytest.raises(ValueError, match="identifier"):
        to_unity_csharp(L, "not a name")


# ---------------------------------------------------------------------------- orders, maps, files


def test_orders_pad_and_truncate():
    L2 = _light(2)
    assert dropped_bands(L2) == 0 and to_engine_order(L2)[4:].max() == 0
    n, _, irr2 = _prtkit(L2)
    # (an order-2 sun's irradiance dips below 0 on the far side, where the shader's max(..., 0) clamps it)
    got2 = [_filament_irradiance_sh(filament_coefficients(L2), d) for d in n]
    assert _rel(got2, np.maximum(irr2 / math.pi, 0.0)) < 1e-12
    L6 = _light(6)
    assert dropped_bands(L6) == 3
    np.testing.assert_array_equal(to_engine_order(L6), L6[:9])
    assert to_filament(L6) == to_filament(L6[:9]) and to_three(L6) == to_three(L6[:9])
    # What truncation costs in irradiance, for a sun (the worst case): bands 3+ of the order-6 light, where
    # A_3 = 0, A_4 = -pi/24, A_5 = 0 ... (and the sun's order-dependent D3DX normalisation) move it by < 10 %.
    _, _, irr6 = _prtkit(L6)
    full = np.array([_filament_irradiance_sh(filament_coefficients(L6), d) for d in n])
    change = _rel(full, np.maximum(irr6 / math.pi, 0.0))
    print(f"order 6 -> 3 irradiance change: rel {change:.2e}")
    assert change < 0.1
    for bad in (np.zeros((8, 3)), np.zeros((9, 2)), np.full((9, 3), np.nan)):
        with pytest.raises(ValueError, match="light"):
            to_three(bad)


def test_maps_are_orthogonal_band_blocks_where_the_engine_is_orthonormal():
    # The exact maps, not a hand-made table: Filament's radiance basis is orthonormal, so its map is a signed
    # permutation-rotation per band; the Unity frame flip is its own inverse.
    m = engine_map("filament_sh", "radiance")
    np.testing.assert_allclose(m @ m.T, np.eye(9), atol=1e-12)
    band = sh.bands(3)
    assert np.all(m[band[:, None] != band[None, :]] == 0)
    np.testing.assert_array_equal(FRAMES["unity"] @ FRAMES["unity"], np.eye(3))


def test_export_text_formats():
    L = _light()
    assert EXPORT_FORMATS == ("three", "filament", "filament-radiance", "unity")
    assert json.loads(export_text(L, "three"))["object"]["type"] == "LightProbe"
    assert export_text(L, "filament") == to_filament(L) and len(to_filament(L).splitlines()) == 9
    assert export_text(L, "filament-radiance") == to_filament(L, "radiance")
    assert json.loads(export_text(L, "unity", ".json"))["format"] == "unity-sphericalharmonicsl2"
    assert export_text(L, "unity", ".CS") == to_unity_csharp(L)
    np.testing.assert_allclose(np.array(to_unity(L)["sh"]).reshape(3, 9), unity_coefficients(L))
    with pytest.raises(ValueError, match="format"):
        export_text(L, "unreal")
    with pytest.raises(ValueError, match="form"):
        to_filament(L, "both")


@pytest.mark.parametrize("fmt", ["three", "filament", "filament-radiance", "unity"])
def test_cli_format_writes_the_export_of_the_same_light(tmp_path, fmt):
    # The CLI's --format output equals the library's export of the prtkit light the same arguments write.
    import json as _json

    from prtkit.cli import main
    from prtkit.lights import load_light
    from prtkit.runtimes.engines.exports import export_text

    args = ["light", "--sun", "0.3,0.8,-0.5", "--intensity", "2", "--sky", "0.2,0.3,0.5:0.05,0.04,0.03", "--order", "4"]
    assert main([*args, "-o", str(tmp_path / "ref.json"), "--quiet"]) == 0
    suffix = ".json" if fmt in ("three", "unity") else ".txt"
    out = tmp_path / f"out{suffix}"
    assert main([*args, "--format", fmt, "-o", str(out), "--quiet"]) == 0
    expect = export_text(load_light(tmp_path / "ref.json"), fmt, suffix)
    if suffix == ".json":
        assert _json.loads(out.read_text()) == _json.loads(expect)
    else:
        assert out.read_text() == expect
