"""What the engine runtime's tests share: building prtkit.h into a library for ctypes, and the shader tools.

* C: :func:`build_lib` compiles the header as C99 or C++17 with -Werror (PRTKIT_API empty, so every function is
  exported from one translation unit) and declares the signatures it is given; :func:`fp`, :func:`f32`, :func:`rel`.
* Shaders: :func:`need` (skip, or fail under CI), :func:`tool`, :func:`cpu_device` (a wgpu device on a CPU adapter,
  lavapipe first), :func:`dispatch`, :func:`spirv` (glslangValidator then spirv-val, no warning).

"Relative" error is max |got - want| / max |want| over the whole array.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from prtkit.runtimes.engine import path

HEADER = path("prtkit.h")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
CXX_FLAGS = ["-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
TOL = 1e-5
OK, ERR_ORDER, ERR_CHANNELS, ERR_SIZE, ERR_NULL, ERR_VALUE = 0, -1, -2, -3, -4, -5

F = ctypes.POINTER(ctypes.c_float)
SZ, I, VP = ctypes.c_size_t, ctypes.c_int, ctypes.c_void_p
U32P = ctypes.POINTER(ctypes.c_uint32)
U8P = ctypes.POINTER(ctypes.c_uint8)
U32 = ctypes.c_uint32


def under_ci() -> bool:
    return os.environ.get("CI", "").lower() not in ("", "0", "false", "no")


def need(what: str, reason: str):
    """Skip for a missing tool, or fail under CI, where nothing may be skipped silently."""
    if under_ci():
        pytest.fail(f"{what} is missing under CI: {reason}")
    pytest.skip(f"{what} is missing: {reason}")


def compiler(name: str) -> str:
    """The compiler ``name``; a skip when it is missing, except under CI (then a failure)."""
    exe = shutil.which(name)
    if exe is None:
        if under_ci():
            pytest.fail(f"{name} is not installed (CI must run the engine runtime's C tests)")
        pytest.skip(f"{name} is not installed")
    return exe


def fp(a: np.ndarray | None):
    """A float* to a C-contiguous float32 array (kept alive by the caller), or NULL."""
    if a is None:
        return None
    assert a.dtype == np.float32 and a.flags.c_contiguous
    return a.ctypes.data_as(F)


def f32(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


def rel(got, want) -> float:
    """max |got - want| / max |want|; with PRTKIT_ENGINE_REL_LOG set, also appended to that file with the test's
    name (how the docs' largest errors are measured)."""
    want = np.asarray(want, np.float64)
    r = float(np.max(np.abs(np.asarray(got, np.float64) - want)) / np.max(np.abs(want)))
    log = os.environ.get("PRTKIT_ENGINE_REL_LOG")
    if log:
        with open(log, "a") as f:
            f.write(f"{os.environ.get('PYTEST_CURRENT_TEST', '?')}\t{r:.3e}\n")
    return r


def build_lib(lang: str, folder: Path, signatures: dict) -> ctypes.CDLL:
    """prtkit.h built as ``lang`` ("c99" or "c++17") into ``folder``, with no compiler output; every function of
    ``signatures`` ({name: argtypes}) declared to return int."""
    if lang == "c99":
        src, cmd = folder / "prtkit.c", [compiler("cc"), *C_FLAGS]
    else:
        src, cmd = folder / "prtkit.cpp", [compiler("c++"), *CXX_FLAGS]
    src.write_text('#define PRTKIT_API\n#include "prtkit.h"\n')
    so = folder / "libprtkit.so"
    r = subprocess.run(
        [*cmd, "-shared", "-fPIC", f"-I{HEADER.parent}", str(src), "-o", str(so), "-lm"], capture_output=True, text=True
    )
    assert r.returncode == 0 and not r.stderr, r.stderr
    dll = ctypes.CDLL(str(so))
    for name, args in signatures.items():
        fn = getattr(dll, name)
        fn.argtypes, fn.restype = args, I
    return dll


def lib_fixture(signatures: dict):
    """A module-scoped pytest fixture: the library built once as C99 and once as C++17."""

    @pytest.fixture(scope="module", params=["c99", "c++17"])
    def lib(request, tmp_path_factory):
        return build_lib(request.param, tmp_path_factory.mktemp(request.param.replace("+", "p")), signatures)

    return lib


# -- shaders


def tool(name: str, package: str) -> str:
    exe = shutil.which(name)
    if exe is None:
        need(name, f"install Debian's {package} (make sysdeps)")
    return exe


def cpu_device(features=()):
    """A wgpu device on a CPU adapter (lavapipe first) with ``features`` (skip if the adapter lacks one)."""
    try:
        import wgpu
    except ImportError:
        need("the wgpu package", "pip install wgpu (requirements.lock)")
    adapters = [a for a in wgpu.gpu.enumerate_adapters_sync() if a.info.get("adapter_type") == "CPU"]
    adapters.sort(key=lambda a: a.info.get("backend_type") != "Vulkan")
    if not adapters:
        need("a CPU WebGPU adapter", "install Debian's mesa-vulkan-drivers (lavapipe)")
    missing = [f for f in features if f not in adapters[0].features]
    if missing:
        need(f"the WebGPU features {missing}", "a lavapipe from Debian's mesa-vulkan-drivers has them")
    return adapters[0].request_device_sync(required_features=list(features))


def need_vulkan(device) -> None:
    if device.adapter.info.get("backend_type") != "Vulkan":
        need("a Vulkan CPU adapter (lavapipe)", "install Debian's mesa-vulkan-drivers; wgpu found only OpenGL")


def storage(device, a: np.ndarray):
    import wgpu

    return device.create_buffer_with_data(data=np.ascontiguousarray(a).tobytes(), usage=wgpu.BufferUsage.STORAGE)


def output(device, n_floats: int):
    import wgpu

    return device.create_buffer(size=4 * n_floats, usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC)


def dispatch(device, code, entry: str, bindings: dict, workgroups: int) -> None:
    """Run ``entry`` of ``code`` (WGSL text or SPIR-V bytes) with group 0 = {binding: buffer | texture view |
    sampler} over ``workgroups`` groups; the pipeline's layout is the shader's own ("auto")."""
    import wgpu

    module = device.create_shader_module(code=code)
    pipeline = device.create_compute_pipeline(layout="auto", compute={"module": module, "entry_point": entry})
    entries = []
    for b, res in bindings.items():
        if isinstance(res, wgpu.GPUBuffer):
            res = {"buffer": res, "offset": 0, "size": res.size}
        entries.append({"binding": b, "resource": res})
    enc = device.create_command_encoder()
    cp = enc.begin_compute_pass()
    cp.set_pipeline(pipeline)
    cp.set_bind_group(0, device.create_bind_group(layout=pipeline.get_bind_group_layout(0), entries=entries))
    cp.dispatch_workgroups(workgroups)
    cp.end()
    device.queue.submit([enc.finish()])


def read(device, buf) -> np.ndarray:
    return np.frombuffer(device.queue.read_buffer(buf), np.float32).copy()


def spirv(tmp_path, text: str, stage: str, *, hlsl_entry: str | None = None, defines=()) -> bytes:
    """glslangValidator (GLSL, or HLSL with an entry) -> SPIR-V checked by spirv-val; no warning from either."""
    glslang = tool("glslangValidator", "glslang-tools")
    val = tool("spirv-val", "spirv-tools")
    src = tmp_path / (f"shader.{stage}" if hlsl_entry is None else "shader.hlsl")
    src.write_text(text)
    out = tmp_path / f"{stage}-{hlsl_entry or 'main'}.spv"
    cmd = [glslang, "-V", "--target-env", "vulkan1.1", "-S", stage, *[f"-D{d}" for d in defines]]
    if hlsl_entry is not None:
        cmd += ["-D", "-e", hlsl_entry]
    r = subprocess.run([*cmd, str(src), "-o", str(out)], capture_output=True, text=True)
    log = (r.stdout + r.stderr).replace(str(src), "").strip()
    assert r.returncode == 0, log
    assert "warning" not in log.lower() and "error" not in log.lower(), log
    v = subprocess.run([val, "--target-env", "vulkan1.1", str(out)], capture_output=True, text=True)
    assert v.returncode == 0 and not (v.stdout + v.stderr).strip(), v.stdout + v.stderr
    return out.read_bytes()
