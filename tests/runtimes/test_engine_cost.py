"""benchmarks/bench_shader_cost.py, the SPIR-V instruction counter of the cost table (docs/rendering.md).

The counter is checked on tiny shaders whose SPIR-V is known, so that it cannot silently return 0 (or
count a loop once): a straight-line shader, and a loop of 4 and of 8 iterations whose difference is
4 iterations' worth.  Missing tools skip, or fail under ``CI``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from engine_build import tool

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_shader_cost.py"


@pytest.fixture(scope="module")
def bench():
    for name, package in (
        ("glslangValidator", "glslang-tools"),
        ("spirv-opt", "spirv-tools"),
        ("spirv-dis", "spirv-tools"),
    ):
        tool(name, package)
    spec = importlib.util.spec_from_file_location("bench_shader_cost", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


TINY = """#version 450
layout(location = 0) in vec4 aPosition;
void main() { gl_Position = aPosition * 2.0; }
"""

LOOP = """#version 450
layout(std140, binding = 0) uniform U { vec4 uWeights[8]; };
layout(location = 0) in vec4 aPosition;
void main() {
    vec4 acc = vec4(0.0);
    for (int i = 0; i < N; ++i) {
        acc += aPosition * uWeights[i];
    }
    gl_Position = acc;
}
"""


def test_counts_a_known_shader(bench):
    # OpLoad aPosition, OpVectorTimesScalar, OpAccessChain gl_Position, OpStore.
    assert bench.count_instructions(TINY) == {"instructions": 4, "arithmetic": 1, "loads": 1}


def test_counts_every_iteration_of_an_unrolled_loop(bench):
    four = bench.count_instructions(LOOP.replace("N;", "4;"))
    eight = bench.count_instructions(LOOP.replace("N;", "8;"))
    # One iteration: OpAccessChain, OpLoad of the weight, the product (OpFMul), the sum (OpFAdd, or an Fma
    # for both): 3 or 4 instructions, at least one of them arithmetic and one a load.
    per = (eight["instructions"] - four["instructions"]) / 4
    assert per in (3, 4) and four["instructions"] > 4 * per
    assert (eight["loads"] - four["loads"]) == 4 and eight["arithmetic"] - four["arithmetic"] >= 4


def test_the_cost_table_rows_compile_and_count(bench):
    base = bench.count_instructions(bench.BASELINE)
    assert base["instructions"] > 20 and base["arithmetic"] >= 9  # 4 dots, 4 max, ... and the mat4 product
    small = bench.count_instructions(bench.prt_shader("dense", 2, 1))
    big = bench.count_instructions(bench.prt_shader("dense", 4, 1))
    assert 0 < small["instructions"] < big["instructions"]
    assert big["loads"] - small["loads"] == 4 * 12  # 12 more coefficients: a transfer load and 3 light loads each


def test_a_loop_left_rolled_is_refused(bench):
    # A loop whose trip count is not a compile-time constant cannot be counted per invocation.
    text = LOOP.replace("i < N;", "i < int(aPosition.w);")
    with pytest.raises(RuntimeError, match="left a loop"):
        bench.count_instructions(text)
