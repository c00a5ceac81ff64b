"""One copy of the GLSL arithmetic (issue 25): `prtkit render` and the web viewer include the engine's prtkit.glsl.

* No GLSL function is defined both in ``prtkit/runtimes/glsl`` (the renderer's and viewer's shaders and
  their texture/uniform accessors) and in ``prtkit/runtimes/engine/prtkit.glsl`` (the engine runtime,
  which holds SH evaluation, T.L, CPCA, glossy, LDPRT and the engine SH conversions), nor twice in
  ``runtimes/glsl``: the definitions are found by a regular expression written here, itself checked
  on a sample.
* Every shader the renderer (``runtimes/gl``) and the viewer (``viewer/src``) build compiles, after
  include resolution, with ``glslangValidator`` as GLSL 3.30 core and as GLSL ES 3.00 with no warning;
  the engine include compiles as GLSL 4.50 (Vulkan SPIR-V, validated by ``spirv-val``) with its storage
  buffers, and its shared functions alone compile in all three profiles.
* The viewer's table of shader files (viewer/src/core/shaders.ts) holds exactly the files an include
  can name, each imported from its own path.

A missing tool skips with the reason, except under ``CI``, where it fails (as test_engine_shaders.py).
"""

from __future__ import annotations

import re
import subprocess
from importlib import resources
from pathlib import Path

import pytest
from engine_build import spirv, tool

from prtkit.runtimes.engine import source
from prtkit.runtimes.gl.shaders import resolve_includes, shader_source

ROOT = Path(__file__).resolve().parents[2]
GLSL_DIR = Path(str(resources.files("prtkit.runtimes.glsl")))
ENGINE_GLSL = Path(str(resources.files("prtkit.runtimes.engine") / "prtkit.glsl"))
SUFFIXES = (".glsl", ".vert", ".frag")

_TYPE = r"(?:void|float|int|uint|bool|[biu]?vec[234]|mat[234](?:x[234])?)"
_DEFINITION = re.compile(rf"^[ \t]*(?:(?:highp|mediump|lowp)\s+)?{_TYPE}\s+(\w+)\s*\([^()]*\)\s*\{{", re.M)


def definitions(text: str) -> list[str]:
    """Names of the functions ``text`` defines (a body follows), comments stripped; prototypes do not count."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    return _DEFINITION.findall(text)


def test_the_definition_finder_sees_glsl_functions():
    sample = """
