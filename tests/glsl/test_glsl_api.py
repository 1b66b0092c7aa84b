"""compile_shader and Shader: interface, matrix convention, errors, trace."""

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.glsl import ShaderCompileError, UnsupportedInstruction, compile_shader
from pipeline.glsl.executor.watchdog import ShaderTimeout, Watchdog
from pipeline.reference.shaders import run_vertex_shader

MVP = "in vec4 p;\nuniform mat4 m;\nout vec4 col0;\nvoid main() {\n    col0 = m * vec4(1.0, 0.0, 0.0, 0.0);\n    gl_Position = m * p;\n}\n"


def test_matrix_uniform_is_written_as_on_paper():
    """m[row, col] in NumPy is m[col][row] in GLSL: the shader sees the matrix as written."""
    m = np.arange(16, dtype=np.float32).reshape(4, 4)      # not symmetric
    shader = compile_shader(MVP, "vertex")
    p = np.array([[1.0, 2.0, 3.0, 1.0]], dtype=np.float32)
    ours = shader.run({"p": p}, {"m": m})
    np.testing.assert_array_equal(ours["col0"][0], m[:, 0])          # m * e_x is the first column
    np.testing.assert_array_equal(ours["gl_Position"][0], m @ p[0])
    ref = run_vertex_shader(shader, {"p": p}, {"m": m})              # moderngl gets m.T.tobytes()
    np.testing.assert_array_equal(ref["col0"], ours["col0"])
    np.testing.assert_array_equal(ref["gl_Position"], ours["gl_Position"])


def test_interface_lists_names_types_locations():
    shader = compile_shader("in vec3 a;\nin float b;\nflat out int k;\nout vec2 t;\n"
                            "struct L { vec3 c; float w; };\nuniform L lights[2];\nuniform mat3 n;\n"
                            "void main() { k = 1; t = vec2(b) + lights[1].c.xy * lights[0].w + (n * a).xy;"
                            " gl_Position = vec4(a, 1.0); }", "vertex")
    i = shader.interface
    assert (i.inputs["a"].glsl_type, i.inputs["a"].shape) == ("vec3", (3,))
    assert i.inputs["gl_VertexID"].builtin == "gl_VertexID"
    assert i.outputs["k"].interpolation == "flat" and i.outputs["k"].dtype == np.int32
    assert i.outputs["gl_Position"].builtin == "gl_Position"
    assert set(i.uniforms) == {"lights[0].c", "lights[0].w", "lights[1].c", "lights[1].w", "n"}
    assert i.uniforms["n"].shape == (3, 3)
    assert {i.inputs["a"].location, i.inputs["b"].location} == {0, 1}


def test_compile_error_names_file_and_line(tmp_path):
    path = tmp_path / "broken.frag"
    path.write_text("out vec4 c;\nvoid main() {\n    c = vec4(1.0);\n    c.x = undefined_thing;\n}\n")
    with pytest.raises(ShaderCompileError, match=r"broken\.frag:4: 'undefined_thing' : undeclared identifier") as err:
        compile_shader(path, "fragment")
    assert err.value.line == 4 and err.value.file == str(path)
    assert "ERROR" in err.value.log


def test_compile_error_from_a_string_and_with_version():
    with pytest.raises(ShaderCompileError, match=r"<string>:3: .*syntax error"):
        compile_shader("#version 330 core\nvoid main() {\n    float x = ;\n}\n", "vertex")


