"""The engine runtime's shader includes (docs/runtime.md): prtkit.wgsl, prtkit.glsl, prtkit.hlsl.

* WGSL: its compute kernels executed through the ``wgpu`` package on a CPU adapter (Mesa's lavapipe
  or llvmpipe), against numpy on real bakes of an icosphere (dense order 3 and 5, CPCA).
* GLSL and HLSL: compiled to SPIR-V by ``glslangValidator`` (vertex and compute forms) and validated
  by ``spirv-val``, with no warning; the GLSL (and HLSL) compute SPIR-V is then run through wgpu's
  Vulkan backend (lavapipe) against numpy too.

A missing tool skips its tests with the reason, except under ``CI`` (set in CI), where it fails.
"Relative" error is max |GPU - numpy| / max |numpy| over the whole array.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from engine_build import need, rel, spirv, tool  # noqa: F401 (test_engine_shaders_ldprt imports them from here)

from meshes import icosphere
from prtkit import sh
from prtkit.kinds.sh import bake_mesh, compress_bake, relight_bake
from prtkit.runtimes.engine import path, source
from prtkit.transfer import BakeOptions

TOL = 1e-5
GROUP = 64  # the kernels' workgroup size


# -- a CPU WebGPU device


@pytest.fixture(scope="module")
def device():
    try:
        import wgpu
    except ImportError:
        need("the wgpu package", "pip install wgpu (requirements.lock)")
    adapters = [a for a in wgpu.gpu.enumerate_adapters_sync() if a.info.get("adapter_type") == "CPU"]
    adapters.sort(key=lambda a: a.info.get("backend_type") != "Vulkan")  # lavapipe first
    if not adapters:
        need("a CPU WebGPU adapter", "install Debian's mesa-vulkan-drivers (lavapipe)")
    return adapters[0].request_device_sync()


def vulkan(device) -> bool:
    return device.adapter.info.get("backend_type") == "Vulkan"


def run_kernel(device, code, entry: str, inputs: dict[int, np.ndarray], n_out: int) -> np.ndarray:
    """Dispatch ``entry`` of ``code`` (WGSL text or SPIR-V bytes), one thread per vertex (n_out / 3).

    inputs {binding: array} are the storage buffers of group 0 the entry reads; binding 6 the float
    output of n_out values, returned.  The pipeline's layout is the shader's own ("auto"), so each
    language's declared access (read-only or not, as naga reads it) is what it gets.
    """
    import wgpu

    usage = wgpu.BufferUsage.STORAGE
    bufs = {
        b: device.create_buffer_with_data(data=np.ascontiguousarray(a).tobytes(), usage=usage)
        for b, a in inputs.items()
    }
    out = device.create_buffer(size=4 * n_out, usage=usage | wgpu.BufferUsage.COPY_SRC)
    dispatch(device, code, entry, [{**bufs, 6: out}], -(-n_out // 3 // GROUP))
    return np.frombuffer(device.queue.read_buffer(out), np.float32).copy()


def dispatch(device, code, entry: str, groups: list[dict], workgroups: int) -> None:
    """Run ``entry`` with bind groups [{binding: buffer}] (group i = groups[i]) over ``workgroups`` groups."""
    module = device.create_shader_module(code=code)
    pipeline = device.create_compute_pipeline(layout="auto", compute={"module": module, "entry_point": entry})
    enc = device.create_command_encoder()
    cp = enc.begin_compute_pass()
    cp.set_pipeline(pipeline)
    for g, bufs in enumerate(groups):
        entries = [
            {"binding": b, "resource": {"buffer": buf, "offset": 0, "size": buf.size}} for b, buf in bufs.items()
        ]
        cp.set_bind_group(g, device.create_bind_group(layout=pipeline.get_bind_group_layout(g), entries=entries))
    cp.dispatch_workgroups(workgroups)
    cp.end()
    device.queue.submit([enc.finish()])


# -- real bakes and what numpy makes of them


@pytest.fixture(scope="module")
def sphere():
    return icosphere(2)


def light_for(order: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    L = rng.normal(scale=0.3, size=(order * order, 3))
    L[0] += 1.5
    return L.astype(np.float32)


@pytest.fixture(scope="module", params=[(3, 3), (5, 3), (5, 1)], ids=lambda p: f"order{p[0]}-ch{p[1]}")
def dense(request, sphere):
    order, channels = request.param
    return bake_mesh(sphere, BakeOptions(mode="shadowed", order=order, rays=64, channels=channels))


@pytest.fixture(scope="module", params=[32, 8], ids=["float", "8bit"])
def cpca(request, sphere):
    bake = bake_mesh(sphere, BakeOptions(mode="shadowed", order=5, rays=64, channels=3))
    return compress_bake(bake, clusters=6, pca=4, bits=request.param)


def dense_inputs(bake):
    L = light_for(bake.order)
    want = np.einsum(
        "vck,kc->vc", bake.transfer.astype(np.float64)[:, [0, 0, 0] if bake.channels == 1 else [0, 1, 2]], L
    )
    return {0: L.reshape(-1), 1: np.ascontiguousarray(bake.transfer, np.float32).reshape(-1)}, want


def cpca_inputs(bake):
    """The buffers of the CPCA kernel: the per-frame cluster products from numpy, the weights as floats."""
    ct = bake.compressed
    L = light_for(bake.order)
    mean_l, basis_l = ct.cluster_light(L)  # (K, 3), (K, M, 3), scales folded in
    w = np.asarray(ct.weights, np.float32)  # 8-bit weights converted as stored
    want = mean_l[ct.labels] + np.einsum("vm,vmc->vc", w, basis_l[ct.labels])
    inputs = {  # the light itself is not read per vertex: it is in the cluster products
        2: ct.labels.astype(np.uint32),
        3: w.reshape(-1),
        4: mean_l.reshape(-1),
        5: basis_l.reshape(-1),
    }
    return inputs, want, ct.n_components


# -- WGSL through naga and lavapipe


def test_wgsl_dense_kernel_matches_numpy(device, dense):
    inputs, want = dense_inputs(dense)
    code = source("prtkit.wgsl", dense.order, dense.channels, 0)
    got = run_kernel(device, code, "prtDenseKernel", inputs, 3 * dense.n_vertices).reshape(-1, 3)
    assert rel(got, want) < TOL
    assert rel(got, relight_bake(dense, light_for(dense.order))) < TOL  # and prtkit's relight


def test_wgsl_cpca_kernel_matches_numpy(device, cpca):
    inputs, want, m = cpca_inputs(cpca)
    code = source("prtkit.wgsl", cpca.order, 3, m)
    got = run_kernel(device, code, "prtCpcaKernel", inputs, 3 * cpca.n_vertices).reshape(-1, 3)
    assert rel(got, want) < TOL
    assert rel(got, relight_bake(cpca, light_for(cpca.order))) < TOL


WGSL_EVAL_KERNEL = """
@group(1) @binding(0) var<storage, read> testDirs: array<f32>;
@compute @workgroup_size(64)
fn testEvalSH(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&testDirs) / 3u) { return; }
    let y = prtEvalSH(vec3<f32>(testDirs[3u * i], testDirs[3u * i + 1u], testDirs[3u * i + 2u]));
    for (var k = 0u; k < PRT_N2; k++) { prtRadiance[i * PRT_N2 + k] = y[k]; }
}
"""


def eval_dirs(n: int = 192) -> np.ndarray:
    d = np.random.default_rng(3).normal(size=(n, 3))
    d = np.vstack([d / np.linalg.norm(d, axis=1, keepdims=True), np.eye(3), -np.eye(3)])
    return d[: n - n % 3] if len(d) % 3 else d


@pytest.mark.parametrize("order", range(1, 9))
def test_wgsl_eval_sh_matches_prtkit_sh(device, order):
    d = eval_dirs()
    code = source("prtkit.wgsl", order, 3, 0) + WGSL_EVAL_KERNEL
    got = _eval_with_dirs(device, code, "testEvalSH", d, order * order)
    assert rel(got, sh.eval_basis(d, order)) < TOL


def _eval_with_dirs(device, code, entry: str, dirs: np.ndarray, n2: int) -> np.ndarray:
    """Run an SH-evaluation test kernel: directions at group 1 binding 0, values in prtRadiance (group 0, 6)."""
    import wgpu

    usage = wgpu.BufferUsage.STORAGE
    dbuf = device.create_buffer_with_data(data=dirs.astype(np.float32).tobytes(), usage=usage)
    out = device.create_buffer(size=4 * len(dirs) * n2, usage=usage | wgpu.BufferUsage.COPY_SRC)
    dispatch(device, code, entry, [{6: out}, {0: dbuf}], -(-len(dirs) // GROUP))
    return np.frombuffer(device.queue.read_buffer(out), np.float32).reshape(len(dirs), n2)


WGSL_VERTEX = """
struct VsOut { @builtin(position) pos: vec4<f32>, @location(0) radiance: vec3<f32> };
@vertex
fn vsMain(@builtin(vertex_index) v: u32, @location(0) position: vec3<f32>) -> VsOut {
    let y = prtEvalSH(normalize(position));
    return VsOut(vec4<f32>(position, 1.0), prtDiffuseDense(v) + prtDiffuseCPCA(v) + vec3<f32>(y[0]));
}
@fragment
fn fsMain(i: VsOut) -> @location(0) vec4<f32> { return vec4<f32>(i.radiance, 1.0); }
"""


def test_wgsl_vertex_form_builds_a_render_pipeline(device):
    """The functions called from a vertex shader (storage buffers read-only in the vertex stage) pass naga
    and make a pipeline.  Executed here only through the compute kernels, which call the same functions."""
    import wgpu

    module = device.create_shader_module(code=source("prtkit.wgsl", 4, 3, 2) + WGSL_VERTEX)
    attrs = [{"format": wgpu.VertexFormat.float32x3, "offset": 0, "shader_location": 0}]
    pipeline = device.create_render_pipeline(
        layout="auto",
        vertex={"module": module, "entry_point": "vsMain", "buffers": [{"array_stride": 12, "attributes": attrs}]},
        fragment={"module": module, "entry_point": "fsMain", "targets": [{"format": wgpu.TextureFormat.rgba32float}]},
        primitive={"topology": wgpu.PrimitiveTopology.point_list},
    )
    assert pipeline is not None


# -- GLSL and HLSL: SPIR-V from glslang, validated, then run on lavapipe


GLSL_VERTEX = """
layout(location = 0) in vec3 aPosition;
layout(location = 0) out vec3 vRadiance;
void main() {
    float y[PRT_N2];
    prtEvalSH(normalize(aPosition), y);
    vRadiance = prtDiffuseDense(uint(gl_VertexIndex)) + prtDiffuseCPCA(uint(gl_VertexIndex)) + vec3(y[0]);
    gl_Position = vec4(aPosition, 1.0);
}
"""

HLSL_VERTEX = """
struct VsOut { float4 pos : SV_Position; float3 radiance : COLOR0; };
VsOut vsMain(float3 position : POSITION, uint v : SV_VertexID) {
    float y[PRT_N2];
    prtEvalSH(normalize(position), y);
    VsOut o;
    o.pos = float4(position, 1.0);
    o.radiance = prtDiffuseDense(v) + prtDiffuseCPCA(v) + y[0];
    return o;
}
"""


@pytest.mark.parametrize("order,channels", [(3, 3), (5, 1), (8, 3)])
def test_glsl_and_hlsl_compile_to_valid_spirv(tmp_path, order, channels):
    g = source("prtkit.glsl", order, channels, 4)
    spirv(tmp_path, g + GLSL_VERTEX, "vert")
    spirv(tmp_path, g, "comp", defines=["PRT_DENSE_KERNEL"])
    spirv(tmp_path, g, "comp", defines=["PRT_CPCA_KERNEL"])
    h = source("prtkit.hlsl", order, channels, 4)
    spirv(tmp_path, h + HLSL_VERTEX, "vert", hlsl_entry="vsMain")
    for entry in ("prtDenseKernel", "prtCpcaKernel"):
        spirv(tmp_path, h, "comp", hlsl_entry=entry, defines=["PRT_COMPUTE"])


def test_the_includes_refuse_a_missing_order(tmp_path):
    glslang = tool("glslangValidator", "glslang-tools")
    for name, extra in (("prtkit.glsl", []), ("prtkit.hlsl", ["-D", "-e", "prtDenseKernel"])):
        src = tmp_path / ("s.comp" if name.endswith("glsl") else "s.hlsl")
        head = "#version 450\n#define PRT_CHANNELS 3\n" if name.endswith("glsl") else "#define PRT_CHANNELS 3\n"
        src.write_text(head + path(name).read_text())
        r = subprocess.run([glslang, "-V", "-S", "comp", *extra, str(src)], capture_output=True, text=True)
        assert r.returncode != 0 and "define PRT_ORDER" in r.stdout + r.stderr


def _need_vulkan(device):
    if not vulkan(device):
        need("a Vulkan CPU adapter (lavapipe)", "install Debian's mesa-vulkan-drivers; wgpu found only OpenGL")


def test_glsl_compute_spirv_runs_on_lavapipe(tmp_path, device, dense):
    _need_vulkan(device)
    inputs, want = dense_inputs(dense)
    code = spirv(tmp_path, source("prtkit.glsl", dense.order, dense.channels), "comp", defines=["PRT_DENSE_KERNEL"])
    got = run_kernel(device, code, "main", inputs, 3 * dense.n_vertices).reshape(-1, 3)
    assert rel(got, want) < TOL


def test_glsl_cpca_spirv_runs_on_lavapipe(tmp_path, device, cpca):
    _need_vulkan(device)
    inputs, want, m = cpca_inputs(cpca)
    code = spirv(tmp_path, source("prtkit.glsl", cpca.order, 3, m), "comp", defines=["PRT_CPCA_KERNEL"])
    got = run_kernel(device, code, "main", inputs, 3 * cpca.n_vertices).reshape(-1, 3)
    assert rel(got, want) < TOL


def test_hlsl_compute_spirv_runs_on_lavapipe(tmp_path, device, dense, cpca):
    _need_vulkan(device)
    inputs, want = dense_inputs(dense)
    h = source("prtkit.hlsl", dense.order, dense.channels, 4)
    code = spirv(tmp_path, h, "comp", hlsl_entry="prtDenseKernel", defines=["PRT_COMPUTE"])
    got = run_kernel(device, code, "prtDenseKernel", inputs, 3 * dense.n_vertices).reshape(-1, 3)
    assert rel(got, want) < TOL
    inputs, want, m = cpca_inputs(cpca)
    h = source("prtkit.hlsl", cpca.order, 3, m)
    code = spirv(tmp_path, h, "comp", hlsl_entry="prtCpcaKernel", defines=["PRT_COMPUTE"])
    got = run_kernel(device, code, "prtCpcaKernel", inputs, 3 * cpca.n_vertices).reshape(-1, 3)
    assert rel(got, want) < TOL


GLSL_EVAL_KERNEL = """
layout(std430, set = 1, binding = 0) readonly buffer TestDirs { float testDirs[]; };
layout(local_size_x = 64) in;
void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(testDirs.length()) / 3u) { return; }
    float y[PRT_N2];
    prtEvalSH(vec3(testDirs[3u * i], testDirs[3u * i + 1u], testDirs[3u * i + 2u]), y);
    for (uint k = 0u; k < uint(PRT_N2); ++k) { prtRadiance[i * uint(PRT_N2) + k] = y[k]; }
}
"""


@pytest.mark.parametrize("order", [1, 4, 8])
def test_glsl_eval_sh_runs_on_lavapipe(tmp_path, device, order):
    _need_vulkan(device)
    d = eval_dirs()
    # PRT_COMPUTE declares prtRadiance without a kernel's main(); the test brings its own.
    code = spirv(tmp_path, source("prtkit.glsl", order, 3) + GLSL_EVAL_KERNEL, "comp", defines=["PRT_COMPUTE"])
    got = _eval_with_dirs(device, code, "main", d, order * order)
    assert rel(got, sh.eval_basis(d, order)) < TOL


def test_the_worked_wgsl_example_of_the_docs_builds(device):
    import wgpu

    text = (Path(__file__).resolve().parents[2] / "docs" / "runtime.md").read_text()
    example = text.split("```wgsl\n", 1)[1].split("```", 1)[0]
    module = device.create_shader_module(code=source("prtkit.wgsl", 5, 3, 0) + example)
    attrs = [{"format": wgpu.VertexFormat.float32x3, "offset": 0, "shader_location": 0}]
    device.create_render_pipeline(
        layout="auto",
        vertex={"module": module, "entry_point": "vsMain", "buffers": [{"array_stride": 12, "attributes": attrs}]},
        fragment={"module": module, "entry_point": "fsMain", "targets": [{"format": wgpu.TextureFormat.rgba16float}]},
        primitive={"topology": wgpu.PrimitiveTopology.point_list},
    )
