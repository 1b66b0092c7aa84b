"""Instructions glslang never emits from GLSL, run from hand-assembled SPIR-V.

GLSL has no spelling for OpFRem, OpSRem, the unordered comparisons and a few
composite and logical operations, so the corpus cannot reach them; a shader
from another front end may. Each is assembled with spirv-as (SPIRV-Tools) and
checked against its definition in the SPIR-V specification, written with
Python's own math as the oracle.
"""

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pipeline.glsl import Shader
from pipeline.glsl.frontend.compiler import glslang_executable

HEADER = """OpCapability Shader
OpMemoryModel Logical GLSL450
OpEntryPoint Vertex %main "main" %a %b %r
OpName %a "a"
OpName %b "b"
OpName %r "r"
OpDecorate %a Location 0
OpDecorate %b Location 1
OpDecorate %r Location 0
%void = OpTypeVoid
%fn = OpTypeFunction %void
%float = OpTypeFloat 32
%int = OpTypeInt 32 1
%bool = OpTypeBool
%v3float = OpTypeVector %float 3
%int_0 = OpConstant %int 0
%int_2 = OpConstant %int 2
%float_9 = OpConstant %float 9
%fn_v3 = OpTypePointer Function %v3float
%fn_f = OpTypePointer Function %float
"""


def assemble(in_type: str, out_type: str, body: str, tmp_path: Path, local: str = "") -> Shader:
    exe, env = glslang_executable()
    text = HEADER + f"""%in_t = OpTypePointer Input {in_type}
%out_t = OpTypePointer Output {out_type}
%a = OpVariable %in_t Input
%b = OpVariable %in_t Input
%r = OpVariable %out_t Output
%main = OpFunction %void None %fn
%entry = OpLabel
{local}
%la = OpLoad {in_type} %a
%lb = OpLoad {in_type} %b
{body}
OpStore %r %x
OpReturn
OpFunctionEnd
"""
    src, out = tmp_path / "t.spvasm", tmp_path / "t.spv"
    src.write_text(text)
    subprocess.run([str(exe.parent / "spirv-as"), "--target-env", "opengl4.5", str(src), "-o", str(out)],
                   check=True, env=env, capture_output=True)
    return Shader.from_spirv(out.read_bytes(), "vertex", "t.spvasm")


FLOATS = np.array([5.5, -5.5, 5.5, -5.5, 1.0, np.nan, 3.0, 0.0], np.float32)
OTHER = np.array([2.0, 2.0, -2.0, -2.0, np.nan, 1.0, 3.0, -0.0], np.float32)


def as_int(flags) -> np.ndarray:
    return np.array(flags, dtype=np.int32)


@pytest.mark.parametrize("op, oracle", [
    ("OpFOrdNotEqual", lambda x, y: not math.isnan(x) and not math.isnan(y) and x != y),
    ("OpFUnordEqual", lambda x, y: math.isnan(x) or math.isnan(y) or x == y),
    ("OpFUnordLessThan", lambda x, y: math.isnan(x) or math.isnan(y) or x < y),
    ("OpFUnordGreaterThan", lambda x, y: math.isnan(x) or math.isnan(y) or x > y),
    ("OpFUnordLessThanEqual", lambda x, y: math.isnan(x) or math.isnan(y) or x <= y),
    ("OpFUnordGreaterThanEqual", lambda x, y: math.isnan(x) or math.isnan(y) or x >= y),
])
def test_unordered_comparisons(op, oracle, tmp_path):
    shader = assemble("%float", "%int", f"%c = {op} %bool %la %lb\n%x = OpSelect %int %c %int_2 %int_0", tmp_path)
    got = shader.run({"a": FLOATS, "b": OTHER})["r"]
    np.testing.assert_array_equal(got, [2 * oracle(float(x), float(y)) for x, y in zip(FLOATS, OTHER)])


def test_frem_has_the_sign_of_the_dividend(tmp_path):
    shader = assemble("%float", "%float", "%x = OpFRem %float %la %lb", tmp_path)
    a, b = FLOATS[:4], OTHER[:4]
    np.testing.assert_array_equal(shader.run({"a": a, "b": b})["r"], [math.fmod(x, y) for x, y in zip(a, b)])


def test_srem_has_the_sign_of_the_dividend(tmp_path):
    shader = assemble("%int", "%int", "%x = OpSRem %int %la %lb", tmp_path)
    a, b = np.array([7, -7, 7, -7], np.int32), np.array([3, 3, -3, -3], np.int32)
    np.testing.assert_array_equal(shader.run({"a": a, "b": b})["r"], [int(math.fmod(x, y)) for x, y in zip(a, b)])


def test_logical_or_and_equal(tmp_path):
    body = ("%p = OpFOrdLessThan %bool %la %lb\n%q = OpFOrdGreaterThan %bool %la %float_9\n"
            "%o = OpLogicalOr %bool %p %q\n%e = OpLogicalEqual %bool %p %q\n"
            "%io = OpSelect %int %o %int_2 %int_0\n%ie = OpSelect %int %e %int_2 %int_0\n%x = OpIAdd %int %io %ie")
    shader = assemble("%float", "%int", body, tmp_path)
    a = np.array([1.0, 10.0, 5.0, 20.0], np.float32)
    b = np.array([2.0, 11.0, 1.0, 1.0], np.float32)
    p, q = a < b, a > 9
    np.testing.assert_array_equal(shader.run({"a": a, "b": b})["r"], 2 * (p | q) + 2 * (p == q))


def test_dynamic_vector_access_and_composite_insert(tmp_path):
    body = ("%i = OpConvertFToS %int %la\n%v = OpCompositeConstruct %v3float %la %lb %float_9\n"
            "%w = OpVectorInsertDynamic %v3float %v %lb %i\n%c = OpCompositeInsert %v3float %la %w 2\n"
            "%d = OpCopyObject %v3float %c\n%x = OpVectorExtractDynamic %float %d %i")
    shader = assemble("%float", "%float", body, tmp_path)
    a = np.array([0.0, 1.0, 2.0], np.float32)
    b = np.array([7.0, 8.0, 9.5], np.float32)
    # v = (a, b, 9); v[i] = b; v.z = a; result v[i] with i = int(a)
    expected = []
    for x, y in zip(a, b):
        v = [x, y, 9.0]
        v[int(x)] = y
        v[2] = x
        expected.append(v[int(x)])
    np.testing.assert_array_equal(shader.run({"a": a, "b": b})["r"], expected)


def test_undef_is_a_value_not_a_crash(tmp_path):
    shader = assemble("%float", "%float", "%u = OpUndef %float\n%x = OpFMul %float %u %la", tmp_path)
    assert shader.run({"a": FLOATS, "b": OTHER})["r"].shape == (8,)


def test_in_bounds_access_chain_writes_and_reads_like_access_chain(tmp_path):
    body = ("%v = OpCompositeConstruct %v3float %la %lb %float_9\nOpStore %var %v\n"
            "%i = OpConvertFToS %int %la\n%p = OpInBoundsAccessChain %fn_f %var %i\nOpStore %p %lb\n"
            "%q = OpInBoundsAccessChain %fn_f %var %int_2\n%x = OpLoad %float %q")
    shader = assemble("%float", "%float", body, tmp_path, local="%var = OpVariable %fn_v3 Function")
    a = np.array([0.0, 2.0, 1.0], np.float32)
    b = np.array([7.0, 8.0, 9.5], np.float32)
    np.testing.assert_array_equal(shader.run({"a": a, "b": b})["r"], [9.0, 8.0, 9.0])   # v[int(a)] = b; v.z
