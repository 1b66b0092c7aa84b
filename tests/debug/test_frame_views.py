"""Whole-frame views of a fragment shader (pipeline.debug.frame_views) and the watch language under them,
checked against the draw's own records and independent NumPy counts."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import pipeline as pl
from pipeline.debug.frame_views import MASKED, frame_view, heat_map, where
from pipeline.gl.draw import DrawCall
from pipeline.glsl import compile_shader
from pipeline.glsl.observers.watch import FUNCTIONS, WatchError, parse_watch

VERTEX = """#version 330 core
in vec4 position;
in vec3 shade_in;
out vec3 shade;
void main() { gl_Position = position; shade = shade_in; }
"""
FRAGMENT = """#version 330 core
in vec3 shade;
out vec4 color;
float bump(float x) {
    return x * x;
}
void main() {
    vec3 s = shade * 2.0;
    float total = 0.0;
    for (int i = 0; i < int(s.x * 3.0); i++) {
        total += bump(s.y);
    }
    if (s.z > 1.5) discard;
    color = vec4(s, total);
}
"""


@pytest.fixture(scope="module")
def drawn():
    rng = np.random.default_rng(4)
    position = np.array([[-0.9, -0.9, 0.1, 1], [0.9, -0.8, 0.5, 1.5], [-0.7, 0.9, 0.3, 0.8],
                         [0.8, 0.7, -0.2, 1.2], [-0.2, -0.5, 0.0, 1.0], [0.5, 0.95, 0.9, 1.0]], np.float32)
    attributes = {"position": position, "shade_in": rng.uniform(0, 1, (6, 3)).astype(np.float32)}
    call = DrawCall(pl.Program(VERTEX, FRAGMENT), attributes, {}, np.array([0, 1, 2, 2, 1, 3, 4, 5, 1]),
                    state=pl.RenderState(depth_test="less"))
    fb = pl.Framebuffer(40, 30)
    fb.clear()
    return call, call.run(fb, trace=True)


def _last_fragment_per_pixel(trace, values_of):
    """Per pixel, the value of the last shaded fragment in draw order (an independent walk of the trace)."""
    h, w = trace.before[1].shape
    out, hit = {}, np.zeros((h, w), bool)
    for shaded in trace.shaded_fragments:
        f = shaded.fragments
        values = values_of(f, shaded)
        for i in range(len(f.x)):
            out[(int(f.y[i]), int(f.x[i]))] = values[i]
            hit[f.y[i], f.x[i]] = True
    return out, hit


def test_a_view_of_a_varying_is_the_interpolated_varying(drawn):
    call, trace = drawn
    view = frame_view(call, trace, "shade", line=8)
    expected, hit = _last_fragment_per_pixel(trace, lambda f, s: f.varyings["shade"])
    assert (view.reached == hit).all() and view.count == sum(len(s.fragments.x) for s in trace.shaded_fragments)
    for (y, x), value in expected.items():
        assert np.array_equal(view.values[y, x], value)
    assert view.image().shape == (30, 40, 4)


def test_a_view_after_a_loop_and_before_a_discard(drawn):
    call, trace = drawn
    total = frame_view(call, trace, "total", line=13)             # the if: after the loop
    expected, hit = _last_fragment_per_pixel(trace, lambda f, s: np.array(
        [np.float32(sum(np.float32(np.float32(2) * y) ** 2 for _ in range(int(np.float32(2) * x * np.float32(3)))))
         for x, y in f.varyings["shade"][:, :2]], np.float32))
    assert (total.reached == hit).all()
    for (y, x), value in expected.items():
        assert total.values[y, x] == pytest.approx(value, rel=1e-5)
    after = frame_view(call, trace, "color.a", line=14)           # only fragments that did not discard get here
    kept = sum(int((~s.discarded).sum()) for s in trace.shaded_fragments)
    assert after.count == kept < total.count


def test_a_global_breakpoint_counts_what_numpy_counts(drawn):
    call, trace = drawn
    met = where(call, trace, "s.x > 1.0 && s.y < 1.2", line=9)
    shade = np.concatenate([s.fragments.varyings["shade"] for s in trace.shaded_fragments]) * np.float32(2)
    assert met.count == int(((shade[:, 0] > 1.0) & (shade[:, 1] < 1.2)).sum()) > 0
    assert met.values.dtype == bool and (met.values <= met.reached).all()
    with pytest.raises(pl.PipelineError, match="not a condition"):
        where(call, trace, "s.x", line=9)


def test_the_heat_map_counts_lines_and_instructions(drawn):
    call, trace = drawn
    heat = heat_map(call, trace)
    fragments = sum(len(s.fragments.x) for s in trace.shaded_fragments)
    kept = sum(int((~s.discarded).sum()) for s in trace.shaded_fragments)
    assert heat.lines[8] == fragments and heat.lines[14] == kept
    covered = np.zeros(trace.before[1].shape, bool)
    for s in trace.shaded_fragments:
        covered[s.fragments.y, s.fragments.x] = True
    assert ((heat.instructions > 0) == covered).all()
    assert "total += bump(s.y);" in heat.table() and heat.image().shape == (30, 40, 4)
    # A pixel's lines: main's straight lines, the loop's per iteration once, f's lines when it ran.
    assert heat.lines_run[covered].min() >= 4 and heat.image("lines").shape == (30, 40, 4)
    one = np.argwhere(covered)[0]
    assert heat.instructions[tuple(one)] > heat.lines_run[tuple(one)]


def test_a_view_runs_the_quads_of_a_textured_draw():
    """dFdx in a view is the draw's (the quads are rerun), helpers never counted as fragments."""
    fragment = ("#version 330 core\nin vec3 shade;\nout vec4 color;\nvoid main() {\n"
                "    vec3 d = dFdx(shade);\n    color = vec4(d * 10.0, 1.0);\n}\n")
    position = np.array([[-0.9, -0.9, 0, 1], [0.9, -0.8, 0, 1], [-0.7, 0.9, 0, 1]], np.float32)
    shade = np.array([[0, 0, 0], [1, 0.5, 0], [0, 1, 1]], np.float32)
    call = DrawCall(pl.Program(VERTEX, fragment), {"position": position, "shade_in": shade}, {})
    trace = call.run(pl.Framebuffer(32, 24), trace=True)
    view = frame_view(call, trace, "d", line=5)
    f = trace.shaded_fragments[0].fragments
    live = ~f.helper
    assert view.count == int(live.sum())
    q = f.varyings["shade"].reshape(-1, 4, 3)
    ddx = np.stack([q[:, 1] - q[:, 0], q[:, 1] - q[:, 0], q[:, 3] - q[:, 2], q[:, 3] - q[:, 2]], 1).reshape(-1, 3)
    assert np.array_equal(view.values[f.y[live], f.x[live]], ddx[live])


