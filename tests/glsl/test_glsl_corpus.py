"""Every corpus shader through our executor and through llvmpipe, outputs compared.

Integers and booleans must be equal; floats within the case's bound (see
``tests/glsl/glsl_corpus.py``). Fragment shaders also agree on which fragments
were discarded.
"""

import functools
import zlib
from pathlib import Path

import numpy as np
import pytest

from pipeline.glsl import compile_shader
from pipeline.glsl.executor import arith, derivatives, images, std450
from pipeline.glsl.executor.execution import _HANDLERS
from pipeline.glsl.frontend.grammar import decode, grammar
from pipeline.reference.shaders import run_fragment_shader, run_vertex_shader
from pipeline.reference.ulp import ulp_distance
from tests.glsl.glsl_corpus import Bound, Case, corpus, values

CASES = corpus()
SHADERS = Path(__file__).resolve().parents[2] / "shaders"

# Implemented, but GLSL has no spelling that makes glslang emit them: tests/glsl/test_spirv_ops.py
# runs them from assembled SPIR-V instead.
NOT_FROM_GLSL = {"OpFRem", "OpSRem", "OpFOrdNotEqual", "OpFUnordEqual", "OpFUnordLessThan",
                 "OpFUnordGreaterThan", "OpFUnordLessThanEqual", "OpFUnordGreaterThanEqual",
                 "OpLogicalOr", "OpLogicalEqual", "OpVectorExtractDynamic", "OpVectorInsertDynamic",
                 "OpCompositeInsert", "OpCopyObject", "OpUndef", "OpInBoundsAccessChain"}
STD450_NOT_FROM_GLSL = {"ModfStruct", "Frexp"}   # glslang emits Modf and FrexpStruct


@functools.lru_cache(maxsize=None)
def compiled(source: str, stage: str):
    """Compile each corpus source once per session (the coverage test reuses them)."""
    return compile_shader(source, stage)


def make_inputs(case: Case, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {name: values(kind, glsl, case.n, rng) for name, (glsl, kind) in case.inputs.items()}


def make_uniforms(shader, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Random values for every uniform the shader declares, matrices m[row, col]."""
    out = {}
    for name, slot in shader.interface.uniforms.items():
        if slot.dtype.kind == "f":
            out[name] = rng.uniform(-2, 2, size=slot.shape).astype(np.float32)
        elif slot.dtype.kind in "iu":
            out[name] = rng.integers(0, 10, size=slot.shape).astype(slot.dtype)
        else:
            out[name] = rng.integers(0, 2, size=slot.shape).astype(bool)
    return out


def mismatches(ours: np.ndarray, ref: np.ndarray, bound: Bound) -> np.ndarray:
    """Indices of invocations whose outputs differ beyond ``bound``."""
    if ours.dtype.kind != "f":
        return np.nonzero(np.any((ours != ref).reshape(len(ours), -1), axis=1))[0]
    # Both flush denormals in arithmetic (pipeline.simd.fpstate), so no allowance is made for them.
    with np.errstate(invalid="ignore"):
        diff = np.abs(ours.astype(np.float64) - ref.astype(np.float64))
        ok = (ulp_distance(ours, ref) <= bound.ulp) | (diff <= bound.abs + bound.rel * np.abs(ref.astype(np.float64)))
    return np.nonzero(~np.all(ok.reshape(len(ours), -1), axis=1))[0]


def assert_close(name: str, ours: np.ndarray, ref: np.ndarray, bound: Bound, inputs: dict) -> None:
    """Outputs agree within ``bound``."""
    assert ours.shape == ref.shape, f"{name}: shape {ours.shape} vs reference {ref.shape}"
    bad = mismatches(ours, ref, bound)
    if len(bad):
        i = bad[0]
        shown = {k: v[i].tolist() for k, v in inputs.items()}
        pytest.fail(f"{name}: {len(bad)} of {len(ours)} invocations differ; first #{i}: ours {ours[i].tolist()} "
                    f"llvmpipe {ref[i].tolist()} for inputs {shown} (bound {bound})")


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_corpus_shader_matches_llvmpipe(case: Case):
    rng = np.random.default_rng(zlib.crc32(case.name.encode()))
    shader = compiled(case.source, case.stage)
    inputs = make_inputs(case, rng)
    uniforms = make_uniforms(shader, rng)
    if case.stage == "vertex":
        ours = shader.run(inputs, uniforms)
        ref = run_vertex_shader(shader, inputs, uniforms)
        for name, slot in shader.interface.outputs.items():
            if slot.builtin is None:
                assert_close(name, ours[name], ref[name], case.bound, inputs)
        return
    ref, frag_coord, discarded = run_fragment_shader(shader, inputs, uniforms)
    builtins = {"gl_FragCoord": frag_coord, "gl_FrontFacing": np.ones(case.n, dtype=bool)}
    builtins = {k: v for k, v in builtins.items() if k in shader.interface.inputs}
    ours = shader.run(inputs, uniforms, builtins=builtins)
    np.testing.assert_array_equal(ours.discarded, discarded, err_msg="discarded fragments differ")
    kept = ~discarded
    for name in ref:
        assert_close(name, ours[name][kept], ref[name][kept], case.bound, {k: v[kept] for k, v in inputs.items()})


def test_corpus_is_large_enough():
    assert len(CASES) >= 300
    assert len({c.name for c in CASES}) == len(CASES)


def test_corpus_exercises_every_implemented_instruction():
    """Each instruction the executor implements is emitted by some corpus or shaders/ shader."""
    used, functions = set(), set()
    sources = [(c.source, c.stage) for c in CASES]
    stages = {".vert": "vertex", ".geom": "geometry"}
    sources += [(p.read_text(), stages.get(p.suffix, "fragment")) for p in sorted(SHADERS.iterdir())]
    for source, stage in sources:
        for inst in decode(np.frombuffer(compiled(source, stage).spirv, dtype="<u4").tolist()):
            used.add(inst.name)
            if inst.name == "OpExtInst":
                functions.add(grammar().glsl_std_450[inst.operands[1]])
    # Texture lookups and derivatives have their own corpus and coverage test (tests/textures/test_texture_corpus.py).
    elsewhere = set(images.HANDLERS) | set(derivatives.HANDLERS)
    implemented = (set(arith.BINARY) | set(arith.UNARY) | set(arith.TERNARY) | set(arith.QUATERNARY)
                   | set(arith.CONVERT) | set(_HANDLERS)) - elsewhere
    assert implemented - used - NOT_FROM_GLSL == set()
    assert NOT_FROM_GLSL <= implemented
    implemented_std450 = set(std450.FUNCTIONS) | set(std450.WITH_OUTPUT) | set(std450.STRUCT_RESULT)
    assert implemented_std450 - functions - STD450_NOT_FROM_GLSL == set()
