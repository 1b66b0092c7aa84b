"""pow, exp2, log2, exp and log as llvmpipe computes them (pipeline.glsl.executor.transcendental), bit for bit.

A grid of inputs runs through llvmpipe's fragment and vertex shaders and through ours: the phong range
(x in [0, 1], integer and fractional exponents up to 128), exp2's whole range and past both its ends,
random bit patterns (denormals, huge values, NaN payloads), and every pair of special values. Every
output must have llvmpipe's bits, NaN payloads and signed zeros included (NumPy's float32 power and
exp2, the executor's before, agree on fewer than three lanes in four). The kernels'
scalar twins (pipeline.glsl.compiled.runtime) must give the executor's bits on the same grid, and their
fused multiply-adds (the machine's, rounded once) the executor's float64 ones (pipeline.simd.float32.fma,
which could round twice) for every operand the polynomials can be given.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.glsl.compiled import kernels
from pipeline.glsl.shader import compile_shader
from pipeline.reference.shaders import run_fragment_shader, run_vertex_shader
from pipeline.simd.fpstate import denormal_mode

BODY = """    r = vec4(pow(a.x, a.y), exp2(a.x), log2(a.x), exp(a.x));
    s = log(a.x);
"""
FRAGMENT = f"#version 330 core\nflat in vec2 a;\nout vec4 r;\nout float s;\nvoid main() {{\n{BODY}}}\n"
VERTEX = (f"#version 330 core\nin vec2 a;\nout vec4 r;\nout float s;\nvoid main() {{\n{BODY}"
          "    gl_Position = vec4(0.0);\n}\n")
NAN_PAYLOADS = [0x7F800001, 0x7FA00000, 0xFFC12345, 0x7FC00001, 0xFF812345]
SPECIAL = [0.0, -0.0, 1.0, -1.0, 2.0, -2.0, 0.5, np.inf, -np.inf, np.nan, 1e-45, -1e-45, 1e-40,
           1.1754942e-38, 1.1754944e-38, 3.4e38, -3.4e38, 128.0, 127.99999, 129.0, -126.0, -126.99999,
           -127.0, -127.5, -149.0, -150.0, 1e-8, -1e-8, 0.1, 3.0, 10.0, 100.0, 1e10]


def grid(rng: np.random.Generator) -> np.ndarray:
    """(N, 2) float32 pairs (x, y): pow(x, y), and exp2, log2, exp and log of x."""
    n = 16384
    special = np.concatenate([np.array(SPECIAL, np.float32), np.array(NAN_PAYLOADS, np.uint32).view(np.float32)])
    sx, sy = (v.ravel() for v in np.meshgrid(special, special, indexing="ij"))
    phong = rng.random(n, dtype=np.float32), np.where(np.arange(n) % 2 == 0, rng.integers(1, 129, n),
                                                      rng.uniform(0, 128, n)).astype(np.float32)
    wide = rng.uniform(-140, 140, n).astype(np.float32), (2.0 ** rng.uniform(-10, 3, n)).astype(np.float32)
    bits = tuple(rng.integers(0, 2 ** 32, n, dtype=np.uint64).astype(np.uint32).view(np.float32) for _ in "xy")
    x = np.concatenate([sx, phong[0], wide[0], bits[0]])
    y = np.concatenate([sy, phong[1], wide[1], bits[1]])
    return np.stack([x, y], axis=1)


def _differ(name: str, ours: np.ndarray, theirs: np.ndarray, a: np.ndarray, against: str = "llvmpipe",
            payloads: bool = True) -> str | None:
    """None where every bit is the same (any NaN the same as any other unless ``payloads``), else how many lanes
    differ and the first of them."""
    if not payloads:
        ours, theirs = (np.where(np.isnan(v), np.float32(np.nan), v) for v in (ours, theirs))
    bad = np.flatnonzero(np.any((ours.view(np.uint32) != theirs.view(np.uint32)).reshape(len(a), -1), axis=1))
    if not len(bad):
        return None
    i = bad[0]
    hexes = [" ".join(f"{u:08x}" for u in np.atleast_1d(v).view(np.uint32)) for v in (a[i], ours[i], theirs[i])]
    return (f"{name}: {len(bad)} of {len(a)} lanes differ; first x, y = {a[i].tolist()} ({hexes[0]}): "
            f"ours {ours[i].tolist()} ({hexes[1]}), {against} {theirs[i].tolist()} ({hexes[2]})")


@pytest.mark.parametrize("stage", ["fragment", "vertex"])
def test_the_executor_computes_llvmpipes_bits(stage, rng):
    a = grid(rng)
    shader = compile_shader(FRAGMENT if stage == "fragment" else VERTEX, stage)
    if stage == "fragment":
        theirs, _, _ = run_fragment_shader(shader, {"a": a}, {}, width=512)
    else:
        theirs = run_vertex_shader(shader, {"a": a}, {})
    ours = shader.run({"a": a}, {})
    problems = [p for name in ("r", "s") if (p := _differ(name, ours[name], theirs[name], a))]
    assert not problems, "\n".join(problems)


@pytest.mark.skipif(not kernels.available(), reason="Numba is not installed")
@pytest.mark.parametrize("denormals", ["flush", "preserve"])
def test_the_kernel_computes_the_executors_bits(denormals, rng):
    a = grid(rng)
    shader = compile_shader(FRAGMENT, "fragment", denormals=denormals)
    assert shader.engine == "compiled", shader.engine_reason
    source = shader.kernel.plan.source
    assert all(f"{twin}(" in source for twin in ("fpow", "fexp2", "flog2", "fexp", "flog"))
    assert "call_loop" not in source                      # no NumPy loop called element by element
    executor, kernel = shader.run({"a": a}, {}), shader.run({"a": a}, {}, engine="compiled")
    assert shader.engine == "compiled", shader.engine_reason
    problems = [p for name in ("r", "s") if (p := _differ(name, kernel[name], executor[name], a, "executor"))]
    assert not problems, "\n".join(problems)


def _polynomial_checks():
    """Numba loops over every operand of the two polynomials, counting where fma_fused and fma_once differ."""
    import numba

    from pipeline.glsl.compiled import runtime as rt

    f32 = np.float32

    @numba.njit(nogil=True)
    def exp2_fractions(end):
        """exp2's polynomial of every float32 in [0, end) (the fraction x - floor(x) is in [0, 1))."""
        bad = 0
        for b in range(rt.f2u(end)):
            f = rt.u2f(np.uint32(b))
            f2 = f * f
            once = rt.fma_once(rt.fma_once(f2, rt.fma_once(f2, rt.E5, rt.E3), rt.E1), f,
                               rt.fma_once(f2, rt.fma_once(f2, rt.E4, rt.E2), rt.E0))
            fused = rt.fma_fused(rt.fma_fused(f2, rt.fma_fused(f2, rt.E5, rt.E3), rt.E1), f,
                                 rt.fma_fused(f2, rt.fma_fused(f2, rt.E4, rt.E2), rt.E0))
            bad += rt.f2u(once) != rt.f2u(fused)
        return bad

    @numba.njit(nogil=True)
    def log2_mantissas():
        """log2's polynomial of every mantissa, then its last multiply-add with every exponent of a finite x."""
        bad = 0
        for b in range(1 << 23):
            m = rt.u2f(np.uint32(0x3F800000 | b))
            y = (m - f32(1)) / (m + f32(1))
            z = y * y
            z2 = z * z
            once = rt.fma_once(rt.fma_once(z2, rt.L3, rt.L1), z, rt.fma_once(z2, rt.fma_once(z2, rt.L4, rt.L2), rt.L0))
            fused = rt.fma_fused(rt.fma_fused(z2, rt.L3, rt.L1), z,
                                 rt.fma_fused(z2, rt.fma_fused(z2, rt.L4, rt.L2), rt.L0))
            bad += rt.f2u(once) != rt.f2u(fused)
            for e in range(-127, 128):
                bad += rt.f2u(rt.fma_once(y, once, f32(e))) != rt.f2u(rt.fma_fused(y, once, f32(e)))
        return bad

    return exp2_fractions, log2_mantissas


