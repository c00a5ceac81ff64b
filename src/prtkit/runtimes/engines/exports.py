"""SH light exports for engines: three.js ``LightProbe`` JSON, Filament ``sh.txt``, Unity ``SphericalHarmonicsL2``.

Every function takes a prtkit light (radiance coefficients (order**2, 3),
docs/conventions.md) and returns plain Python data or text; the formulas,
frames and file layouts are in docs/engine-exports.md.  The coefficient maps
come from :func:`prtkit.lights.engine_bases.engine_map` (each engine's basis
as its source writes it, fitted exactly at a quadrature set).

Orders: the engines hold order 3 (bands 0-2, 9 coefficients per colour).
A light of order 1 or 2 is zero-padded (exact: its higher bands are zero);
a light of order > 3 is truncated to bands 0-2.  Truncation drops the
radiance detail of bands >= 3; the irradiance loses only what the clamped
cosine keeps of them (A_3 = 0, A_4 = -pi/24, A_5 = 0, ...): for a sun, the
worst case, under 10 % of the peak (7.6 % in tests/runtimes/test_light_exports.py),
for smooth environment maps far less.  :func:`dropped_bands` says how many
bands an export drops.

* three.js: radiance coefficients in ``SphericalHarmonics3``'s basis and
  glTF's frame; ``getIrradianceAt`` gives prtkit's irradiance E (not E/pi:
  the shaders multiply it by ``BRDF_Lambert`` = albedo / pi).
* Filament: ``form="irradiance"`` (default) is what ``cmgen --deploy`` /
  ``--sh-shader`` writes and ``IndirectLight::Builder::irradiance(3, sh)``
  takes: E/pi pre-scaled so the shader's polynomial sum is E/pi;
  ``form="radiance"`` is ``cmgen --sh=3 --sh-output=sh.txt``: radiance in
  Filament's orthonormal SH (Condon-Shortley phase, z polar axis), what
  ``IndirectLight::Builder::radiance(3, sh)`` takes.
* Unity: the 27 floats of ``SphericalHarmonicsL2`` (``sh[rgb, k]``) whose
  ``ShadeSH9`` sum is E/pi, in Unity's left-handed frame (glTF with X
  negated).
"""

from __future__ import annotations

import json
import math
import uuid
from typing import Any

import numpy as np

from ...sh import order_of
from .engine_bases import ENGINE_ORDER, engine_map
from .params import EXPORT_FORMATS

#: The lines of cmgen's sh.txt are named L{l}{m} with these suffixes per form.
_FILAMENT_FORMS = {"irradiance": ", irradiance, pre-scaled base", "radiance": ""}


def _check(light) -> tuple[np.ndarray, int]:
    c = np.asarray(light, dtype=float)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"light: expected shape (order**2, 3), got {c.shape}")
    try:
        order = order_of(c.shape[0])
    except ValueError:
        raise ValueError(f"light: {c.shape[0]} rows is not order**2 for any order") from None
    if not np.all(np.isfinite(c)):
        raise ValueError("light: contains NaN or Inf")
    return c, order


def dropped_bands(light) -> int:
    """How many SH bands of ``light`` an export drops (0 for orders 1..3, order - 3 above).

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.runtimes.engines.exports import dropped_bands
    >>> dropped_bands(np.zeros((4, 3))), dropped_bands(np.zeros((25, 3)))
    (0, 2)
    """
    return max(0, _check(light)[1] - ENGINE_ORDER)


def to_engine_order(light) -> np.ndarray:
    """``light`` (order**2, 3) as order 3 (9, 3): zero-padded from order 1-2, truncated from order > 3.

    Examples
    --------
    >>> import numpy as np
    >>> from prtkit.runtimes.engines.exports import to_engine_order
    >>> to_engine_order(np.ones((4, 3)))[:, 0].tolist()  # order 2: zero-padded
    [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    >>> to_engine_order(np.ones((16, 3))).shape  # order 4: truncated
    (9, 3)
    >>> to_engine_order(np.ones((5, 3)))
    Traceback (most recent call last):
    ...
    ValueError: light: 5 rows is not order**2 for any order
    """
    c, order = _check(light)
    out = np.zeros((ENGINE_ORDER**2, 3))
    n = min(order, ENGINE_ORDER) ** 2
    out[:n] = c[:n]
    return out


def _mapped(light, basis: str, kernel: str, frame: str = "gltf") -> np.ndarray:
    return engine_map(basis, kernel, frame) @ to_engine_order(light)


def _clean(values) -> list[float]:
    # float() for JSON; + 0.0 turns -0.0 into 0.0.
    return [float(v) + 0.0 for v in np.asarray(values, dtype=float).ravel()]


# ---------------------------------------------------------------------------- three.js