@pytest.mark.parametrize("text, message", [
    ("a +", "ends too soon"), ("a $ b", r"cannot read '\$' at column 3"), ("(a", r"'\)' expected"),
    ("frob(a)", "no function 'frob'"), ("a.foo", r"\.foo is not a swizzle"), ("a.w", r"\.w of a value with 3 component"), ("", "a watch expression is needed")])
def test_watches_that_do_not_parse_say_where(text, message):
    with pytest.raises(WatchError, match=message):
        parse_watch(text).evaluate({"a": np.zeros((2, 3))})


def test_watches_follow_glsl_precedence_and_swizzles():
    v = {"v": np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]), "k": np.array([1, 2])}
    assert parse_watch("v.zy[1] + 2 * v.x").evaluate(v).tolist() == [4.0, 13.0]
    assert parse_watch("v.x < 2.0 || k == 2 && false").evaluate(v).tolist() == [True, False]
    assert parse_watch("max(v.x, k) - -1").evaluate(v).tolist() == [2.0, 5.0]
    assert parse_watch("v[k]").evaluate(v).tolist() == [2.0, 6.0]


# Watches written as GLSL writes them (a watch's % is GLSL's mod()), each one the GLSL expression of its value.
GLSL_OF_WATCH = {
    "abs(b.x)": None, "min(a.x, b.y)": None, "max(a.x, b.y)": None, "floor(b.z)": None, "ceil(b.z)": None,
    "fract(b.w)": None, "sqrt(a.y)": None, "pow(a.x, b.x)": None, "sin(b.y)": None, "cos(b.y)": None,
    "exp(b.x)": None, "log(a.z)": None, "length(b.xyz)": None, "clamp(b.x, -1.0, 0.5)": None,
    "dot(a.xyz, b.xyz)": None, "normalize(b.xyz)[1]": None, "mix(a.x, b.x, 0.25)": None, "step(0.5, b.x)": None,
    "b.x % b.y": "mod(b.x, b.y)", "-b.x % a.y": "mod(-b.x, a.y)",
    "a.x + b.y * b.z": None, "a.x - b.y - b.z": None, "a.x / b.y / a.z": None, "-b.x * -b.y + +a.w": None,
    "a.r + a.g * a.b - a.a": None, "a.s + a.t * a.p - a.q": None, "b.zy[1]": None,
    "b.x < b.y == b.z < b.w": None, "b.x <= b.y != b.z >= b.w": None, "b.x > 0.0 || b.y < 0.0 && b.z < 0.0": None,
    "!(b.x < 0.0) && b.y != b.z": None, "b.x * 1e-3 + .5 - 2.5E+1 + 3. * .25e1": None,
}


