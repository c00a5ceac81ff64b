"""The shader includes, phase 2 (docs/runtime.md): glossy M.L, LDPRT and engine SH bases in WGSL, GLSL and HLSL.

Every compute kernel runs on a CPU Vulkan driver (Mesa's lavapipe) through ``wgpu``: WGSL through naga, GLSL
and HLSL as SPIR-V from ``glslangValidator`` checked by ``spirv-val`` (no warning).  References are prtkit's
Python: ``relight_glossy_bake`` on real glossy bakes, ``relight_ldprt_bake`` / ``relight_ldprt`` on real
``fit_ldprt`` bakes (rest, rotated and skinned poses), the engine maps of ``prtkit.runtimes.engines``.
The vertex-shader forms are compiled and validated (WGSL: a render pipeline built).  Missing tools skip,
or fail under ``CI``.  "Relative" error is max |GPU - Python| / max |Python|; every check is < 1e-5.
"""

# ruff: noqa: F811 (the fixtures imported from the phase-1 test modules are parameters here)
from __future__ import annotations

import numpy as np
import pytest
from test_engine_c_ldprt import ENGINES, ldprt, light_for, python_engine, tube  # noqa: F401 (fixtures)
from test_engine_shaders import _need_vulkan, device, dispatch, rel, spirv  # noqa: F401 (fixture)

from meshes import icosphere
from prtkit import sh
from prtkit.geometry import frames_from_tangents
from prtkit.kinds.ldprt import pose_frames, relight_ldprt_bake
from prtkit.kinds.ldprt.skin_files import skinned_pose
from prtkit.kinds.sh import bake_mesh, material_of, relight_glossy_bake
from prtkit.relight.ldprt import relight_ldprt
from prtkit.runtimes.engine import source
from prtkit.runtimes.engines import engine_map
from prtkit.transfer import BakeOptions, GlossyMaterial

TOL = 1e-5
GROUP = 64
LANGS = ["wgsl", "glsl", "hlsl"]
KERNELS = {"glossy": ("prtGlossyKernel", "PRT_GLOSSY_KERNEL"), "ldprt": ("prtLdprtKernel", "PRT_LDPRT_KERNEL")}


def compiled(tmp_path, device, lang: str, kind: str, order: int, channels: int, lobes: int = 0):
    """(code, entry) of a kernel in ``lang``: WGSL text, or SPIR-V of the GLSL / HLSL include."""
    entry, define = KERNELS[kind]
    if lang == "wgsl":
        return source("prtkit.wgsl", order, channels, 0, lobes), entry
    _need_vulkan(device)
    if lang == "glsl":
        return spirv(tmp_path, source("prtkit.glsl", order, channels, 0, lobes), "comp", defines=[define]), "main"
    h = source("prtkit.hlsl", order, channels, 0, lobes)
    return spirv(tmp_path, h, "comp", hlsl_entry=entry, defines=["PRT_COMPUTE"]), entry


