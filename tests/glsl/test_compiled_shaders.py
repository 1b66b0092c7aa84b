"""Shaders compiled to native code (pipeline.glsl.compiled) against the executor: the same bits.

Each shader runs twice on the same inputs, ``engine="numpy"`` (the executor,
itself checked against llvmpipe by the corpora's own tests) and
``engine="compiled"``: every output must be identical bit for bit (floats
as their bits, so NaN payloads and signed zeros count) and the same
invocations must discard. A sample of the GLSL corpus and of the language
corpus runs here (``PIPELINE_ENGINE_CORPUS=all`` runs all of both: each
shader is a Numba compile of a second or two); random expressions drawn by
hypothesis over NaN, infinities, denormals and huge values; one test per
reason a shader falls back to the executor.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

from pipeline import Framebuffer, Program, RenderState, Texture, draw, shader_path
from pipeline.gl.stages.fragment import shader_inputs
from pipeline.glsl.compiled import kernels
from pipeline.glsl.executor.watchdog import ShaderTimeout, Watchdog, budget
from pipeline.glsl.frontend.compiler import GLSLSource
from pipeline.glsl.shader import Shader, compile_shader
from tests.glsl import glsl_corpus, language_corpus
from tests.glsl.test_glsl_corpus import make_inputs, make_uniforms
from tests.glsl.test_language_corpus import SIZE, mesh

pytestmark = pytest.mark.skipif(not kernels.available(), reason="Numba is not installed")

ALL = os.environ.get("PIPELINE_ENGINE_CORPUS") == "all"
GLSL_CASES = glsl_corpus.corpus()
LANGUAGE_CASES = language_corpus.corpus()
EXAMPLES = int(os.environ.get("PIPELINE_FUZZ_EXAMPLES", "2"))


def _bits(a) -> np.ndarray:
    a = np.asarray(a)
    return a.view(np.uint32) if a.dtype == np.float32 else a


def assert_same(numpy_out, compiled_out) -> None:
    """Every output and the discards identical, bit for bit."""
    np.testing.assert_array_equal(numpy_out.discarded, compiled_out.discarded, err_msg="discards differ")
    assert set(numpy_out) == set(compiled_out)
    for name in numpy_out:
        np.testing.assert_array_equal(_bits(numpy_out[name]), _bits(compiled_out[name]), err_msg=name)


def both(shader: Shader, *args, **kwargs):
    """The executor's outputs and the kernel's: a kernel that Numba refused would give the executor's too, so
    the shader must still be on the compiled engine after it ran."""
    assert shader.engine == "compiled", shader.engine_reason
    outputs = shader.run(*args, **kwargs), shader.run(*args, **kwargs, engine="compiled")
    assert shader.engine == "compiled", shader.engine_reason
    return outputs


def _sample(cases: list, wanted: tuple[str, ...]) -> list:
    return cases if ALL else [c for c in cases if any(w in getattr(c, "id", c.name) for w in wanted)]


# A few of each kind: arithmetic and specials, integers and bits, built-ins through NumPy's loops,
# matrices, control flow, discard; and one of each instruction whose code no other sample shader makes
# (outer products, packing, distance, wide multiplication, selections of vectors, a vector's dynamic insert).
GLSL_SAMPLE = ("special_vec4", "idivneg_ivec2", "fn_pow_vec3", "mat_mat_mat4", "cf_switch_fallthrough",
               "frag_discard_in_loop", "outer_mat2x3", "glsl420_packSnorm4x8", "distance_vec3",
               "glsl420_umulExtended", "mix_bool", "ternary", "vector_dynamic")


@pytest.mark.parametrize("case", _sample(GLSL_CASES, GLSL_SAMPLE), ids=lambda c: c.name)
def test_glsl_corpus_on_both_engines(case):
    rng = np.random.default_rng(zlib.crc32(case.name.encode()))
    shader = compile_shader(case.source, case.stage)
    if shader.engine != "compiled" and ALL:
        pytest.skip(shader.engine_reason)          # its fallback has a test of its own below (the sample's compile)
    inputs, uniforms = make_inputs(case, rng), make_uniforms(shader, rng)
    builtins = {"gl_FragCoord": rng.uniform(0, 64, (case.n, 4)).astype(np.float32),
                "gl_FrontFacing": rng.random(case.n) < 0.5}
    builtins = {k: v for k, v in builtins.items() if k in shader.interface.inputs}
    assert_same(*both(shader, inputs, uniforms, builtins=builtins))


LANGUAGE_SAMPLE = ("types-structs", "types-arrays_dynamic_index", "statements-nested_loops",
                   "qualifiers-uniform_block_named_with_struct_array_matrix")


@pytest.mark.parametrize("case", _sample(LANGUAGE_CASES, LANGUAGE_SAMPLE), ids=lambda c: c.id)
def test_language_corpus_on_both_engines(case):
    rng = np.random.default_rng(zlib.crc32(case.id.encode()))
    program = Program(case.vertex, case.fragment)
    attributes, indices = mesh(rng, case.mode)
    state = RenderState(**{"depth_test": None, "cull": "none", **case.state})
    trace = draw(Framebuffer(*SIZE), program, attributes, case.uniforms, indices, case.mode, state, trace=True)
    vs, fs = program.vertex, program.fragment
    ran = 0
    if vs.engine == "compiled":
        inputs = {k: a for k, a in trace.vertices.attributes.items()
                  if k in vs.interface.inputs and not vs.interface.inputs[k].builtin}
        uniforms = {k: v for k, v in case.uniforms.items() if k in vs.interface.uniforms}
        assert_same(*both(vs, inputs, uniforms, builtins={"gl_VertexID": trace.vertices.vertex_id},
                          count=len(trace.vertices.vertex_id)))
        ran += 1
    if fs.engine == "compiled" and trace.fragments:
        fragments = trace.fragments[0]
        inputs, builtins = shader_inputs(fragments, fs)
        uniforms = {k: v for k, v in case.uniforms.items() if k in fs.interface.uniforms}
        assert_same(*both(fs, inputs, uniforms, builtins=builtins, count=len(fragments.x),
                          quads=fragments.helper is not None))
        ran += 1
    assert ALL or ran == 2, f"{vs.engine_reason}; {fs.engine_reason}"          # the sample's shaders all compile
    if not ran:
        pytest.skip(f"{vs.engine_reason}; {fs.engine_reason}")


def test_the_samples_are_in_the_corpora():
    """A renamed corpus case must not silently leave the sample."""
    for wanted, cases in ((GLSL_SAMPLE, GLSL_CASES), (LANGUAGE_SAMPLE, LANGUAGE_CASES)):
        for w in wanted:
            assert any(w in getattr(c, "id", c.name) for c in cases), w


# --- random expressions ------------------------------------------------------------------------

SPECIAL = [0.0, -0.0, 1e-40, -1e-40, 1e-45, 3.4e38, -3.4e38, float("inf"), float("-inf"), float("nan"), 1.0, -1.0,
           0.5, 2.0 ** 24, 1e30]
floats = st.one_of(st.sampled_from(SPECIAL), st.floats(width=32, allow_nan=True, allow_infinity=True))
_LEAVES = ("a", "b", "c", "a.x", "b.y", "c.z", "1.5", "-0.0", "3e38")
_UNARY = ("abs", "floor", "ceil", "fract", "sqrt", "inversesqrt", "sign", "exp", "exp2", "log", "log2", "sin", "cos",
          "trunc", "round", "normalize", "-", "roundEven")
_BINARY = ("+", "-", "*", "/", "min", "max", "pow", "mod", "step", "atan", "distance_v", "dot_v", "cross_v",
           "reflect")


def _expression() -> st.SearchStrategy[str]:
    def extend(inner):
        unary = st.tuples(st.sampled_from(_UNARY), inner).map(
            lambda t: f"(-{t[1]})" if t[0] == "-" else f"{t[0]}({t[1]})")
        binary = st.tuples(st.sampled_from(_BINARY), inner, inner).map(_binary)
        ternary = st.tuples(st.sampled_from(("clamp", "mix", "smoothstep", "fma", "select")), inner, inner,
                            inner).map(_ternary)
        return st.one_of(unary, binary, ternary)
    return st.recursive(st.sampled_from(_LEAVES).map(lambda leaf: f"vec3({leaf})"), extend, max_leaves=8)


def _binary(t) -> str:
    op, x, y = t
    if op in "+-*/":
        return f"({x} {op} {y})"
    if op.endswith("_v"):
        return f"vec3({op[:-2]}({x}, {y}))"
    return f"{op}({x}, {y})"


def _ternary(t) -> str:
    op, x, y, z = t
    if op == "select":
        return f"(({x}).x < ({y}).y ? {y} : {z})"
    return f"{op}({x}, {y}, {z})"


@given(expressions=st.lists(_expression(), min_size=4, max_size=4),
       values=st.lists(floats, min_size=9 * 16, max_size=9 * 16))
@settings(max_examples=EXAMPLES, deadline=None, derandomize="PIPELINE_FUZZ_EXAMPLES" not in os.environ,
          phases=(Phase.explicit, Phase.reuse, Phase.generate))      # shrinking would compile hundreds of kernels
def test_random_expressions_give_the_executors_bits(expressions, values):
    outs = "".join(f"out vec3 r{k};\n" for k in range(len(expressions)))
    body = "".join(f"    r{k} = {e};\n" for k, e in enumerate(expressions))
    source = (f"#version 400 core\nin vec3 a;\nin vec3 b;\nin vec3 c;\n{outs}void main() {{\n{body}"
              "    gl_Position = vec4(a, 1.0);\n}\n")
    shader = compile_shader(source, "vertex")
    v = np.array(values, np.float32).reshape(3, 16, 3)
    assert_same(*both(shader, {"a": v[0], "b": v[1], "c": v[2]}, {}))


# --- generated source from ids and types only ----------------------------------------------------------

BENIGN = """#version 330 core
#extension GL_GOOGLE_cpp_style_line_directive : require
#line 1 "lit.frag"
in vec3 alpha;
uniform float beta[4];
uniform int gamma;
uniform sampler2D iota;
out vec4 delta;
float epsilon(float zeta) { return zeta * 2.0; }
void main() {
    float eta = 0.0;
    for (int theta = 0; theta < gamma; theta++) eta += epsilon(beta[theta & 3]) + alpha.x;
    vec4 kappa = texture(iota, alpha.xy);
    delta = vec4(eta, alpha.yz, 1.0) + kappa * eta;
}
"""
# The same program with every name one the kernel's source could collide with or be broken by.
HOSTILE_NAMES = {"alpha": "kernel", "beta": "np", "gamma": "jmp", "delta": "o0", "epsilon": "__import__",
                 "zeta": "F32", "eta": "i", "theta": "disc", "iota": "P0", "kappa": "R"}


def _hostile(text: str) -> str:
    for benign, hostile in HOSTILE_NAMES.items():
        text = re.sub(rf"\b{benign}\b", hostile, text)
    return text.replace('"lit.frag"', '"x\'); __import__(\'os\').system(\'false\') #.frag"')


def test_generated_source_holds_no_name_or_file_name_of_the_shader():
    benign = Shader(GLSLSource(BENIGN, "benign.frag"), "fragment", compile_shader(BENIGN, "fragment").spirv)
    hostile_text = _hostile(BENIGN)
    spirv = compile_shader(hostile_text, "fragment").spirv
    hostile = Shader(GLSLSource(hostile_text, "x\"\n__import__('os').system('false')#.frag"), "fragment", spirv)
    assert hostile.engine == "compiled", hostile.engine_reason
    # Built from ids and types only: the same source whatever the names.
    assert hostile.kernel.plan.source == benign.kernel.plan.source
    assert "__import__" not in hostile.kernel.plan.source and "os" not in re.findall(r"\w+", hostile.kernel.plan.source)
    n = 8
    rng = np.random.default_rng(0)
    inputs = {"kernel": rng.uniform(-1, 1, (n, 3)).astype(np.float32)}
    uniforms = {"np": rng.uniform(-1, 1, 4).astype(np.float32), "jmp": 6,
                "P0": Texture(rng.integers(0, 256, (4, 4, 4), dtype=np.uint8), min_filter="linear")}
    a, b = both(hostile, inputs, uniforms, builtins={})
    assert_same(a, b)
    assert np.all(np.isfinite(b["o0"]))


# --- the disk cache ---------------------------------------------------------------------------------

def test_kernels_are_cached_by_their_source_and_the_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("PIPELINE_KERNEL_CACHE", str(tmp_path))
    monkeypatch.setattr(kernels, "_LOADED", {})            # not the one this process loaded already
    shader = compile_shader(shader_path("lecture_better.vert"), "vertex")
    assert shader.engine == "compiled"
    key = shader.kernel.key
    assert key == kernels.kernel_key(shader.kernel.plan.source)
    assert key == compile_shader(shader_path("lecture_better.vert"), "vertex").kernel.key    # glslang run again
    assert key != compile_shader(shader_path("better.vert"), "vertex").kernel.key
    shader.run({"vPosition": np.ones((4, 4), np.float32)}, {"mM": np.eye(4), "mV": np.eye(4), "mP": np.eye(4)},
               engine="compiled")
    assert (tmp_path / f"kernel_{key}.py").exists()
    assert list(tmp_path.rglob("*.nbi")), "Numba wrote no cache index beside the kernel"


def test_kernels_are_cached_in_the_users_cache_unless_told_where(tmp_path, monkeypatch):
    """Without PIPELINE_KERNEL_CACHE a kernel goes to $XDG_CACHE_HOME/pipeline/shaders, else to
    ~/.cache/pipeline/shaders (the README's place)."""
    monkeypatch.delenv("PIPELINE_KERNEL_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setattr(kernels, "_LOADED", {})
    shader = _fragment("o = vec4(uv, 0.5, 1.0);")
    shader.run({"uv": np.ones((4, 2), np.float32)}, engine="compiled")
    assert shader.engine == "compiled", shader.engine_reason
    assert (tmp_path / "xdg" / "pipeline" / "shaders" / f"kernel_{shader.kernel.key}.py").exists()
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert kernels.cache_folder() == tmp_path / "home" / ".cache" / "pipeline" / "shaders"


# --- fallbacks, one per reason ----------------------------------------------------------------------

def _fragment(body: str, decl: str = "", version: str = "330") -> Shader:
    return compile_shader(f"#version {version} core\nin vec2 uv;\n{decl}\nout vec4 o;\nvoid main() {{\n{body}\n}}\n",
                          "fragment")


@pytest.mark.parametrize("decl, body, reason", [
    ("", "vec2 w = uv * 2.0; if (uv.x > 0.5) w = vec2(dFdx(w.x)); o = vec4(w, fwidth(uv));",
     "a derivative of a value not computed from inputs and uniforms alone inside a selection on varying values not "
     "compiled"),
    ("uniform int k;", "float a[300]; a[k] = 1.0; o = vec4(a[k + 1]);",
     "dynamic indexing into a local array of 300 components not compiled"),
    ("", "o = vec4(determinant(mat2(uv, uv.yx)));", "GLSL.std.450 Determinant not compiled"),
    ("", "o = vec4(unpackHalf2x16(uint(uv.x)), 0.0, 1.0);", "GLSL.std.450 UnpackHalf2x16 not compiled"),
])
def test_a_shader_the_kernel_cannot_run_falls_back_with_its_reason(decl, body, reason):
    shader = _fragment(body, decl, "420")
    assert (shader.engine, shader.engine_reason) == ("numpy", reason)


def test_without_numba_every_shader_runs_on_the_executor(monkeypatch):
    monkeypatch.setattr(kernels, "available", lambda: False)
    shader = _fragment("o = vec4(uv, 0.0, 1.0);")
    assert (shader.engine, shader.engine_reason) == ("numpy", "Numba is not installed")
    out = shader.run({"uv": np.zeros((4, 2), np.float32)}, engine="compiled")
    assert out["o"].shape == (4, 4)


def test_in_a_process_without_numba_every_shader_runs_on_the_executor_with_the_reason():
    """Numba missing for real (not importable at all; the test above only says so): planning a kernel must not
    import it (the compiler's modules take Numba's tables), and the draw keeps the NumPy engine."""
    code = """import sys
sys.modules["numba"] = None             # an import of numba fails; importlib.util.find_spec("numba") is None
import numpy as np
import pipeline as pl
from pipeline.glsl import compile_shader
shader = compile_shader("#version 330 core\\nin vec2 uv;\\nout vec4 o;\\nvoid main() { o = vec4(uv, 0.0, 1.0); }\\n",
                        "fragment")
print(shader.engine, "|", shader.engine_reason, "|", shader.run({"uv": np.ones((4, 2), np.float32)},
                                                              engine="compiled")["o"][0].tolist())
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "numpy | Numba is not installed | [1.0, 1.0, 0.0, 1.0]"


def test_a_kernel_numba_refuses_falls_back_with_the_reason_and_the_executors_answer(monkeypatch):
    def refuse(self):
        raise TypeError("refused\nmore")
    monkeypatch.setattr(kernels.CompiledShader, "functions", refuse)
    shader = _fragment("o = vec4(uv, 0.0, 1.0);")
    inputs = {"uv": np.arange(8, dtype=np.float32).reshape(4, 2)}
    out = shader.run(inputs, engine="compiled")
    assert (shader.engine, shader.engine_reason) == ("numpy", "the kernel did not compile (TypeError: refused)")
    assert_same(shader.run(inputs), out)


LOOP = "float s = 0.0; for (int j = 0; j < n; j++) s += uv.x; o = vec4(s);"


def test_a_loop_past_the_watchdog_stops_as_on_the_executor():
    shader = _fragment(LOOP, "uniform int n;")
    inputs = {"uv": np.ones((8, 2), np.float32)}
    for engine in ("numpy", "compiled"):
        with pytest.raises(ShaderTimeout, match="after 100 loop passes"):
            shader.run(inputs, {"n": 1000}, watchdog=Watchdog(iterations=100), engine=engine)


def test_loop_passes_count_against_the_watchdog_as_on_the_executor():
    shader = _fragment(LOOP, "uniform int n;")
    inputs = {"uv": np.ones((8, 2), np.float32)}
    counted = []
    for engine in ("numpy", "compiled"):
        with budget(Watchdog(iterations=1000)) as b:
            shader.run(inputs, {"n": 40}, engine=engine)
            counted.append(b.passes)
    assert counted[0] == counted[1] == 40


NESTED = "float s = 0.0; for (int j = 0; j < n; j++) for (int k = 0; k < n; k++) s += uv.x; o = vec4(s);"


def test_nested_loops_past_the_watchdog_stop_as_on_the_executor():
    """Two loops each within the budget, their passes together past it (10 outer, 10 inner each time, against
    50): the kernel counts the inner loop's passes times the outer loop's."""
    shader = _fragment(NESTED, "uniform int n;")
    inputs = {"uv": np.ones((8, 2), np.float32)}
    for engine in ("numpy", "compiled"):
        with pytest.raises(ShaderTimeout, match="after 50 loop passes"):
            shader.run(inputs, {"n": 10}, watchdog=Watchdog(iterations=50), engine=engine)
    assert_same(*both(shader, inputs, {"n": 10}, watchdog=Watchdog(iterations=200)))


DERIVATIVES = """#version 450 core
in vec2 uv;
in vec3 c;
uniform float k;
out vec4 o;
void main() {
    float f = 0.0;
    if (uv.x > 0.2) f = dFdy(length(uv * k + c.xy) + c.z);   // in a branch: the quad's other lanes all the same
    for (int j = 0; j < 3; j++) f += fwidth(sin(uv.y * 3.0) + k);
    o = vec4(dFdx(uv * k + c.xy), f, dFdxFine(k * 2.0) + dFdyCoarse(c.x));
}
"""


@pytest.mark.parametrize("quads", [True, False])
def test_derivatives_in_quads_and_outside_them_are_the_executors(quads):
    shader = compile_shader(DERIVATIVES, "fragment")
    rng = np.random.default_rng(3)
    inputs = {"uv": rng.uniform(-1, 1, (32, 2)).astype(np.float32), "c": rng.uniform(-1, 1, (32, 3)).astype(np.float32)}
    inputs["uv"][5], inputs["c"][9] = np.inf, np.nan
    numpy_out, compiled_out = both(shader, inputs, {"k": 1.5}, quads=quads)
    assert_same(numpy_out, compiled_out)
    assert (compiled_out["o"][:, 0] != 0).any() == quads


AFTER_A_LOOKUP = """#version 330 core
in vec2 uv;
uniform sampler2D t;
out vec4 o;
void main() {
    vec4 s = texture(t, uv);
    float v = s.r * uv.x * 1000.3 + uv.y;
    o = vec4(fwidth(v), dFdx(v * uv.y), dFdy(s.g + uv.x), fwidth(s.b * uv.y));
}
"""


def test_derivatives_of_values_computed_after_a_lookup_give_the_executors_bits():
    """A derivative of a value the kernel computed from a lookup's result is a split of its own: the executor's
    handler takes the operands as the float32 values they are (fwidth's sum rounded from float64 differs in
    about one lane in six)."""
    shader = compile_shader(AFTER_A_LOOKUP, "fragment")
    assert [s.instruction.name for s in shader.kernel.plan.splits] == [
        "OpImageSampleImplicitLod", "OpFwidth", "OpDPdx", "OpDPdy", "OpFwidth"]
    rng = np.random.default_rng(4)
    tex = Texture(rng.integers(0, 256, (16, 16, 4), dtype=np.uint8), mipmaps="generate",
                  min_filter="linear_mipmap_linear")
    inputs = {"uv": rng.uniform(-2, 2, (1024, 2)).astype(np.float32)}
    assert_same(*both(shader, inputs, {"t": tex}, quads=True))


def test_a_vector_built_in_left_at_its_default_is_every_invocations_on_the_kernel():
    """gl_SamplePosition not given is GL's (0.5, 0.5), one row for every invocation: the kernel reads it for each."""
    shader = compile_shader("#version 400 core\nin vec2 uv;\nout vec4 o;\n"
                            "void main() { o = vec4(uv * gl_SamplePosition, gl_FragCoord.xy); }\n", "fragment")
    rng = np.random.default_rng(11)
    inputs = {"uv": rng.uniform(-4, 4, (8, 2)).astype(np.float32)}
    builtins = {"gl_FragCoord": rng.uniform(0, 64, (8, 4)).astype(np.float32)}
    numpy_out, compiled_out = both(shader, inputs, {}, builtins=builtins)
    assert_same(numpy_out, compiled_out)
    np.testing.assert_array_equal(compiled_out["o"][:, :2], inputs["uv"] * np.float32(0.5))


def test_unknown_engine_is_refused():
    from pipeline.errors import InputError

    with pytest.raises(InputError, match="engine must be one of numpy, compiled"):
        _fragment("o = vec4(1.0);").run({"uv": np.zeros((4, 2), np.float32)}, engine="llvm")


# --- in the draw ----------------------------------------------------------------------------------

def test_a_draw_on_the_compiled_engine_shades_with_the_kernels_and_gives_the_same_pixels(monkeypatch):
    from pipeline import transforms as tf

    monkeypatch.setenv("PIPELINE_SHADER_ENGINE", "compiled")      # a small draw: kernels only when asked

    program = Program(shader_path("better.vert"), shader_path("phong.frag"))
    rng = np.random.default_rng(7)
    n = 30
    attributes = {"vPosition": np.c_[rng.uniform(-1, 1, (n, 3)), np.ones(n)].astype(np.float32),
                  "vNormal": rng.normal(size=(n, 3)).astype(np.float32),
                  "vColor": rng.random((n, 3)).astype(np.float32), "vTexCoord": rng.random((n, 2)).astype(np.float32)}
    uniforms = {**make_uniforms(program.fragment, rng), "mM": tf.rotate([0, 1, 0], 20), "mV": np.eye(4),
                "mP": np.eye(4), "mN": np.eye(3), "shininess": np.float32(12)}
    images = []
    for engine in ("numpy", "compiled"):
        fb = Framebuffer(96, 64)
        trace = draw(fb, program, attributes, uniforms, state=RenderState(cull="none"), engine=engine)
        assert trace.chain.shader_engine == engine, trace.chain.shader_engine_reason
        images.append((fb.color.copy(), fb.depth.copy()))
    assert program.vertex.engine == program.fragment.engine == "compiled"
    np.testing.assert_array_equal(images[0][0], images[1][0])
    np.testing.assert_array_equal(images[0][1].view(np.uint32), images[1][1].view(np.uint32))
    assert (images[1][0] != images[1][0][0, 0]).any()


def test_pipeline_info_names_the_bundled_shaders_engines(capsys, monkeypatch):
    from pipeline.cli import main

    monkeypatch.setenv("PIPELINE_ENGINE", "compiled")
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "phong.frag" in out.split("on the executor")[0] and "textured.frag" in out.split("on the executor")[0]
    assert "on the executor: none" in out