def test_each_watch_function_and_operator_is_glsls_as_llvmpipe_computes_it(rng):
    """Every function and operator of the watch language, its precedence and swizzle sets, against the same
    expressions in a vertex shader run by llvmpipe (transform feedback): a watch means what GLSL means."""
    from pipeline.reference.shaders import run_vertex_shader

    texts = list(GLSL_OF_WATCH)
    lines = [f"    w{k} = float({GLSL_OF_WATCH[t] or t});" for k, t in enumerate(texts)]
    source = ("#version 330 core\nin vec4 a;\nin vec4 b;\n" + "".join(f"out float w{k};\n" for k in range(len(texts)))
              + "void main() {\n    gl_Position = vec4(0.0);\n" + "\n".join(lines) + "\n}\n")
    values = {"a": rng.uniform(0.1, 4.0, (64, 4)).astype(np.float32), "b": rng.uniform(-3, 3, (64, 4)).astype(np.float32)}
    values["b"][:8, 0] = 0.5                                      # at step's edge
    values["b"][8:16, 1] = values["b"][8:16, 0]                   # ties of the comparisons
    values["b"][12:20, 3] = values["b"][12:20, 2]
    values["b"][20:24, 0] = 0.0
    theirs = run_vertex_shader(compile_shader(source, "vertex"), values, {})
    for k, text in enumerate(texts):
        ours = parse_watch(text).evaluate(values).astype(np.float64)
        np.testing.assert_allclose(ours, theirs[f"w{k}"].reshape(-1), rtol=2e-6, atol=2e-6, err_msg=text)
    # any and all take the booleans of a comparison (GLSL would take a bvec): by hand.
    b = values["b"]
    assert parse_watch("any(b.xyz > 0.0)").evaluate(values).tolist() == (b[:, :3] > 0).any(1).tolist()
    assert parse_watch("all(b.xyz > -1.0)").evaluate(values).tolist() == (b[:, :3] > -1).all(1).tolist()
    assert 0 < (b[:, :3] > -1).all(1).sum() < len(b)