def three_coefficients(light) -> np.ndarray:
    """The (9, 3) ``SphericalHarmonics3.coefficients`` of ``light`` (radiance, three.js basis, glTF frame).

    Fitted so that three's ``getIrradianceAt(n)`` (and the shader chunk
    ``shGetIrradianceAt``, which has the same constants) is prtkit's
    irradiance E(n) = sum A_l c_lm Y_lm(n) exactly; ``getAt(n)`` is the
    radiance to three's six-digit constants (about 1e-6 relative).

    Examples
    --------
    three's ``getIrradianceAt`` multiplies coefficient 0 by 0.886227 = sqrt(pi) / 2: for a constant
    light of radiance 1 that must give E = pi, so the coefficient is 2 sqrt(pi), as prtkit's.

    >>> import numpy as np
    >>> from prtkit.lights import constant
    >>> from prtkit.runtimes.engines.exports import three_coefficients
    >>> c = three_coefficients(constant(1.0, order=3))
    >>> bool(np.isclose(c[0, 0] * 0.886227, np.pi, rtol=1e-6)), bool(np.allclose(c[1:], 0))
    (True, True)
    """
    return _mapped(light, "three_irradiance", "irradiance")


def to_three(light, *, name: str = "prtkit light", intensity: float = 1.0) -> dict[str, Any]:
    """The JSON object of three.js ``LightProbe.toJSON()`` (r187) holding ``light``.

    ``new THREE.ObjectLoader().parse(obj)`` gives a ``LightProbe`` whose
    ``sh.getIrradianceAt(n)`` is prtkit's irradiance E(n) and ``sh.getAt(n)``
    its radiance, for three.js world directions n (glTF's frame, which
    GLTFLoader keeps).  ``object.sh`` is ``SphericalHarmonics3.toArray()``:
    27 numbers, coefficient k's (r, g, b) at 3k .. 3k+2.  The uuid is derived
    from the numbers, so the same light gives the same bytes.

    Examples
    --------
    The same light gives the same uuid (and bytes).

    >>> from prtkit.lights import constant
    >>> from prtkit.runtimes.engines.exports import to_three
    >>> obj = to_three(constant(1.0, order=3))["object"]
    >>> obj["type"], len(obj["sh"]), obj["uuid"] == to_three(constant(1.0, order=3))["object"]["uuid"]
    ('LightProbe', 27, True)
    """
    if not (isinstance(intensity, (int, float)) and math.isfinite(intensity)):
        raise ValueError(f"intensity: must be a finite number, got {intensity!r}")
    sh_array = _clean(three_coefficients(light))
    ident = uuid.uuid5(uuid.NAMESPACE_URL, "prtkit-light:three:" + json.dumps(sh_array))
    return {
        "metadata": {"version": 4.7, "type": "Object", "generator": "Object3D.toJSON"},
        "object": {
            "uuid": str(ident),
            "type": "LightProbe",
            "name": str(name),
            "castShadow": False,
            "receiveShadow": False,
            "visible": True,
            "frustumCulled": True,
            "renderOrder": 0,
            "static": False,
            "matrixAutoUpdate": True,
            "layers": 1,
            "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
            "up": [0, 1, 0],
            "color": 16777215,
            "intensity": float(intensity),
            "sh": sh_array,
        },
    }


# ---------------------------------------------------------------------------- Filament


def filament_coefficients(light, form: str = "irradiance") -> np.ndarray:
    """The (9, 3) Filament coefficients of ``light``: ``form`` ``irradiance`` (pre-scaled) or ``radiance``.

    ``irradiance``: the ``iblSH`` uniforms, so that the shader's
    ``Irradiance_SphericalHarmonics(n)`` = sh[0] + sh[1] y + sh[2] z + sh[3] x
    + sh[4] yx + sh[5] yz + sh[6] (3z^2 - 1) + sh[7] zx + sh[8] (x^2 - y^2)
    is E(n)/pi (the Lambert 1/pi included, as ``preprocessSHForShader``
    does).  ``radiance``: coefficients of Filament's orthonormal SH (with the
    Condon-Shortley phase: L1-1 ~ -y, L11 ~ -x, L2-1 ~ -yz, L21 ~ -zx).
    Filament's world frame is glTF's (right-handed, +Y up; gltfio keeps it).

    Examples
    --------
    A white diffuse surface under a constant light of radiance 1 has exit radiance E / pi = 1: sh[0] = 1.
    A light from glTF +X puts a positive x term (sh[3]) in Filament's frame, which is glTF's.

    >>> import numpy as np
    >>> from prtkit.lights import constant, directional
    >>> from prtkit.runtimes.engines.exports import filament_coefficients
    >>> np.round(filament_coefficients(constant(1.0, order=3))[:, 0], 10).tolist()
    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    >>> bool(filament_coefficients(directional([1, 0, 0], order=3))[3, 0] > 0)
    True
    """
    if form == "irradiance":
        return _mapped(light, "polynomial", "exit")
    if form == "radiance":
        return _mapped(light, "filament_sh", "radiance")
    raise ValueError(f"form: expected 'irradiance' or 'radiance', got {form!r}")