def test_missing_input_uniform_and_unknown_names():
    shader = compile_shader(MVP, "vertex")
    p = np.zeros((2, 4), np.float32)
    # As in GL, a vertex input given no array reads the current value (0, 0, 0, 1).
    np.testing.assert_array_equal(shader.run({}, {"m": 2 * np.eye(4)}, count=2)["gl_Position"], [[0, 0, 0, 2]] * 2)
    fragment = compile_shader("in vec4 v;\nout vec4 c;\nvoid main() { c = v; }", "fragment")
    with pytest.raises(ValueError, match=r"input 'v' \(vec4\) is not given"):
        fragment.run({}, {}, count=2)
    with pytest.raises(ValueError, match=r"uniform 'm' \(mat4\) is not given"):
        shader.run({"p": p}, {})
    with pytest.raises(ValueError, match=r"no uniform named 'mvp'; the shader's uniforms are \['m'\]"):
        shader.run({"p": p}, {"m": np.eye(4), "mvp": np.eye(4)})
    with pytest.raises(ValueError, match=r"no input named 'q'"):
        shader.run({"p": p, "q": p}, {"m": np.eye(4)})
    with pytest.raises(ValueError, match=r"input 'p' is vec4 and must have shape \(2, 4\), got shape \(2, 3\)"):
        shader.run({"p": np.zeros((2, 3))}, {"m": np.eye(4)})
    with pytest.raises(ValueError, match=r"uniform 'm' is mat4 and must have shape .*\(m\[row, col\]\)"):
        shader.run({"p": p}, {"m": np.eye(3)})


def test_fragment_shader_needs_frag_coord_when_it_reads_it():
    shader = compile_shader("out vec4 c;\nvoid main() { c = gl_FragCoord; }", "fragment")
    with pytest.raises(ValueError, match=r"built-in 'gl_FragCoord' \(vec4\) is read by the shader but not given"):
        shader.run(count=4)
    coords = np.arange(16, dtype=np.float32).reshape(4, 4)
    np.testing.assert_array_equal(shader.run(builtins={"gl_FragCoord": coords})["c"], coords)


def test_unsupported_instruction_names_opcode_and_line():
    src = ("#version 400 core\nin vec2 uv;\nout vec4 c;\nvoid main() {\n    c = vec4(uv, 0.0, 1.0);\n"
           "    c.x = interpolateAtOffset(uv, vec2(0.25)).x;\n}\n")
    with pytest.raises(UnsupportedInstruction, match=r"<string>:6: GLSL.std.450 InterpolateAtOffset is not supported"):
        compile_shader(src, "fragment").run({"uv": np.zeros((1, 2), np.float32)}, {})


def test_trace_follows_one_invocation():
    src = ("in float a;\nout float r;\nvoid main() {\n    float acc = 0.0;\n"
           "    for (int k = 0; k < 3; k++) {\n        if (a > float(k)) acc += a;\n    }\n"
           "    r = acc;\n    gl_Position = vec4(0.0);\n}\n")
    shader = compile_shader(src, "vertex")
    a = np.array([0.5, 2.5], np.float32)
    steps = shader.trace({"a": a}, {}, invocation=1)
    lines = [s.line for s in steps]
    assert lines[0] == 4 and 8 in lines
    assert lines.count(6) == 3                     # a = 2.5 > k for k = 0, 1, 2: the if body each time
    final = steps[-1].variables
    assert final["acc"] == pytest.approx(7.5) and final["r"] == pytest.approx(7.5)
    assert final["gl_Position"] == [0.0, 0.0, 0.0, 0.0]
    first = shader.trace({"a": a}, {}, invocation=0)
    assert first[-1].variables["r"] == pytest.approx(0.5)
    assert "acc=" in str(steps[-1]) and "r = acc;" in str(steps[-2]) + str(steps[-1])
    with pytest.raises(ValueError, match=r"invocation must be in \[0, 2\), got 5"):
        shader.trace({"a": a}, {}, invocation=5)


def test_zero_invocations_run_and_return_empty_outputs():
    shader = compile_shader("in vec3 n;\nout vec4 c;\nvoid main() { c = vec4(normalize(n) * 0.5 + 0.5, 1.0); }",
                            "fragment")
    out = shader.run({"n": np.zeros((0, 3), np.float32)})
    assert out["c"].shape == (0, 4)


def test_spec_constants_take_their_default_value():
    """layout(constant_id) (SPIR-V only, so GLSL 4.50) runs with the default, as a plain const does on llvmpipe."""
    spec = ("#version 450\nlayout(constant_id = 3) const int K = 5;\nlayout(constant_id = 4) const float S = 0.25;\n"
            "layout(location = 0) in float a;\nlayout(location = 0) out float r;\n"
            "void main() { r = a * float(K) + S; gl_Position = vec4(0.0); }")
    plain = "in float a;\nout float r;\nvoid main() { r = a * float(5) + 0.25; gl_Position = vec4(0.0); }"
    a = np.linspace(-3, 3, 13, dtype=np.float32)
    ours = compile_shader(spec, "vertex").run({"a": a})["r"]
    reference = run_vertex_shader(compile_shader(plain, "vertex"), {"a": a}, {})["r"]
    np.testing.assert_array_equal(ours, reference)


