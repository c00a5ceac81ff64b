"""The seed's cost table "PRT例(3) - 比較" in the engine runtime's own terms: SPIR-V instructions per vertex.

The seed (GDC 2005, PS2 VU1) counted the instructions of its vertex programs: conventional lighting
(4 directional lights + 1 ambient, Lambert) 10, SH 2 bands 1 ch 6, 4 bands 1 ch 21, 2 bands 3 ch 9
(15, 13, 28, 16 with the "secondary" shader that clamps the final colour), speed ratios 1.00, 1.05,
2.07, 1.57.  Here every row is a GLSL 4.50 vertex shader calling the functions of
``prtkit.runtimes.engine``'s ``prtkit.glsl`` (plus the same clip-space transform, ``uViewProj *
position``), and the baseline is written the same way (:data:`BASELINE`, and 4 point lights beside it).

Method (:func:`count_instructions`): ``glslangValidator -V`` compiles the shader to SPIR-V with every
loop marked ``[[unroll]]`` (GL_EXT_control_flow_attributes; the benchmark adds the marks, the shipped
include has none), then ``spirv-opt -O --loop-unroll`` runs until no loop is left (every trip count is a
compile-time constant: order, channels, components, lobes), so the code is straight-line and its static
count is the count per vertex.  Counted: the instructions in the function bodies of the optimised module
(after inlining only ``main``), less the structural ones (``OpLabel``, ``OpBranch``, ``OpSelectionMerge``,
``OpReturn``, ``OpFunction``, ...; :data:`STRUCTURAL`); where a branch is left (the LDPRT frame's
fallback) both sides count.  Also reported: the floating-point arithmetic alone (:data:`ARITHMETIC`:
adds, multiplies, dots, matrix products, ``OpExtInst`` such as sqrt and normalize) and the loads.
SPIR-V is a portable IR, not a GPU's ISA: a vec3 multiply-add or a mat4 x vec4 is one instruction here,
and a driver's back end will schedule them differently; the ratios are what compares.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

#: Opcodes that only give a function its structure (no work per vertex).
STRUCTURAL = frozenset(
    "OpLabel OpBranch OpSelectionMerge OpLoopMerge OpReturn OpReturnValue OpFunction OpFunctionEnd "
    "OpFunctionParameter OpVariable OpLine OpNoLine OpNop OpUnreachable".split()
)
#: Floating-point arithmetic (the ALU column).
ARITHMETIC = frozenset(
    "OpFAdd OpFSub OpFMul OpFDiv OpFNegate OpFMod OpFRem OpDot OpVectorTimesScalar OpMatrixTimesVector "
    "OpVectorTimesMatrix OpMatrixTimesScalar OpMatrixTimesMatrix OpExtInst OpFOrdLessThan OpFOrdGreaterThan "
    "OpFOrdLessThanEqual OpFOrdGreaterThanEqual OpFOrdEqual OpFUnordNotEqual OpFOrdNotEqual OpSelect".split()
)
MAX_PASSES = 8

#: The seed's rows: (name, VU1 instructions, with the secondary shader, speed ratio).
SEED = {
    "conventional (4 dir + 1 amb)": (10, 15, 1.00),
    "SH 2 bands, 1 ch": (6, 13, 1.05),
    "SH 4 bands, 1 ch": (21, 28, 2.07),
    "SH 2 bands, 3 ch": (9, 16, 1.57),
}

_HEAD = """
layout(std140, set = 1, binding = 0) uniform Camera { mat4 uViewProj; };
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec4 aTangent;
layout(location = 0) out vec3 vRadiance;
"""

#: The seed's conventional lighting: 4 directional lights and an ambient term, Lambert, per-vertex normal.
BASELINE = (
    "#version 450\n"
    + _HEAD
    + """layout(std140, set = 1, binding = 1) uniform Lights { vec4 uDirection[4]; vec4 uColour[4]; vec4 uAmbient; };