def to_filament(light, form: str = "irradiance") -> str:
    """cmgen's ``sh.txt`` for ``light``: 9 lines ``(r, g, b); // L{l}{m}[, irradiance, pre-scaled base]``.

    The numbers are printed like cmgen's ``outputSh`` (``std::fixed``,
    15 decimals, width 18).  The default ``form="irradiance"`` is the file
    Filament's sample loader (``IBL::loadFromDirectory``) reads with
    ``sscanf("(%f,%f,%f)")`` and passes to ``IndirectLight::Builder::irradiance(3, sh)``;
    ``form="radiance"`` is cmgen's radiance output, for
    ``IndirectLight::Builder::radiance(3, sh)``.  Filament multiplies either
    by ``IndirectLight::Builder::intensity`` (30000 by default).

    Examples
    --------
    >>> from prtkit.lights import constant
    >>> from prtkit.runtimes.engines.exports import to_filament
    >>> lines = to_filament(constant(1.0, order=3)).splitlines()
    >>> len(lines), lines[0]
    (9, '( 1.000000000000000,  1.000000000000000,  1.000000000000000); // L00, irradiance, pre-scaled base')
    """
    c = filament_coefficients(light, form)
    suffix = _FILAMENT_FORMS[form]
    lines = []
    for l in range(ENGINE_ORDER):
        for m in range(-l, l + 1):
            r, g, b = (float(v) + 0.0 for v in c[l * (l + 1) + m])
            lines.append(f"({r:18.15f}, {g:18.15f}, {b:18.15f}); // L{l}{m}{suffix}\n")
    return "".join(lines)


# ---------------------------------------------------------------------------- Unity

UNITY_FRAME = "Unity world, left-handed, +Y up: (x, y, z)_unity = (-x, y, z)_gltf (as glTFast and UnityGLTF import)"
UNITY_CONVENTION = (
    "UnityEngine.Rendering.SphericalHarmonicsL2, sh[rgb, k] = sh[rgb*9 + k]: "
    "ShadeSH9(n) = sh0 + sh1 y + sh2 z + sh3 x + sh4 xy + sh5 yz + sh6 (3z^2-1) + sh7 xz + sh8 (x^2-y^2) "
    "= irradiance/pi (the exit radiance of a white diffuse surface)"
)


def unity_coefficients(light) -> np.ndarray:
    """The (3, 9) ``SphericalHarmonicsL2`` values ``sh[rgb, k]`` of ``light``, in Unity's frame.

    Unity keeps its probes pre-convolved and pre-scaled (its
    ``kNormalizationConstants`` = Y_k's factor x A_l / pi, Condon-Shortley
    signs included): ``GetShaderConstantsFromNormalizedSH`` only reorders
    them into ``unity_SHA*``, ``unity_SHB*``, ``unity_SHC``, and ``ShadeSH9``
    sums sh0 + sh1 y + sh2 z + sh3 x + sh4 xy + sh5 yz + sh6 (3z^2 - 1)
    + sh7 xz + sh8 (x^2 - y^2) = E/pi at a Unity world normal (x, y, z).
    Unity's frame is glTF's with X negated (:data:`UNITY_FRAME`).

    Examples
    --------
    Unity's frame negates X: a light from glTF +X has a negative x term (sh3); ShadeSH9 of a
    constant light of radiance 1 is E / pi = 1.

    >>> import numpy as np
    >>> from prtkit.lights import constant, directional
    >>> from prtkit.runtimes.engines.exports import unity_coefficients
    >>> u = unity_coefficients(constant(1.0, order=3))
    >>> u.shape, np.round(u[:, 0], 10).tolist()
    ((3, 9), [1.0, 1.0, 1.0])
    >>> bool(unity_coefficients(directional([1, 0, 0], order=3))[0, 3] < 0)
    True
    """
    return _mapped(light, "polynomial", "exit", "unity").T


def to_unity(light) -> dict[str, Any]:
    """``light`` as Unity JSON: ``sh`` is the 27 floats of ``SphericalHarmonicsL2``, ``sh[rgb * 9 + k]``.

    A flat float array, so ``JsonUtility.FromJson`` reads it into a
    ``float[] sh`` field (docs/engine-exports.md has the loader).

    Examples
    --------
    >>> from prtkit.lights import constant
    >>> from prtkit.runtimes.engines.exports import to_unity
    >>> d = to_unity(constant([1.0, 0.5, 0.0], order=3))
    >>> d["format"], len(d["sh"]), d["sh"][0], d["sh"][9], d["sh"][18]  # sh[rgb * 9 + k]
    ('unity-sphericalharmonicsl2', 27, 1.0, 0.5, 0.0)
    """
    return {
        "format": "unity-sphericalharmonicsl2",
        "convention": UNITY_CONVENTION,
        "frame": UNITY_FRAME,
        "sh": _clean(unity_coefficients(light)),
    }