def test_a_line_without_code_or_an_unknown_name_is_refused_up_front(drawn):
    call, trace = drawn
    with pytest.raises(WatchError, match=r":2 has no code; lines near it with code: "):
        frame_view(call, trace, "s", line=2)
    with pytest.raises(WatchError, match=r"has no variable 'q'; it has .*total"):
        frame_view(call, trace, "q + 1.0", line=9)
    shader = compile_shader(FRAGMENT, "fragment")
    values, reached = shader.view(11, "s.y", {"shade": np.array([[0.5, 0.5, 0.1], [0.1, 0.7, 0.1]], np.float32)})
    assert reached.tolist() == [True, False] and values[0] == 1.0       # the second runs the loop 0 times


def test_the_debugger_commands(tmp_path):
    from pipeline.cli import main

    script = tmp_path / "session.txt"
    out = tmp_path / "albedo.png"
    script.write_text(f"view albedo.r at 20 -o {out}\nwhere n.y > 0.5 at 18\nview nope at 18\nview n at 3\nheat\n"
                      "view n +* at 18\nquit\n")
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(["debug", str(pl.scene_path("textured.toml")), "--script", str(script)])
    text = buffer.getvalue()
    assert code == 0 and out.is_file()
    assert "albedo.r at line 20:" in text and "(dark blue)" in text
    assert "n.y > 0.5 at line 18:" in text and "fragments met it" in text
    assert "error: 'nope'" in text and "has no code" in text and "error: 'n +*'" in text
    assert "vec4 albedo = texture(tex, v_texcoord * uv_scale);" in text


def test_the_debugger_steps_through_a_pixels_glsl(tmp_path):
    from pipeline.cli import main

    script = tmp_path / "session.txt"
    script.write_text("glsl pixel 320 120\nstep\nwatch albedo.r\nbreak 26 if albedo.r > 0.1\ncontinue\nback\n"
                      "break 3\nwatch nope\nfinish\nglsl end\nnext\nquit\n")
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(["debug", str(pl.scene_path("textured.toml")), "--script", str(script)])
    text = buffer.getvalue()
    assert code == 0
    assert "main: line 18: vec3 n = normalize(v_normal_world);" in text
    assert "breakpoint at line 26" in text and "watch albedo.r = " in text
    assert "textured.frag:3 has no code" in text and "error: 'nope'" in text and "main has no caller" in text
    assert "back to the stages" in text and "error: no GLSL session" in text


def test_a_view_over_many_chunks_keeps_every_chunks_values(monkeypatch):
    """A draw cut into chunks, some of which never reach the line: the view is the one-chunk view."""
    import pipeline.gl.draw as draw_module

    fragment = ("#version 330 core\nin vec3 shade;\nout vec4 color;\nvoid main() {\n    float k = 0.0;\n"
                "    if (shade.x > 0.5) {\n        k = shade.y * 4.0;\n    }\n    color = vec4(k);\n}\n")
    rng = np.random.default_rng(8)
    position = rng.uniform(-0.9, 0.9, (12, 4)).astype(np.float32)
    position[:, 2:] = [0.0, 1.0]
    shade = rng.uniform(0, 1, (12, 3)).astype(np.float32)
    call = DrawCall(pl.Program(VERTEX, fragment), {"position": position, "shade_in": shade}, {},
                    state=pl.RenderState(depth_test=None, cull="none"))
    whole = frame_view(call, call.run(pl.Framebuffer(32, 24), trace=True), "k", line=7)
    monkeypatch.setattr(draw_module, "CHUNK_FRAGMENTS", 20)
    trace = call.run(pl.Framebuffer(32, 24), trace=True)
    assert len(trace.shaded_fragments) > 3
    cut = frame_view(call, trace, "k", line=7)
    assert whole.count == cut.count > 0
    assert (whole.reached == cut.reached).all() and np.array_equal(whole.values, cut.values)