def run(device, code, entry: str, inputs: dict, n_vertices: int, uniform: np.ndarray | None = None) -> np.ndarray:
    """Dispatch a kernel: {binding: float32/uint32 array} storage inputs, binding 12 the glossy uniform."""
    import wgpu

    usage = wgpu.BufferUsage.STORAGE
    bufs = {
        b: device.create_buffer_with_data(data=np.ascontiguousarray(a).tobytes(), usage=usage)
        for b, a in inputs.items()
    }
    if uniform is not None:
        bufs[12] = device.create_buffer_with_data(
            data=uniform.astype(np.float32).tobytes(), usage=wgpu.BufferUsage.UNIFORM
        )
    out = device.create_buffer(size=12 * n_vertices, usage=usage | wgpu.BufferUsage.COPY_SRC)
    dispatch(device, code, entry, [{**bufs, 6: out}], -(-n_vertices // GROUP))
    return np.frombuffer(device.queue.read_buffer(out), np.float32).reshape(-1, 3).copy()


def flat(a) -> np.ndarray:
    return np.ascontiguousarray(a, np.float32).reshape(-1)


# -- glossy M.L


@pytest.fixture(scope="module", params=[(4, 3), (3, 1)], ids=["order4-ch3", "order3-ch1"])
def glossy(request):
    order, channels = request.param
    mat = GlossyMaterial(lobe="phong", exponent=12.0, diffuse=(0.4, 0.3, 0.2), specular=(0.5, 0.5, 0.6))
    return bake_mesh(icosphere(2), BakeOptions(mode="shadowed", order=order, rays=64, channels=channels), material=mat)


@pytest.mark.parametrize("lang", LANGS)
def test_glossy_kernel_matches_relight_glossy_bake(tmp_path, device, lang, glossy):
    mat = material_of(glossy)
    L = light_for(glossy.order)
    eye = np.array([0.5, 1.2, 3.0])
    want = relight_glossy_bake(glossy, L, eye)
    code, entry = compiled(tmp_path, device, lang, "glossy", glossy.order, glossy.channels)
    uniform = np.concatenate([eye, [mat.phong_exponent], mat.diffuse, [0.0], mat.specular, [0.0]])
    inputs = {0: flat(L), 1: flat(glossy.transfer), 7: flat(glossy.normals), 8: flat(glossy.positions)}
    got = run(device, code, entry, inputs, glossy.n_vertices, uniform)
    assert rel(got, want) < TOL


# -- LDPRT


def ldprt_inputs(b, normals, tangents) -> dict:
    L = light_for(b.order)
    return {0: flat(L), 7: flat(normals), 9: flat(tangents), 10: flat(b.axes), 11: flat(b.coeffs)}


def edge_tangents(b, positions):
    nb = b.neighbours
    return np.where((nb >= 0)[:, None], positions[np.maximum(nb, 0)] - positions, 0.0)


@pytest.mark.parametrize("lang", LANGS)
def test_ldprt_kernel_matches_python_rest_and_rotated(tmp_path, device, lang, ldprt):
    code, entry = compiled(tmp_path, device, lang, "ldprt", ldprt.order, ldprt.channels, ldprt.lobes)
    L = light_for(ldprt.order)
    for R in (np.eye(3), sh.euler_yxz(40, -25, 15)):
        p, n = ldprt.positions @ R.T, ldprt.normals @ R.T
        want = relight_ldprt_bake(ldprt, L, positions=p, normals=n)
        got = run(device, code, entry, ldprt_inputs(ldprt, n, edge_tangents(ldprt, p)), ldprt.n_vertices)
        assert rel(got, want) < TOL


@pytest.mark.parametrize("lang", LANGS)
def test_ldprt_kernel_matches_python_skinned(tmp_path, device, lang, ldprt, tube):
    """The normal and tangent skinned as prt_ldprt.vert does (skinned_pose), the lobes turned in the shader."""
    skin = tube[1]
    mats = skin.key_world(len(skin.times) // 2) @ np.linalg.inv(skin.rest_world())
    fr = pose_frames(ldprt)
    _, n, tg = skinned_pose(skin.joints, skin.weights, mats, ldprt.positions, fr[:, :, 1], fr[:, :, 0])
    want = relight_ldprt(frames_from_tangents(n, tg), ldprt.axes, ldprt.coeffs, light_for(ldprt.order))
    code, entry = compiled(tmp_path, device, lang, "ldprt", ldprt.order, ldprt.channels, ldprt.lobes)
    got = run(device, code, entry, ldprt_inputs(ldprt, n, tg), ldprt.n_vertices)
    assert rel(got, want) < TOL
    assert rel(got, relight_ldprt_bake(ldprt, light_for(ldprt.order))) > 1e-2  # the pose matters


# -- engine SH bases

MAPS = {
    "three": ("three_irradiance", "irradiance", "gltf"),
    "filament": ("polynomial", "exit", "gltf"),
    "filament-radiance": ("filament_sh", "radiance", "gltf"),
    "unity": ("polynomial", "exit", "unity"),
}

WGSL_ENGINE = """
@group(1) @binding(0) var<storage, read> testIn: array<f32>;
@compute @workgroup_size(64)
fn testEngine(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&testIn) / 27u) { return; }
    var c: array<vec3<f32>, 9>;
    for (var k = 0u; k < 9u; k++) {
        c[k] = vec3<f32>(testIn[27u * i + 3u * k], testIn[27u * i + 3u * k + 1u], testIn[27u * i + 3u * k + 2u]);
    }
    var e = prtToEngineSH(TEST_FORMAT, c);
    var back = prtFromEngineSH(TEST_FORMAT, c);
    for (var k = 0u; k < 9u; k++) {
        for (var ch = 0u; ch < 3u; ch++) {
            prtRadiance[54u * i + 3u * k + ch] = e[k][ch];
            prtRadiance[54u * i + 27u + 3u * k + ch] = back[k][ch];
        }
    }
}
"""

GLSL_ENGINE = """
layout(std430, set = 1, binding = 0) readonly buffer TestIn { float testIn[]; };
layout(local_size_x = 64) in;
void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(testIn.length()) / 27u) { return; }
    vec3 c[9], e[9], back[9];
    for (uint k = 0u; k < 9u; ++k) {
        uint t = 27u * i + 3u * k;
        c[k] = vec3(testIn[t], testIn[t + 1u], testIn[t + 2u]);
    }
    prtToEngineSH(TEST_FORMAT, c, e);
    prtFromEngineSH(TEST_FORMAT, c, back);
    for (uint k = 0u; k < 9u; ++k) {
        for (uint ch = 0u; ch < 3u; ++ch) {
            prtRadiance[54u * i + 3u * k + ch] = e[k][ch];
            prtRadiance[54u * i + 27u + 3u * k + ch] = back[k][ch];
        }
    }
}
"""

HLSL_ENGINE = """
StructuredBuffer<float> testIn : register(t0, space1);
[numthreads(64, 1, 1)]
void testEngine(uint3 gid : SV_DispatchThreadID) {
    uint count, stride;
    testIn.GetDimensions(count, stride);
    uint i = gid.x;
    if (i >= count / 27u) { return; }
    float3 c[9], e[9], back[9];
    for (uint k = 0u; k < 9u; ++k) {
        uint t = 27u * i + 3u * k;
        c[k] = float3(testIn[t], testIn[t + 1u], testIn[t + 2u]);
    }
    prtToEngineSH(TEST_FORMAT, c, e);
    prtFromEngineSH(TEST_FORMAT, c, back);
    for (uint k2 = 0u; k2 < 9u; ++k2) {
        for (uint ch = 0u; ch < 3u; ++ch) {
            prtRadiance[54u * i + 3u * k2 + ch] = e[k2][ch];
            prtRadiance[54u * i + 27u + 3u * k2 + ch] = back[k2][ch];
        }
    }
}
"""


def engine_code(tmp_path, device, lang: str, fmt: str):
    code = ENGINES[fmt]
    if lang == "wgsl":
        return source("prtkit.wgsl", 3, 3) + f"const TEST_FORMAT: u32 = {code}u;\n" + WGSL_ENGINE, "testEngine"
    _need_vulkan(device)
    if lang == "glsl":
        text = source("prtkit.glsl", 3, 3) + f"#define TEST_FORMAT {code}\n" + GLSL_ENGINE
        return spirv(tmp_path, text, "comp", defines=["PRT_COMPUTE"]), "main"
    text = source("prtkit.hlsl", 3, 3) + f"#define TEST_FORMAT {code}\n" + HLSL_ENGINE
    return spirv(tmp_path, text, "comp", hlsl_entry="testEngine", defines=["PRT_COMPUTE"]), "testEngine"


@pytest.mark.parametrize("fmt", list(ENGINES))
@pytest.mark.parametrize("lang", LANGS)
def test_engine_sh_in_shaders_matches_python(tmp_path, device, lang, fmt):
    import wgpu

    lights = np.random.default_rng(5).normal(size=(64, 9, 3))
    lights[:, 0] += 2.0
    code, entry = engine_code(tmp_path, device, lang, fmt)
    usage = wgpu.BufferUsage.STORAGE
    inp = device.create_buffer_with_data(data=flat(lights).tobytes(), usage=usage)
    out = device.create_buffer(size=4 * 54 * len(lights), usage=usage | wgpu.BufferUsage.COPY_SRC)
    dispatch(device, code, entry, [{6: out}, {0: inp}], 1)
    got = np.frombuffer(device.queue.read_buffer(out), np.float32).reshape(len(lights), 2, 9, 3)
    m = engine_map(*MAPS[fmt])
    to = np.stack([python_engine(fmt, c) for c in lights])  # (N, 9, 3), Unity's (N, 3, 9)
    if fmt == "unity":
        to = np.swapaxes(to, 1, 2)  # the shaders hold Unity's sh[rgb, k] as c[k][rgb]
    assert rel(got[:, 0], to) < TOL
    back = np.stack([np.linalg.solve(m, c) for c in lights])  # the input read as engine coefficients
    assert rel(got[:, 1], back) < TOL


# -- vertex-shader forms: compiled, validated (and a WGSL render pipeline built)

GLSL_VERTEX = """
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec4 aTangent;
layout(location = 0) out vec3 vRadiance;
void main() {
    vec3 e[9], c[9];
    for (int k = 0; k < 9; ++k) { c[k] = prtLightCoeff(uint(k)); }
    prtToEngineSH(PRT_ENGINE_UNITY, c, e);
    prtFromEngineSH(PRT_ENGINE_THREE, e, c);
    vec3 view = prtGlossyEye.xyz - aPosition;
    uint v = uint(gl_VertexIndex);
    vRadiance = prtGlossy(v, aNormal, view) + prtLdprt(v, prtLdprtFrame(aNormal, aTangent.xyz)) + c[0];
    gl_Position = vec4(aPosition, 1.0);
}
"""

HLSL_VERTEX = """
struct VsOut { float4 pos : SV_Position; float3 radiance : COLOR0; };
VsOut vsMain(float3 position : POSITION, float3 normal : NORMAL, float4 tangent : TANGENT, uint v : SV_VertexID) {
    float3 e[9], c[9];
    for (int k = 0; k < 9; ++k) { c[k] = prtLightCoeff((uint)k); }
    prtToEngineSH(PRT_ENGINE_UNITY, c, e);
    prtFromEngineSH(PRT_ENGINE_THREE, e, c);
    VsOut o;
    o.pos = float4(position, 1.0);
    float3 g = prtGlossy(v, normal, prtGlossyEye.xyz - position);
    o.radiance = g + prtLdprt(v, prtLdprtFrame(normal, tangent.xyz)) + c[0];
    return o;
}
"""

WGSL_VERTEX = """
struct VsOut { @builtin(position) pos: vec4<f32>, @location(0) radiance: vec3<f32> };
@vertex
fn vsMain(@builtin(vertex_index) v: u32, @location(0) position: vec3<f32>, @location(1) normal: vec3<f32>,
          @location(2) tangent: vec4<f32>) -> VsOut {
    var c: array<vec3<f32>, 9>;
    for (var k = 0u; k < 9u; k++) { c[k] = prtLightCoeff(k); }
    var back = prtFromEngineSH(PRT_ENGINE_THREE, prtToEngineSH(PRT_ENGINE_UNITY, c));
    let b = prtGlossy(v, normal, prtGlossyParams.eye.xyz - position) + prtLdprt(v, prtLdprtFrame(normal, tangent.xyz));
    return VsOut(vec4<f32>(position, 1.0), b + back[0]);
}
@fragment
fn fsMain(i: VsOut) -> @location(0) vec4<f32> { return vec4<f32>(i.radiance, 1.0); }
"""


@pytest.mark.parametrize("order,channels,lobes", [(3, 3, 2), (4, 1, 4), (8, 3, 1)])
def test_vertex_forms_compile_to_valid_spirv(tmp_path, order, channels, lobes):
    spirv(tmp_path, source("prtkit.glsl", order, channels, 0, lobes) + GLSL_VERTEX, "vert")
    spirv(tmp_path, source("prtkit.hlsl", order, channels, 0, lobes) + HLSL_VERTEX, "vert", hlsl_entry="vsMain")


def test_wgsl_vertex_form_builds_a_render_pipeline(device):
    import wgpu

    module = device.create_shader_module(code=source("prtkit.wgsl", 4, 3, 0, 2) + WGSL_VERTEX)
    attrs = [
        {"format": wgpu.VertexFormat.float32x3, "offset": 0, "shader_location": 0},
        {"format": wgpu.VertexFormat.float32x3, "offset": 12, "shader_location": 1},
        {"format": wgpu.VertexFormat.float32x4, "offset": 24, "shader_location": 2},
    ]
    pipeline = device.create_render_pipeline(
        layout="auto",
        vertex={"module": module, "entry_point": "vsMain", "buffers": [{"array_stride": 40, "attributes": attrs}]},
        fragment={"module": module, "entry_point": "fsMain", "targets": [{"format": wgpu.TextureFormat.rgba32float}]},
        primitive={"topology": wgpu.PrimitiveTopology.point_list},
    )
    assert pipeline is not None


def test_the_includes_refuse_an_ldprt_kernel_without_lobes(tmp_path):
    import subprocess

    from test_engine_shaders import tool

    glslang = tool("glslangValidator", "glslang-tools")
    src = tmp_path / "s.comp"
    src.write_text(source("prtkit.glsl", 3, 3))
    r = subprocess.run([glslang, "-V", "-S", "comp", "-DPRT_LDPRT_KERNEL", str(src)], capture_output=True, text=True)
    assert r.returncode != 0 and "PRT_LDPRT_KERNEL needs PRT_LOBES" in r.stdout + r.stderr