void main() {
    vec3 b = uAmbient.rgb;
    for (int i = 0; i < 4; ++i) {
        b += max(dot(aNormal, uDirection[i].xyz), 0.0) * uColour[i].rgb;
    }
    vRadiance = b;
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
"""
)

#: 4 point lights, Lambert with 1/d^2 fall-off (what a forward renderer does per vertex today).
POINT_LIGHTS = (
    "#version 450\n"
    + _HEAD
    + """layout(std140, set = 1, binding = 1) uniform Lights { vec4 uPosition[4]; vec4 uColour[4]; };
void main() {
    vec3 b = vec3(0.0);
    for (int i = 0; i < 4; ++i) {
        vec3 d = uPosition[i].xyz - aPosition;
        float r2 = dot(d, d);
        b += max(dot(aNormal, d * inversesqrt(r2)), 0.0) / r2 * uColour[i].rgb;
    }
    vRadiance = b;
    gl_Position = uViewProj * vec4(aPosition, 1.0);
}
"""
)

_BODIES = {
    "dense": "vRadiance = prtDiffuseDense(v);",
    "cpca": "vRadiance = prtDiffuseCPCA(v);",
    "glossy": "vRadiance = prtGlossy(v, aNormal, uEye.xyz - aPosition);",
    "ldprt": "vRadiance = prtLdprt(v, prtLdprtFrame(aNormal, aTangent.xyz));",
}

#: The PRT rows: (name, function, order, channels, CPCA components, LDPRT lobes).
ROWS = [
    ("SH 2 bands, 1 ch", "dense", 2, 1, 0, 0),
    ("SH 4 bands, 1 ch", "dense", 4, 1, 0, 0),
    ("SH 2 bands, 3 ch", "dense", 2, 3, 0, 0),
    ("SH 5 bands, 3 ch", "dense", 5, 3, 0, 0),
    ("CPCA, 8 components", "cpca", 5, 3, 8, 0),
    ("glossy M.L, 3 bands, 1 ch", "glossy", 3, 1, 0, 0),
    ("glossy M.L, 4 bands, 1 ch", "glossy", 4, 1, 0, 0),
    ("LDPRT, 4 bands, 1 ch, 2 lobes", "ldprt", 4, 1, 0, 2),
]


def prt_shader(function: str, order: int, channels: int, pca: int = 0, lobes: int = 0) -> str:
    """The GLSL vertex shader of one PRT row: the include, then a main() calling ``function``."""
    from prtkit.runtimes.engine import source

    eye = "layout(std140, set = 1, binding = 2) uniform Eye { vec4 uEye; };\n" if function == "glossy" else ""
    main = f"void main() {{\n    uint v = uint(gl_VertexIndex);\n    {_BODIES[function]}\n"
    main += "    gl_Position = uViewProj * vec4(aPosition, 1.0);\n}\n"
    return source("prtkit.glsl", order, channels, pca, lobes) + _HEAD + eye + main


def _tool(name: str) -> str:
    exe = shutil.which(name)
    if exe is None:
        raise RuntimeError(f"{name} is not installed (Debian's glslang-tools / spirv-tools: make sysdeps)")
    return exe


def _mark_loops(glsl: str) -> str:
    """Every ``for`` marked [[unroll]], the extension enabled after #version."""
    text = re.sub(r"(?<![\w\]])for\s*\(", "[[unroll]] for (", glsl)
    head, rest = text.split("\n", 1)
    assert head.startswith("#version"), "the shader must start with #version"
    return f"{head}\n#extension GL_EXT_control_flow_attributes : require\n{rest}"


def count_instructions(glsl: str, stage: str = "vert") -> dict:
    """Per-invocation SPIR-V counts of a GLSL shader (its loops fully unrolled): instructions, arithmetic, loads.

    Raises RuntimeError when a tool is missing, the shader does not compile or a loop cannot be unrolled.
    """
    glslang, opt, dis = _tool("glslangValidator"), _tool("spirv-opt"), _tool("spirv-dis")
    with tempfile.TemporaryDirectory() as d:
        src, spv = Path(d) / f"s.{stage}", Path(d) / "s.spv"
        src.write_text(_mark_loops(glsl))
        r = subprocess.run(
            [glslang, "-V", "--target-env", "vulkan1.1", str(src), "-o", str(spv)], capture_output=True, text=True
        )
        if r.returncode != 0:
            raise RuntimeError(f"glslangValidator failed: {(r.stdout + r.stderr).strip()}")
        text = ""
        for _ in range(MAX_PASSES):
            subprocess.run([opt, "-O", "--loop-unroll", "-O", str(spv), "-o", str(spv)], check=True)
            text = subprocess.run([dis, "--raw-id", str(spv)], capture_output=True, text=True, check=True).stdout
            if "OpLoopMerge" not in text:
                break
        else:
            raise RuntimeError("spirv-opt left a loop: the count would not be per invocation")
    ops, inside = [], False
    for line in text.splitlines():
        m = re.match(r"\s*(?:%\w+\s*=\s*)?(Op\w+)", line)
        if not m:
            continue
        op = m.group(1)
        if op == "OpFunction":
            inside = True
        elif op == "OpFunctionEnd":
            inside = False
        elif inside and op not in STRUCTURAL:
            ops.append(op)
    return {
        "instructions": len(ops),
        "arithmetic": sum(op in ARITHMETIC for op in ops),
        "loads": sum(op == "OpLoad" for op in ops),
    }


def run() -> dict:
    base = count_instructions(BASELINE)
    rows = {"conventional (4 dir + 1 amb)": base, "4 point lights, Lambert": count_instructions(POINT_LIGHTS)}
    for name, function, order, channels, pca, lobes in ROWS:
        rows[name] = count_instructions(prt_shader(function, order, channels, pca, lobes))
    print(f"{'row':32s} {'instr.':>7s} {'ratio':>6s} {'arith.':>7s} {'ratio':>6s} {'loads':>6s}   seed VU1 / ratio")
    for name, c in rows.items():
        c["ratio"] = c["instructions"] / base["instructions"]
        c["arithmetic_ratio"] = c["arithmetic"] / base["arithmetic"]
        seed = SEED.get(name)
        s = f"{seed[0]:>3d} ({seed[1]}) / {seed[2]:.2f}" if seed else ""
        print(
            f"{name:32s} {c['instructions']:7d} {c['ratio']:6.2f} {c['arithmetic']:7d} "
            f"{c['arithmetic_ratio']:6.2f} {c['loads']:6d}   {s}"
        )
    return rows


if __name__ == "__main__":
    run()