@pytest.mark.skipif(not kernels.available(), reason="Numba is not installed")
def test_the_polynomials_fused_multiply_adds_never_round_twice():
    """The kernels' machine FMA gives the executor's float64 multiply-add's bits for every operand (3.8 billion):
    flushed, every fraction and mantissa; with denormals kept, the fractions below 2^-62 too, the only ones
    whose square is denormal (the rest compute as when flushed)."""
    exp2_fractions, log2_mantissas = _polynomial_checks()
    with denormal_mode("flush"):
        assert exp2_fractions(np.float32(1)) == 0
        assert log2_mantissas() == 0
    with denormal_mode("preserve"):
        assert exp2_fractions(np.float32(2.0 ** -62)) == 0


REWRITTEN = """#version 330 core
flat in vec4 a;
out vec4 r;
out vec4 s;
out vec3 t;
out vec3 u;
const float square = 2.0;
void main() {
    r = vec4(pow(a.x, 1.0), pow(a.x, square), pow(a.x, 4.0), pow(2.0, a.y));
    s = pow(a, vec4(2.0, 3.0, 4.0, 1.0));
    t = pow(a.xyz, vec3(2.0)) + pow(vec3(2.0, 3.0, 2.0), a.yzw);
    u = vec3(pow(a.xy, a.zw), pow(a.z, 2.0) - a.w);
}
"""


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_pow_of_a_constant_exponent_or_base_is_nirs_rewrite(engine, rng):
    """NIR rewrites pow(x, 1.0), pow(x, 2.0), pow(x, 4.0) and pow(2.0, y) into x, x * x, (x * x) * (x * x) and
    exp2(y) before gallivm computes anything (nir_opt_algebraic), component by component of a vector constant:
    the executor and the kernel give llvmpipe's bits (computed as exp2(log2(x) * y) they differ in most
    lanes). A vector pow of two inputs (u) is there for its shape; which NaN's payload llvmpipe's multiply keeps
    there depends on the operand order LLVM chose for it, so its NaNs are compared as NaNs."""
    if engine == "compiled" and not kernels.available():
        pytest.skip("Numba is not installed")
    a = np.concatenate([grid(rng), grid(rng)[::-1]], axis=1)
    shader = compile_shader(REWRITTEN, "fragment")
    theirs, _, _ = run_fragment_shader(shader, {"a": a}, {}, width=512)
    ours = shader.run({"a": a}, {}, engine=engine)
    if engine == "compiled":
        assert shader.engine == "compiled", shader.engine_reason
    problems = [p for name in ("r", "s", "t", "u") if (p := _differ(name, ours[name], theirs[name], a,
                                                                     payloads=name != "u"))]
    assert not problems, "\n".join(problems)