// vec3 inComment(float x) { return vec3(x); }
vec3 prototype(int a);
#define MACRO(a) (a + 1)
void prtEvalSH(vec3 d, out float y[PRT_N2]) {
}
vec3 prtGlossyShade(vec3 lin[PRT_N2], vec3 normal,
                    vec3 specular) {
    float y = prtHelper(1.0);
}
    highp vec4 prtTexel(highp sampler2D tex, int width, int t)
{
    return texelFetch(tex, ivec2(t % width, t / width), 0);
}
mat3 prtLdprtFrame(vec3 normal, vec3 tangent) { return mat3(1.0); }
"""
    assert definitions(sample) == ["prtEvalSH", "prtGlossyShade", "prtTexel", "prtLdprtFrame"]


def _renderer_files() -> dict[str, str]:
    return {f.name: f.read_text() for f in sorted(GLSL_DIR.iterdir()) if f.suffix in SUFFIXES}


def test_no_function_is_defined_in_both_places():
    # the arithmetic the issue names lives in the engine's main file
    main_file = definitions(ENGINE_GLSL.read_text())
    for name in ("prtEvalSH", "prtTransferDot", "prtCpcaDecode", "prtGlossyShade", "prtLdprtFrame", "prtLdprtLobe"):
        assert name in main_file, name
    # the renderer repeats none of the engine runtime's GLSL, its kind files (prtkit_*.glsl) included
    engine = {name for f in ENGINE_GLSL.parent.glob("*.glsl") for name in definitions(f.read_text())}
    seen: dict[str, str] = {}
    for fname, text in _renderer_files().items():
        for name in definitions(text):
            if name == "main":  # each shader's entry point; the engine's are its compute kernels
                continue
            assert name not in engine, f"{name} is defined in runtimes/glsl/{fname} and in runtimes/engine"
            assert name not in seen, f"{name} is defined in runtimes/glsl/{fname} and {seen[name]}"
            seen[name] = fname


def test_the_prt_shaders_call_the_engine_arithmetic():
    uses = {
        "prt_diffuse.vert": ["prtTransferDot"],
        "prt_texture.frag": ["prtTransferDot"],
        "prt_cpca.vert": ["prtCpcaDecode"],
        "prt_glossy.vert": ["prtTransferDot", "prtGlossyShade"],
        "prt_ldprt.vert": ["prtLdprtFrame", "prtLdprtLobe"],
    }
    files = _renderer_files()
    for fname, names in uses.items():
        resolved = resolve_includes(fname)
        assert resolved.count("// begin prtkit.glsl") == 1, fname
        for name in names:
            assert re.search(rf"\b{name}\(", files[fname]), (fname, name)


# -- compiling every shader


def _quads(n: int) -> int:
    return -(-n // 4)


def _cases() -> list[tuple[str, dict]]:
    """(file, defines) of every program the renderer's meshes and the viewer's materials build (same defines)."""
    cases: list[tuple[str, dict]] = [(f, {}) for f in ("background.vert", "background.frag", "vertex_color.vert")]
    cases += [("prt.frag", {}), ("prt_texture.vert", {})]
    for channels in (1, 3):
        for order in (1, 3, 10):
            d = {"PRT_CHANNELS": channels, "PRT_QUADS": _quads(order * order)}
            cases += [("prt_diffuse.vert", d), ("prt_texture.frag", d)]
        for order in (1, 2, 5, 8):
            glossy = {"PRT_CHANNELS": channels, "PRT_QUADS": _quads(order * order), "PRT_ORDER": order}
            cases.append(("prt_glossy.vert", glossy))
        for order, lobes, joints in ((1, 1, 1), (4, 2, 3), (8, 4, 1)):
            ldprt = {"PRT_ORDER": order, "PRT_QUADS": _quads(order * order), "PRT_CHANNELS": channels}
            ldprt |= {"LDPRT_LOBES": lobes, "LDPRT_CHUNKS": _quads(order), "LDPRT_JOINTS": joints}
            cases.append(("prt_ldprt.vert", ldprt))
    for m in (0, 1, 4, 11):
        cases.append(("prt_cpca.vert", {"PRT_PCA": m, "PRT_VQUADS": _quads(m + 1)}))
    return cases


def _validate(tmp_path: Path, text: str, stage: str) -> str:
    """glslangValidator's verdict on ``text`` (GLSL with its #version line): '' when it compiles cleanly."""
    glslang = tool("glslangValidator", "glslang-tools")
    src = tmp_path / f"shader.{stage}"
    src.write_text(text)
    r = subprocess.run([glslang, str(src)], capture_output=True, text=True)
    log = (r.stdout + r.stderr).replace(str(src), "").strip()
    if r.returncode != 0 and not log:
        log = f"exit status {r.returncode}"
    return log if r.returncode != 0 or "warning" in log.lower() or "error" in log.lower() else ""


@pytest.mark.parametrize("target", ["gl330", "es300"])
def test_every_renderer_and_viewer_shader_compiles(tmp_path, target):
    failures = []
    for fname, defines in _cases():
        log = _validate(tmp_path, shader_source(fname, target, defines), fname.rsplit(".", 1)[1])
        if log:
            failures.append(f"{fname} {defines}: {log}")
    assert not failures, "\n".join(failures)


def test_a_broken_shader_fails_the_same_check(tmp_path):
    text = shader_source("prt_diffuse.vert", "es300", {"PRT_CHANNELS": 3, "PRT_QUADS": 3})
    assert "prtTransferDot(t, uLight)" in text
    assert _validate(tmp_path, text.replace("prtTransferDot(t, uLight)", "prtTransferDot(t)"), "vert")
    # a storage buffer is refused below GLSL 4.30: the shared functions must do without
    assert _validate(tmp_path, "#version 330 core\nbuffer B { float b[]; };\nvoid main() {}\n", "vert")


