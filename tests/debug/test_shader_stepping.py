"""Stepping through one invocation's GLSL (pipeline.debug.shader_steps): lines in the order they run, values after
each, calls stepped into, over and out of, breakpoints and watches; the outputs are llvmpipe's."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.debug.shader_steps import ShaderSession
from pipeline.glsl import compile_shader
from pipeline.glsl.observers.watch import WatchError
from pipeline.reference.shaders import run_fragment_shader

SOURCE = """#version 330 core
in float a;
out vec4 c;
float f(float x) {
    if (x > 2.0) {
        return x - 2.0;
    }
    return x * 0.5;
}
void main() {
    float acc = 0.0;
    for (int i = 0; i < 3; i++) {
        acc += f(a + float(i));
    }
    if (acc < 0.0) discard;
    c = vec4(acc);
}
"""


@pytest.fixture(scope="module")
def shader():
    return compile_shader(SOURCE, "fragment")


def _session(shader, a: float) -> ShaderSession:
    return ShaderSession(shader.trace({"a": np.array([a], np.float32)}), shader)


def test_lines_and_values_follow_the_invocation(shader):
    """a = 1: f(1) and f(2) take the late return (line 8), f(3) the early one (line 6); acc 0.5, 1.5, 2.5."""
    session = _session(shader, 1.0)
    steps = []
    while not session.finished:
        steps.append(session.step())
    in_f = [s.line for s in steps if s.stack == ("main", "f")]
    assert in_f == [5, 8, 5, 8, 5, 6]
    assert all(s.stack == ("main",) for s in steps if s.line >= 11)
    after_accumulating = [s.variables["acc"] for s in steps if s.line == 13 and s.stack == ("main",)]
    assert [after_accumulating[i] for i in range(1, len(after_accumulating), 2)] == [0.5, 1.5, 2.5]
    assert steps[0].line == 11 and steps[-1].line == 16 and steps[-1].variables["c"] == [2.5] * 4
    reference, _, discarded = run_fragment_shader(shader, {"a": np.array([1.0], np.float32)}, {})
    assert not discarded[0] and reference["c"][0].tolist() == steps[-1].variables["c"]


def test_a_discarded_invocation_stops_at_the_discard(shader):
    session = _session(shader, -5.0)
    lines = [session.step().line]
    while not session.finished:
        lines.append(session.step().line)
    assert lines[-1] == 15 and 16 not in lines
    _, _, discarded = run_fragment_shader(shader, {"a": np.array([-5.0], np.float32)}, {})
    assert discarded[0]


def test_next_steps_over_calls_finish_leaves_them_and_back_returns(shader):
    session = _session(shader, 1.0)
    session.step()                                    # line 11
    seen = [session.next().line for _ in range(4)]
    assert seen[:2] == [12, 13] and all(line >= 11 for line in seen)
    session = _session(shader, 1.0)
    while session.step().stack != ("main", "f"):
        pass
    assert session.current.line == 5
    assert session.finish().line == 13 and session.stack == ("main",)
    position = session.position
    assert session.back().stack == ("main", "f") and session.position == position - 1
    assert session.finish().line == 13
    with pytest.raises(WatchError, match="main has no caller"):
        session.finish()


def test_conditional_breakpoints_and_watches(shader):
    session = _session(shader, 1.0)
    session.break_at(13, "acc > 1.0")
    session.watch("acc * 2.0")
    hit = session.continue_()
    assert hit.line == 13 and hit.variables["acc"] == 1.5
    assert session.values() == {"acc * 2.0": 3.0}
    session.clear(13)
    assert session.continue_().line == 16
    fresh = _session(shader, 1.0)
    fresh.break_at(6)
    assert fresh.continue_().line == 6 and fresh.stack == ("main", "f")
    fresh.watch("x - 2.0")                             # f's parameter, while f runs: a + 2 on the third call
    assert fresh.values() == {"x - 2.0": 1.0} and "x" not in fresh.step().variables    # back in main


@pytest.mark.parametrize("action, message", [
    (lambda s: s.break_at(3), r"<string>:3 has no code; lines near it with code: "),
    (lambda s: s.watch("nope + 1.0"), r"<string> has no variable .nope.; it has .*acc"),
    (lambda s: s.watch("acc +"), r"ends too soon"),
    (lambda s: s.break_at(13, "acc >"), r"ends too soon"),
    (lambda s: s.back(), r"already at the first line"),
])
def test_bad_requests_are_one_line_errors_and_the_session_goes_on(shader, action, message):
    session = _session(shader, 1.0)
    with pytest.raises(WatchError, match=message):
        action(session)
    assert session.step().line == 11



def test_back_from_the_second_line_is_the_first_and_from_the_first_an_error(shader):
    session = _session(shader, 1.0)
    first, _ = session.step(), session.step()
    assert session.back() is first and session.position == 0
    with pytest.raises(WatchError, match=r"^already at the first line$"):
        session.back()
    with pytest.raises(WatchError, match=r"^'finish' leaves a called function; main has no caller \(use 'continue'\)$"):
        session.finish()


def test_next_from_before_the_first_line_is_the_first_line(shader):
    assert _session(shader, 1.0).next().line == 11


def test_next_and_finish_stop_at_a_breakpoint_in_the_function_they_run_through(shader):
    """As a debugger's next and finish do: a breakpoint the called function reaches stops them there."""
    session = _session(shader, 1.0)
    session.step()                                   # line 11
    session.break_at(8)                              # f's late return, reached by f(1)
    assert [session.next().line for _ in range(3)] == [12, 13, 8] and session.stack == ("main", "f")
    session.clear(8)
    session.break_at(6)                              # its early return, reached by f(3) only
    assert session.finish().line == 13 and session.stack == ("main",)       # f(1) returns without it
    assert session.next().line == 12                 # the loop's test
    while session.current.line != 5 or session.current.variables["x"] != 3.0:
        session.step()
    assert session.finish().line == 6                # f(3) stops at it before it returns


