"""The vertex-shader forms of the engine runtime's further kinds (docs/runtime.md): texture, wavelet, probe grid and
CPCA glossy functions called from a vertex shader.

GLSL and HLSL vertex shaders that call them compile with glslangValidator and pass spirv-val with no warning; the
WGSL ones pass naga and make a render pipeline on a CPU adapter.  Their arithmetic is executed by the compute
kernels and fragment forms of test_engine_texture.py, test_engine_wavelet.py, test_engine_probes.py and
test_engine_cpca_glossy.py, which call the same functions; here only that the vertex stage accepts them.
"""

from __future__ import annotations

import pytest
from engine_build import cpu_device, spirv

from prtkit.runtimes.engine import source

# name: (the call in GLSL, in HLSL, in WGSL), with aPosition, aNormal, aUV and the vertex index v in scope.
CALLS = {
    "texture": ("prtTextureUV(aUV)", "prtTextureUV(uv)", "prtTextureUV(uv)"),
    "wavelet": ("prtWavelet(v)", "prtWavelet(v)", "prtWavelet(v)"),
    "probes": (
        "prtProbeShade(aPosition, aNormal)",
        "prtProbeShade(position, normal)",
        "prtProbeShade(position, normal)",
    ),
    "glossy_cpca": (
        "prtGlossyCPCA(v, aNormal, prtGlossyEye.xyz - aPosition)",
        "prtGlossyCPCA(v, normal, prtGlossyEye.xyz - position)",
        "prtGlossyCPCA(v, normal, prtGlossyParams.eye.xyz - position)",
    ),
}

GLSL = """
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec2 aUV;
layout(location = 0) out vec3 vRadiance;
void main() {
    uint v = uint(gl_VertexIndex);
    vRadiance = CALL;
    gl_Position = vec4(aPosition, 1.0);
}
"""

HLSL = """
struct VsOut { float4 pos : SV_Position; float3 radiance : COLOR0; };
VsOut vsMain(float3 position : POSITION, float3 normal : NORMAL, float2 uv : TEXCOORD0, uint v : SV_VertexID) {
    VsOut o;
    o.pos = float4(position, 1.0);
    o.radiance = CALL;
    return o;
}
"""

WGSL = """
struct VsOut { @builtin(position) pos: vec4<f32>, @location(0) radiance: vec3<f32> };
@vertex
fn vsMain(@builtin(vertex_index) v: u32, @location(0) position: vec3<f32>, @location(1) normal: vec3<f32>,
          @location(2) uv: vec2<f32>) -> VsOut {
    return VsOut(vec4<f32>(position, 1.0), CALL);
}
@fragment
fn fsMain(i: VsOut) -> @location(0) vec4<f32> { return vec4<f32>(i.radiance, 1.0); }
"""


@pytest.mark.parametrize("kind", list(CALLS))
@pytest.mark.parametrize("order,channels", [(3, 3), (4, 1)])
def test_glsl_and_hlsl_vertex_forms_are_valid_spirv(tmp_path, kind, order, channels):
    glsl, hlsl, _ = CALLS[kind]
    pca = 3 if kind == "glossy_cpca" else 0
    spirv(tmp_path, source(f"prtkit_{kind}.glsl", order, channels, pca) + GLSL.replace("CALL", glsl), "vert")
    h = source(f"prtkit_{kind}.hlsl", order, channels, pca) + HLSL.replace("CALL", hlsl)
    spirv(tmp_path, h, "vert", hlsl_entry="vsMain")


@pytest.fixture(scope="module")
def device():
    return cpu_device()


@pytest.mark.parametrize("kind", list(CALLS))
def test_wgsl_vertex_forms_build_a_render_pipeline(device, kind):
    import wgpu

    pca = 3 if kind == "glossy_cpca" else 0
    code = source(f"prtkit_{kind}.wgsl", 3, 3, pca) + WGSL.replace("CALL", CALLS[kind][2])
    module = device.create_shader_module(code=code)
    attrs = [
        {"format": wgpu.VertexFormat.float32x3, "offset": 0, "shader_location": 0},
        {"format": wgpu.VertexFormat.float32x3, "offset": 12, "shader_location": 1},
        {"format": wgpu.VertexFormat.float32x2, "offset": 24, "shader_location": 2},
    ]
    pipeline = device.create_render_pipeline(
        layout="auto",
        vertex={"module": module, "entry_point": "vsMain", "buffers": [{"array_stride": 32, "attributes": attrs}]},
        fragment={"module": module, "entry_point": "fsMain", "targets": [{"format": wgpu.TextureFormat.rgba32float}]},
        primitive={"topology": wgpu.PrimitiveTopology.point_list},
    )
    assert pipeline is not None