def test_a_watch_of_a_missing_struct_member_is_not_live_there():
    from pipeline.debug.shader_steps import ShaderSession

    source = ("#version 330 core\nstruct S { float a; };\nin float x;\nout float r;\nvoid main() {\n"
              "    S s = S(x);\n    r = s.a;\n    gl_Position = vec4(r);\n}\n")
    shader = compile_shader(source, "vertex")
    session = ShaderSession(shader.trace({"x": np.array([2.0], np.float32)}), shader)
    session.step()
    session.step()
    session.watch("s.a * 2.0")
    session.watch("s.b")
    assert session.values() == {"s.a * 2.0": 4.0, "s.b": None}


@pytest.fixture(scope="module")
def lower_left():
    """A triangle over the lower-left of a 36 x 20 target (non-square), and llvmpipe's coverage of it."""
    from pipeline.reference.draw import reference_draw

    vs = "#version 330 core\nin vec4 position;\nvoid main() { gl_Position = position; }\n"
    fs = "#version 330 core\nout vec4 color;\nvoid main() {\n    float x = gl_FragCoord.x;\n    color = vec4(1);\n}\n"
    position = np.array([[-1, -1, 0, 1], [0.6, -1, 0, 1], [-1, 0.4, 0, 1]], np.float32)
    call = DrawCall(pl.Program(vs, fs), {"position": position}, state=pl.RenderState(cull="none"))
    trace = call.run(pl.Framebuffer(36, 20), trace=True)
    ref = reference_draw((36, 20), call.program, {"position": position}, state=call.state)
    covered = ref.color[..., 0] == 255                        # window coordinates, row 0 at the bottom
    assert covered[0, 0] and not covered[-1, -1]
    return call, trace, covered


def test_a_condition_view_is_white_where_it_holds_and_its_image_has_the_top_row_first(lower_left):
    """'x > 10.0' after line 4, from the pixel centres by hand: white where it holds, a quarter grey where the
    fragment ran but it does not hold, masked where no fragment ran; the image's first row is the top one."""
    call, trace, covered = lower_left
    view = where(call, trace, "x > 10.0", line=4)
    h, w = covered.shape
    holds = covered & (np.arange(w)[None, :] + 0.5 > 10.0)
    np.testing.assert_array_equal(view.reached, covered)
    np.testing.assert_array_equal(view.values, holds)
    assert view.count == holds.sum()
    image = view.image()[::-1]                               # back to row 0 at the bottom
    grey = round(0.25 * 255)
    expected = np.where(holds[..., None], 255, np.where(covered[..., None], grey, MASKED[:3]))
    np.testing.assert_array_equal(image[..., :3], expected)
    assert (image[..., 3] == 255).all()


def test_a_scalar_view_runs_the_colour_map_from_its_lowest_to_its_highest_value(lower_left):
    """gl_FragCoord.x through the five-stop map, interpolated channel by channel by np.interp over the legend."""
    from pipeline.debug.frame_views import _STOPS

    call, trace, covered = lower_left
    view = frame_view(call, trace, "x", line=4)
    xs = np.broadcast_to(np.arange(covered.shape[1]) + 0.5, covered.shape)
    lo, hi = xs[covered].min(), xs[covered].max()
    assert view.legend == (lo, hi)
    t = (xs - lo) / (hi - lo)
    stops = np.linspace(0, 1, len(_STOPS))
    rgb = np.stack([np.interp(t, stops, _STOPS[:, c]) for c in range(3)], axis=-1)
    image = view.image()[::-1]
    np.testing.assert_array_equal(image[covered][:, :3], np.round(rgb[covered] * 255))
    np.testing.assert_array_equal(image[~covered], np.broadcast_to(MASKED, image[~covered].shape))