def test_trace_shows_what_it_was_given_and_each_lines_computed_values():
    import pipeline as pl
    from pipeline import transforms as tf

    vs = compile_shader(pl.shader_path("better.vert"), "vertex")
    positions = np.array([[0, 0, 0, 1], [1, 2, 3, 1]], np.float32)
    uniforms = {"mM": tf.translate(1, 0, 0), "mV": tf.translate(0, 0, -5), "mP": np.diag([2.0, 2, 1, 1]),
                "mN": np.eye(3)}
    trace = vs.trace({"vPosition": positions}, uniforms, invocation=1)
    text = str(trace)
    assert text.splitlines()[:3] == ["invocation 1", "  in      vPosition = (1, 2, 3, 1)",
                                     "  uniform mM = columns ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (1, 0, 0, 1))"]
    last = trace[-1]
    assert last.source.strip() == "gl_Position = mP * (mV * world);"
    assert dict(last.computed) == {"mV * world": [2.0, 2.0, -2.0, 1.0], "mP * (mV * world)": [4.0, 4.0, -2.0, 1.0]}
    assert "        mP * (mV * world) = (4, 4, -2, 1)" in text
    fs = compile_shader("in float x;\nout vec4 c;\nvoid main() { c = vec4(1.0 / (1.0 + x * x)); }", "fragment")
    step, = fs.trace({"x": np.array([2.0], np.float32)}, {})
    assert [t for t, _ in step.computed][:3] == ["x * x", "1.0 + (x * x)", "1.0 / (1.0 + (x * x))"]
    assert dict(step.computed)["1.0 / (1.0 + (x * x))"] == pytest.approx(0.2)


LONG_LOOP = ("in float k;\nuniform int n;\nout vec4 c;\nvoid main() {\n    float s = 0.0;\n"
             "    for (int i = 0; i < n; i++) {\n        s += float(i) * k;\n    }\n    c = vec4(s);\n}\n")


def test_trace_stops_at_its_watchdog_with_the_draws_named_timeout():
    """Shader.trace takes watchdog= as draw and run do: a loop of 200k passes stops at it with ShaderTimeout
    (a PipelineError naming the loop's line), by passes or by seconds."""
    shader = compile_shader(LONG_LOOP, "fragment")
    with pytest.raises(ShaderTimeout, match=r"<string>:6: this loop was still running in invocation 0 after "
                                            r"1,000 loop passes: stopped by the watchdog"):
        shader.trace({"k": [0.5]}, {"n": 200_000}, watchdog=Watchdog(iterations=1_000))
    with pytest.raises(ShaderTimeout, match=r"after 0.2 s: stopped by the watchdog"):
        shader.trace({"k": [0.5]}, {"n": 200_000}, watchdog=Watchdog(seconds=0.2))
    with pytest.raises(InputError, match="watchdog must be a Watchdog, got 5"):
        shader.trace({"k": [0.5]}, {"n": 3}, watchdog=5)


def test_a_loops_trace_shows_each_pass_as_the_first_one_shows_it():
    """Each instruction's text is made once per trace: every pass of the loop names its values the same,
    and the values are those of Python's float32 arithmetic."""
    steps = compile_shader(LONG_LOOP, "fragment").trace({"k": [0.5]}, {"n": 40}, watchdog=Watchdog(iterations=41))
    body = [s for s in steps if s.line == 7]
    assert len(body) == 40
    assert {tuple(t for t, _ in s.computed) for s in body} == {("float(i)", "float(i) * k", "s + (float(i) * k)")}
    s = np.float32(0)
    for i, step in enumerate(body):
        s = np.float32(s + np.float32(i) * np.float32(0.5))
        assert dict(step.computed)["s + (float(i) * k)"] == s and step.variables["s"] == s
    assert steps[-1].variables["c"] == [float(s)] * 4