def test_watches_before_the_first_line_and_where_a_name_is_not_live_are_none(shader):
    session = _session(shader, 1.0)
    session.watch("x - 2.0")
    session.watch("acc * 2.0")
    assert session.values() == {"x - 2.0": None, "acc * 2.0": None} and str(session) == "before the first line"
    while session.step().stack != ("main", "f"):
        pass
    assert str(session) == "\n".join(["main > f: line 5: if (x > 2.0) {", "  acc = 0.0", "  i = 0", "  param = 1.0",
                                      "  x = 1.0", "  c = [0.0, 0.0, 0.0, 0.0]", "  watch x - 2.0 = -1.0",
                                      "  watch acc * 2.0 = 0.0"])
    session.finish()
    assert session.values() == {"x - 2.0": None, "acc * 2.0": 1.0}
    assert str(session).splitlines()[0] == "main: line 13: acc += f(a + float(i));"


def test_a_breakpoint_condition_on_a_name_not_live_at_its_line_is_an_error_naming_both(shader):
    session = _session(shader, 1.0)
    session.break_at(13, "x > 1.0")                  # x is f's parameter: not live in main
    with pytest.raises(WatchError, match=r"^'x > 1.0': 'x' is not live at line 13$"):
        session.continue_()


def test_an_invocation_that_runs_no_line_cannot_be_stepped():
    empty = compile_shader("#version 330 core\nin float a;\nout vec4 c;\nvoid main() {\n}\n", "fragment")
    session = ShaderSession(empty.trace({"a": np.zeros(1, np.float32)}), empty)
    assert session.finished and str(session) == "before the first line"
    for move in (session.step, session.next, session.continue_):
        with pytest.raises(WatchError, match=r"^the invocation ran no GLSL line$"):
            move()

MATRICES = """#version 330 core
uniform mat2 a;
uniform mat2 b;
in float s;
out vec4 c;
void main() {
    mat2 m = a * b;
    vec2 first = m[0];
    c = vec4(first, a[0]) * s;
}
"""


def test_matrices_read_as_glsl_indexes_them_labelled_columns_everywhere():
    """A uniform given as m[row, col], a local matrix and a product are all shown as columns, and a watch
    m[0] (GLSL's first column) agrees with the shader's own m[0] and with llvmpipe."""
    shader = compile_shader(MATRICES, "fragment")
    a, b = np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[0.0, 1.0], [5.0, 7.0]])
    m = a @ b
    one = {"s": np.ones(1, np.float32)}
    trace = shader.trace(one, {"a": a, "b": b})
    text = str(trace)
    assert "uniform a = columns ((1, 3), (2, 4))" in text
    assert f"m=columns (({m[0, 0]:g}, {m[1, 0]:g}), ({m[0, 1]:g}, {m[1, 1]:g}))" in text
    session = ShaderSession(trace, shader)
    session.watch("m[0]")
    session.watch("a[0]")
    session.break_at(9)
    session.continue_()
    assert session.values() == {"m[0]": [m[0, 0], m[1, 0]], "a[0]": [1.0, 3.0]}
    gl, _, _ = run_fragment_shader(shader, one, {"a": a, "b": b})
    np.testing.assert_array_equal(gl["c"][0], [m[0, 0], m[1, 0], 1.0, 3.0])


def test_a_session_says_where_it_is_before_the_first_line_and_cannot_step_past_the_last(shader):
    session = _session(shader, 1.0)
    assert str(session) == "before the first line" and session.current is None
    with pytest.raises(WatchError, match="already at the first line"):
        session.back()                              # stepping back from before the first line
    session.step()
    with pytest.raises(WatchError, match="already at the first line"):
        session.back()                              # and from the first line itself
    while not session.finished:
        session.step()
    last = str(session)
    with pytest.raises(WatchError, match=r"^the invocation has finished: 'back' steps backwards$"):
        session.step()
    assert str(session) == last and last.startswith(f"main: line {session.current.line}: ")


def test_clearing_a_breakpoint_that_is_not_there_names_the_line(shader):
    session = _session(shader, 1.0)
    session.break_at(13)
    session.clear(13)
    with pytest.raises(WatchError, match=r"^no breakpoint at line 13$"):
        session.clear(13)
    assert session.continue_().line == session.trace[-1].line      # no breakpoint left: to the end