def test_a_watch_of_pow_exp_and_log_gives_the_shaders_bits(rng):
    """pow, exp and log in a watch are the executor's (llvmpipe's polynomials), so a watch of the call a line
    made equals the variable it set, lane for lane (NumPy's float32 pow differs in most lanes)."""
    fragment = ("#version 330 core\nin vec2 ab;\nout vec4 color;\nvoid main() {\n    float p = pow(ab.x, ab.y);\n"
                "    float e = exp(ab.x);\n    float l = log(ab.y);\n    float q = pow(ab.y, 3.0);\n"
                "    color = vec4(p, e, l, q);\n}\n")
    shader = compile_shader(fragment, "fragment")
    ab = np.c_[rng.uniform(0, 1, 2000), rng.uniform(1, 64, 2000)].astype(np.float32)
    same, reached = shader.view(9, "pow(ab.x, ab.y) == p && exp(ab.x) == e && log(ab.y) == l && pow(ab.y, 3.0) == q",
                                {"ab": ab})             # the watch's 3.0 a float32, as the shader's is
    assert reached.all() and same.all()


LANES = {"v": np.array([[1.0, 2.0, 3.0, 4.0], [-5.0, 6.0, -7.0, 8.0]]), "k": np.array([2.0, -0.5])}


def test_a_scalar_per_invocation_meets_a_vector_on_every_component():
    """Two invocations of a vec4 and a float: the float applies to its own invocation's components, on either
    side; length, normalize and dot of the float are GLSL's of a scalar."""
    v, k = LANES["v"], LANES["k"]
    for text, expected in [("k * v", k[:, None] * v), ("v - k", v - k[:, None]), ("k < v", k[:, None] < v),
                           ("v * 2.0", v * 2.0), ("length(k)", np.abs(k)), ("normalize(k)", np.sign(k)),
                           ("dot(k, k)", k * k), ("length(v)", np.sqrt((v * v).sum(1))), ("v.xyzw", v)]:
        np.testing.assert_array_equal(parse_watch(text).evaluate(LANES), expected, err_msg=text)


def test_struct_members_are_read_wherever_they_stand():
    s = {"a": LANES["v"], "b": LANES["k"]}
    lanes = {"s": s}

    def member(value, name):
        return value[name]

    for text, expected in [("-s.b", -s["b"]), ("1.0 + s.b", 1.0 + s["b"]), ("s.b + 1.0", s["b"] + 1.0),
                           ("abs(s.b)", np.abs(s["b"])), ("s.a.y", s["a"][:, 1]), ("s.a[1]", s["a"][:, 1]),
                           ("s.a[0] < s.b", s["a"][:, 0] < s["b"])]:
        np.testing.assert_array_equal(parse_watch(text).evaluate(lanes, member), expected, err_msg=text)
    with pytest.raises(WatchError, match=r"^'s\.a': no member 'a'$"):
        parse_watch("s.a").evaluate(lanes)                  # struct values, but no way to read their members


@pytest.mark.parametrize("text", ["nope + v.x", "v.x + nope", "abs(nope)", "nope.x", "-nope", "v[nope]", "nope[0]",
                                  "(nope)"])
def test_a_missing_name_anywhere_in_a_watch_is_named_with_the_whole_watch(text):
    with pytest.raises(WatchError, match=rf"^{re.escape(repr(text))}: no variable 'nope' here; there are k, v$"):
        parse_watch(text).evaluate(LANES)


def test_watch_errors_say_the_whole_watch_and_what_is_wrong():
    with pytest.raises(WatchError, match=r"^'min\(v\.x\)': min\(\) cannot take these arguments \(.+\)$"):
        parse_watch("min(v.x)").evaluate(LANES)
    with pytest.raises(WatchError, match=r"^'k\.y': \.y of a value with 1 component\(s\)$"):
        parse_watch("k.y").evaluate(LANES)
    with pytest.raises(WatchError, match=r"^'v\.xyzwx': \.xyzwx is not a swizzle of a vector$"):
        parse_watch("v.xyzwx").evaluate(LANES)
    deep = "(" * 33 + "k" + ")" * 33
    with pytest.raises(WatchError, match=rf"^{re.escape(repr(deep)[:57])}\.\.\.: nested more than 32 deep at column "
                                         r"33; a watch is a short expression$"):
        parse_watch(deep)