SHARED_MAIN = """
layout(location = 0) out vec4 prtOut;
void main() {
    vec3 d = normalize(gl_FragCoord.xyz + vec3(1.0, 2.0, 3.0));
    float y[PRT_N2], f[PRT_ORDER], lobe[PRT_ORDER], z[PRT_CHANNELS * PRT_ORDER];
    vec3 light[PRT_N2], c[9], e[9];
    vec4 t[PRT_CHANNELS * PRT_QUADS], packed[3 * PRT_QUADS];
    prtEvalSH(d, y);
    for (int k = 0; k < PRT_N2; ++k) {
        light[k] = vec3(y[k]);
    }
    for (int j = 0; j < PRT_CHANNELS * PRT_QUADS; ++j) {
        t[j] = vec4(y[0], d);
    }
    for (int j = 0; j < 3 * PRT_QUADS; ++j) {
        packed[j] = vec4(d, y[0]);
    }
    for (int i = 0; i < PRT_CHANNELS * PRT_ORDER; ++i) {
        z[i] = float(i);
    }
    for (int k = 0; k < 9; ++k) {
        c[k] = d * float(k);
    }
    float w[PRT_PCA_SLOTS];
    vec3 basis[PRT_PCA_SLOTS];
    for (int j = 0; j < PRT_PCA_SLOTS; ++j) {
        w[j] = d.x;
        basis[j] = d;
    }
    prtDiffuseFactors(f);
    prtPhongLobe(30.0, lobe);
    prtToEngineSH(PRT_ENGINE_FILAMENT, c, e);
    prtFromEngineSH(PRT_ENGINE_UNITY, e, c);
    mat3 frame = prtLdprtFrame(d, vec3(1.0, 0.0, 0.0));
    vec3 b = prtTransferDot(t, packed) + prtCpcaDecode(d, w, basis) + c[0]
           + prtGlossyShade(light, d, vec3(0.0, 1.0, 0.0), f, lobe, vec3(0.5), vec3(0.5))
           + prtLdprtLobe(frame * d, z, light);
    prtOut = vec4(b, 1.0);
}
"""


@pytest.mark.parametrize("order,channels,pca", [(1, 1, 0), (3, 3, 4), (8, 1, 2)])
def test_the_shared_functions_compile_in_all_three_profiles(tmp_path, order, channels, pca):
    defines = f"#define PRT_ORDER {order}\n#define PRT_CHANNELS {channels}\n#define PRT_PCA {pca}\n"
    text = defines + ENGINE_GLSL.read_text() + SHARED_MAIN
    for head in ("#version 330 core\n", "#version 300 es\nprecision highp float;\nprecision highp int;\n"):
        assert _validate(tmp_path, head + text, "frag") == "", head
    # GLSL 4.50 without the buffer layer, and with it (Vulkan SPIR-V, spirv-val)
    spirv(tmp_path, "#version 450\n#define PRT_NO_BUFFERS 1\n" + text, "frag")
    spirv(tmp_path, "#version 450\n" + text, "frag")


@pytest.mark.parametrize("kernel", ["PRT_DENSE_KERNEL", "PRT_CPCA_KERNEL", "PRT_GLOSSY_KERNEL", "PRT_LDPRT_KERNEL"])
def test_the_engine_kernels_compile_as_glsl_450(tmp_path, kernel):
    spirv(tmp_path, source("prtkit.glsl", 4, 3, 3, 2), "comp", defines=[kernel])


def test_the_viewer_loads_exactly_the_includable_files():
    text = (ROOT / "viewer" / "src" / "core" / "shaders.ts").read_text()
    imports = dict(re.findall(r'^import (\w+) from "@prtkit-shaders/([^"?]+)\?raw";', text, re.M))
    table = dict(re.findall(r'^  "([^"]+)": (\w+),$', text, re.M))
    want = set(_renderer_files()) | {"prtkit.glsl"}
    assert set(table) == want
    for name, var in table.items():
        target = (GLSL_DIR / imports[var]).resolve()
        assert target == ((GLSL_DIR / name) if name != "prtkit.glsl" else ENGINE_GLSL).resolve(), name
