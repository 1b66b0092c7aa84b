"""Fuzzing draw() with hypothesis: any input either draws or raises a PipelineError, and never hangs.

A short slice runs with the suite; ``make fuzz`` runs thousands of cases
(``PIPELINE_FUZZ_EXAMPLES``, default 40 here). Geometry includes NaN, inf,
huge, tiny and w <= 0; state, uniforms and attribute shapes are drawn from
good and bad values alike. Against llvmpipe, random triangles anywhere up to
1e6 in clip space must cover the same pixels.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import Framebuffer, Program, RenderState, draw
from pipeline.errors import PipelineError
from pipeline.glsl.executor.watchdog import Watchdog
from pipeline.reference.draw import reference_coverage

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

EXAMPLES = int(os.environ.get("PIPELINE_FUZZ_EXAMPLES", "40"))
fuzz = settings(max_examples=EXAMPLES, deadline=None, derandomize="PIPELINE_FUZZ_EXAMPLES" not in os.environ)

PROGRAM = Program("""#version 330 core
in vec4 p;
in float s;
uniform mat4 m;
uniform int k;
uniform float f;
out vec4 v;
void main() {
    v = p * f + vec4(float(k));
    gl_PointSize = s;
    gl_Position = m * p;
}
""", """#version 330 core
in vec4 v;
uniform int k;
out vec4 o;
void main() {
    float acc = 0.0;
    for (int i = 0; i < k; i++) acc += v.x;
    if (v.y > 100.0) discard;
    o = vec4(acc, v.yzw);
}
""")

coordinate = st.one_of(
    st.floats(-2, 2, width=32),
    st.sampled_from([0.0, -0.0, 1e-40, -1e-40, 1e30, -1e30, 1e38, -3.4e38, 3.4028235e38,
                     float("inf"), float("-inf"), float("nan")]),
    st.floats(width=32),
)
MODES = ("points", "lines", "line_strip", "line_loop", "triangles", "triangle_strip", "triangle_fan", "quads")


@st.composite
def arrays(draw_, n: int):
    comps = draw_(st.sampled_from([None, 1, 2, 3, 4, 5]))
    shape = (n,) if comps is None else (n, comps)
    values = draw_(st.lists(coordinate, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
    dtype = draw_(st.sampled_from([np.float32, np.float64, np.int32, np.uint8]))
    with np.errstate(all="ignore"):
        return np.asarray(values, np.float64).reshape(shape).astype(dtype) if dtype is not np.float64 \
            else np.asarray(values, np.float64).reshape(shape)


uniform_value = st.one_of(
    st.integers(-2**33, 2**33), st.floats(allow_nan=True), st.just(np.eye(4)), st.just(np.zeros((3, 4, 4))),
    st.lists(st.floats(-5, 5), min_size=0, max_size=5), st.text(max_size=3), st.none())

state_fields = st.fixed_dictionaries({}, optional={
    "depth_test": st.sampled_from([None, "less", "always", "sometimes"]),
    "cull": st.sampled_from(["none", "back", "front", "both", "up"]),
    "viewport": st.one_of(st.none(), st.tuples(*[st.integers(-2**40, 2**40)] * 4), st.just((0.5, 0, 4, 4))),
    "depth_range": st.tuples(coordinate, coordinate),
    "point_size": coordinate,
    "program_point_size": st.sampled_from([True, False, 1]),
    "line_width": coordinate,
    "color_mask": st.sampled_from([(True,) * 4, (False, True, False, True), "rgba"]),
    "clip_distances": st.sampled_from([(), (0,), (9,)]),
})


@fuzz
@given(data=st.data())
def test_draw_draws_or_raises_a_pipeline_error(data):
    n = data.draw(st.integers(0, 9), label="vertices")
    attributes = {"p": data.draw(arrays(n), label="p")}
    if data.draw(st.booleans(), label="give s"):
        attributes["s"] = data.draw(arrays(n), label="s")
    uniforms = data.draw(st.fixed_dictionaries({}, optional={"m": uniform_value, "k": uniform_value,
                                                             "f": uniform_value, "x": uniform_value}))
    uniforms = {"m": np.eye(4), "k": 2, "f": 1.0, **uniforms}
    indices = data.draw(st.one_of(st.none(), st.lists(st.integers(-2, 12), max_size=12)), label="indices")
    mode = data.draw(st.sampled_from(MODES), label="mode")
    first = data.draw(st.one_of(st.just(0), st.integers(-3, 12), st.floats(0, 3)), label="first")
    count = data.draw(st.one_of(st.none(), st.integers(-3, 12), st.floats(0, 3)), label="count")
    size = data.draw(st.tuples(st.integers(1, 24), st.integers(1, 24)), label="size")
    try:
        state = RenderState(**data.draw(state_fields, label="state"))
        fb = Framebuffer(*size)
        draw(fb, PROGRAM, attributes, uniforms, None if indices is None else np.array(indices, np.int64),
             mode, state, first=first, count=count, watchdog=Watchdog(iterations=10_000, seconds=20))
    except PipelineError:
        return
    assert np.all((fb.depth >= 0) & (fb.depth <= 1))      # a depth buffer never holds NaN or leaves [0, 1]


# Far outside the view volume, with magnitudes mixed up to 1e6: where one triangle mixes magnitudes
# some 1e12 apart, float32 runs out in the clipper and Mesa's rounding and ours part ways (README,
# hostile input); triangles of one scale are tested up to float32's maximum on their own.
far = st.floats(-1e6, 1e6).map(lambda v: float(np.float32(v)))


@pytest.mark.parametrize("scale", ["near", "far"])
@fuzz
@given(data=st.data())
def test_triangles_anywhere_cover_what_llvmpipe_covers(scale, data):
    n = 3 * data.draw(st.integers(1, 4))
    coords = data.draw(st.lists(st.floats(-3, 3, width=32) if scale == "near" else far, min_size=4 * n, max_size=4 * n))
    p = np.asarray(coords, np.float32).reshape(n, 4)
    # A triangle whose vertices are linearly dependent in homogeneous space (its plane passes through
    # the clip-space origin) may reach w = 0 at x = y = z = 0, by itself or by clipping, which divides
    # 0 by 0: llvmpipe then covers pixels around the NaN window position, we cover none (README).
    for tri in p.reshape(-1, 3, 4):
        if np.linalg.matrix_rank(tri.astype(np.float64)) < 3:        # also when an edge passes the origin
            scale = max(1.0, float(np.abs(tri).max()))
            tri[:] = np.float32([[-1, -1, 0, 1], [1, -1, 0, 2], [0, 1, 0, 3]]) * np.float32(scale)
    viewport = data.draw(st.one_of(st.none(), st.tuples(st.integers(-40, 40), st.integers(-40, 40),
                                                        st.integers(0, 80), st.integers(0, 80))))
    state = RenderState(cull="none", depth_test=None, viewport=viewport)
    trace = draw(Framebuffer(24, 20), PROGRAM, {"p": p, "s": np.ones(n, np.float32)}, {"m": np.eye(4), "k": 0, "f": 0.0},
                 state=state, trace=True)
    ours = np.zeros((20, 24), np.int64)
    for f in trace.fragments:
        np.add.at(ours, (f.y, f.x), 1)
    theirs = reference_coverage((24, 20), PROGRAM, {"p": p, "s": np.ones(n, np.float32)},
                                {"m": np.eye(4), "k": 0, "f": 0.0}, state=state).count
    assert np.array_equal(ours, theirs)


def test_a_triangle_whose_clipped_polygon_outgrows_mesas_vertex_list_is_dropped_as_llvmpipe_drops_it():
    """Coordinates near float32's limits make the plane distances round so that the polygon is cut again
    and again; Mesa's clipper gives up on the triangle past MAX_CLIPPED_VERTICES (an IndexError here once)."""
    p = np.float32([[0, 1.5, 1e-30, -1], [0.529, -8e28, 8e28, 0.0799], [0, 0, 0, 1e-30]])
    state = RenderState(cull="none")
    fb = Framebuffer(24, 20)
    trace = draw(fb, PROGRAM, {"p": p, "s": np.ones(3, np.float32)}, {"m": np.eye(4), "k": 0, "f": 0.0},
                 state=state, trace=True)
    ours = np.zeros((20, 24), np.int64)
    for c in trace.coverage:
        np.add.at(ours, (c.y, c.x), 1)
    theirs = reference_coverage((24, 20), PROGRAM, {"p": p, "s": np.ones(3, np.float32)},
                                {"m": np.eye(4), "k": 0, "f": 0.0}, state=state).count
    assert np.array_equal(ours, theirs)