def _cs_float(v: float) -> str:
    # 9 significant digits round-trip a float32; C# accepts 1e-05f and 3f.
    return f"{float(v) + 0.0:.9g}f"


def to_unity_csharp(light, class_name: str = "PrtkitLight") -> str:
    """A C# file whose ``<class_name>.Create()`` returns ``light`` as a ``SphericalHarmonicsL2``.

    Examples
    --------
    >>> from prtkit.lights import constant
    >>> from prtkit.runtimes.engines.exports import to_unity_csharp
    >>> cs = to_unity_csharp(constant(1.0, order=3), "Sky")
    >>> "public static class Sky" in cs, "{ 1f, 0f, 0f, 0f, 0f, 0f, 0f, 0f, 0f }" in cs
    (True, True)
    >>> to_unity_csharp(constant(1.0), "my-light")
    Traceback (most recent call last):
    ...
    ValueError: class_name: not a C# identifier: 'my-light'
    """
    if not class_name.isidentifier() or not class_name.isascii():
        raise ValueError(f"class_name: not a C# identifier: {class_name!r}")
    c = unity_coefficients(light)
    rows = ",\n".join("            { " + ", ".join(_cs_float(v) for v in row) + " }" for row in c)
    return (
        "// Generated by prtkit (docs/engine-exports.md): an SH light as UnityEngine.Rendering.SphericalHarmonicsL2.\n"
        f"// {UNITY_CONVENTION}.\n"
        f"// Frame: {UNITY_FRAME}.\n"
        "// Use: RenderSettings.ambientProbe = " + class_name + ".Create();  or, per renderer,\n"
        "// renderer.lightProbeUsage = LightProbeUsage.CustomProvided and\n"
        "// MaterialPropertyBlock.CopySHCoefficientArraysFrom(new[] { " + class_name + ".Create() }).\n"
        "using UnityEngine.Rendering;\n"
        "\n"
        f"public static class {class_name}\n"
        "{\n"
        "    public static SphericalHarmonicsL2 Create()\n"
        "    {\n"
        "        float[,] c =\n"
        "        {\n"
        f"{rows}\n"
        "        };\n"
        "        var sh = new SphericalHarmonicsL2();\n"
        "        for (int rgb = 0; rgb < 3; rgb++)\n"
        "            for (int k = 0; k < 9; k++)\n"
        "                sh[rgb, k] = c[rgb, k];\n"
        "        return sh;\n"
        "    }\n"
        "}\n"
    )


# ---------------------------------------------------------------------------- files


def export_text(light, fmt: str, suffix: str = "") -> str:
    """The file text of ``prtkit light --format FMT`` (one of :data:`EXPORT_FORMATS`).

    ``three``: the LightProbe JSON; ``filament``: sh.txt, pre-scaled
    irradiance; ``filament-radiance``: sh.txt, radiance; ``unity``: the JSON
    of :func:`to_unity`, or the C# file of :func:`to_unity_csharp` when
    ``suffix`` (the output's, e.g. ``Path(out).suffix``) is ``.cs``.

    Examples
    --------
    >>> import json
    >>> from prtkit.lights import constant
    >>> from prtkit.runtimes.engines.exports import export_text
    >>> L = constant(1.0, order=3)
    >>> json.loads(export_text(L, "three"))["object"]["type"], export_text(L, "unity", ".cs").startswith("// Generated")
    ('LightProbe', True)
    """
    if fmt == "three":
        return json.dumps(to_three(light), indent=2) + "\n"
    if fmt == "filament":
        return to_filament(light, "irradiance")
    if fmt == "filament-radiance":
        return to_filament(light, "radiance")
    if fmt == "unity":
        if suffix.lower() == ".cs":
            return to_unity_csharp(light)
        return json.dumps(to_unity(light), indent=2) + "\n"
    raise ValueError(f"format: expected one of {EXPORT_FORMATS}, got {fmt!r}")


__all__ = [
    "EXPORT_FORMATS",
    "UNITY_FRAME",
    "UNITY_CONVENTION",
    "dropped_bands",
    "to_engine_order",
    "three_coefficients",
    "to_three",
    "filament_coefficients",
    "to_filament",
    "unity_coefficients",
    "to_unity",
    "to_unity_csharp",
    "export_text",
]