def test_a_watch_dividing_by_zero_gives_glsls_infinity_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        value = parse_watch("1.0 / (k - k)").evaluate(LANES)
    assert np.isinf(value).all()


@pytest.mark.parametrize("text, message", [
    ("", "a watch expression is needed, e.g. 'normal.z' or 'color.r > 0.5'"),
    ("k k", "'k k': unexpected 'k' at column 3"),
    ("k +", "'k +': ends too soon"),
    ("abs(k", "'abs(k': ends too soon, ')' expected"),
    ("abs(k k)", "'abs(k k)': ')' expected at column 7, got 'k'"),
    ("v[0 k]", "'v[0 k]': ']' expected at column 5, got 'k'"),
    ("k + *", "'k + *': unexpected '*' at column 5"),
    ("v.+k", "'v.+k': a member or swizzle name expected at column 3"),
    ("frob(k)", f"'frob(k)': no function 'frob' in watches; they have {', '.join(sorted(FUNCTIONS))}"),
    ("v[0][0]", "'v[0][0]': only vectors, matrices and arrays can be indexed"),
])
def test_watches_that_do_not_parse_or_evaluate_say_exactly_where(text, message):
    with pytest.raises(WatchError, match=f"^{re.escape(message)}$"):
        parse_watch(text).evaluate(LANES)


@pytest.mark.parametrize("opening, closing", [("(", ")"), ("abs(", ")"), ("v[", "]"), ("-", "")])
def test_nesting_counts_only_what_encloses(opening, closing):
    """Forty enclosed terms side by side nest one deep; 32 levels after a term two deep parse, 33 after a term one
    deep do not."""
    parse_watch(" + ".join([f"{opening}k{closing}"] * 40))
    parse_watch(f"{opening}{opening}k{closing}{closing} + " + opening * 32 + "k" + closing * 32)
    with pytest.raises(WatchError, match="nested more than 32 deep"):
        parse_watch(f"{opening}k{closing} + " + opening * 33 + "k" + closing * 33)


def test_watches_read_whole_expressions_inside_calls_parentheses_and_indices_and_glsls_literals():
    k = LANES["k"]
    for text, expected in [("min(k < 0.0 || k > 1.0, 2.0)", np.minimum((k < 0) | (k > 1), 2.0)),
                           ("max(2.0, k < 0.0 || k > 1.0)", np.maximum(2.0, (k < 0) | (k > 1))),
                           ("(k < 0.0 || k > 1.0) && true", (k < 0) | (k > 1)), ("!false && k > 0.0", k > 0),
                           ("v[k < 0.0 || k > 1.0]", LANES["v"][[0, 1], [1, 1]]), ("k * 1E2  ", k * 100.0)]:
        np.testing.assert_array_equal(parse_watch(text).evaluate(LANES), expected, err_msg=text)


def test_a_watch_of_256_operations_parses_and_of_257_does_not_inside_a_call_too():
    parse_watch(" + ".join(["k"] * 256))
    for deep in (" + ".join(["k"] * 257), "abs(" + " + ".join(["k"] * 256) + ")"):
        with pytest.raises(WatchError, match=rf"^{re.escape(repr(deep)[:57])}\.\.\.: more than 256 operations deep; "
                                             r"a watch is a short expression$"):
            parse_watch(deep)


def test_a_watch_index_past_either_end_reads_the_nearest_component():
    v = LANES["v"]
    for text, column in [("v[3]", 3), ("v[7]", 3), ("v[0 - 2]", 0), ("v[k * 2.0]", [3, 0])]:
        np.testing.assert_array_equal(parse_watch(text).evaluate(LANES), v[[0, 1], column], err_msg=text)
    s = {"a": v, "b": np.array([1.0, 2.0])}
    np.testing.assert_array_equal(parse_watch("s.a[s.b]").evaluate({"s": s}, lambda value, name: value[name]),
                                  v[[0, 1], [1, 2]])
