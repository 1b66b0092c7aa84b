"""Vertex fetch binds shader inputs as GL does, checked against llvmpipe drawing the same arrays."""

import numpy as np
import pytest

from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages.fetch import fetch
from pipeline.gl.state import RenderState
from pipeline.reference.draw import reference_draw

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

VS = """#version 330 core
in vec4 pos;
in vec4 col;
in ivec2 tag;
out vec4 v_col;
flat out ivec2 v_tag;
void main() { gl_Position = pos; v_col = col; v_tag = tag; }
"""
FS = """#version 330 core
in vec4 v_col;
flat in ivec2 v_tag;
out vec4 c;
void main() { c = v_col + vec4(float(v_tag.x) * 0.25, float(v_tag.y) * 0.125, 0.0, 0.0); }
"""
W, H = 32, 24
STATE = RenderState(depth_test=None, cull="none")


def both(attributes, **kw):
    program = Program(VS, FS)
    fb = Framebuffer(W, H)
    fb.clear((0, 0, 0, 1))
    draw(fb, program, attributes, state=STATE, **kw)
    ref = reference_draw((W, H), program, attributes, state=STATE, **kw)
    return fb.color, ref.color


def quad(rng):
    pos = np.array([[-0.9, -0.8, 0.0], [0.8, -0.9, 0.0], [0.9, 0.9, 0.0], [-0.8, 0.8, 0.0]], np.float32)
    return pos, rng.uniform(0, 0.6, (4, 3)).astype(np.float32)


def test_fewer_components_and_missing_inputs_read_as_in_gl(rng):
    pos, col = quad(rng)      # (N, 3) for vec4 inputs: w = 1 and alpha = 1 come from (0, 0, 0, 1)
    faces = np.array([[0, 1, 2], [0, 2, 3]], np.int32)           # (F, 3) indices
    ours, gl = both({"pos": pos, "col": col}, indices=faces)     # tag: the current value (0, 0, 0, 1)
    assert (ours[..., 3] == 255).any()
    assert np.abs(ours.astype(int) - gl).max() <= 1
    ours, gl = both({"pos": pos}, indices=faces, current={"col": (0.2, 0.4, 0.6), "tag": (1, 2)})
    assert np.abs(ours.astype(int) - gl).max() <= 1
    np.testing.assert_array_equal(ours[H // 2, W // 2], [115, 166, 153, 255])   # (0.2 + 0.25, 0.4 + 0.25, 0.6, 1)


def test_bound_arrays_have_the_inputs_shapes_and_types():
    program = Program(VS, FS)
    v = fetch({"pos": np.zeros((5, 2), np.float64), "tag": np.ones((5, 1), np.int64)}, None, 0, None,
              program.vertex.interface.inputs)
    assert v.attributes["pos"].dtype == np.float32 and v.attributes["pos"].shape == (5, 4)
    np.testing.assert_array_equal(v.attributes["pos"][0], [0, 0, 0, 1])
    np.testing.assert_array_equal(v.attributes["col"], np.tile([0, 0, 0, 1], (5, 1)))
    np.testing.assert_array_equal(v.attributes["tag"], np.tile([1, 0], (5, 1)))
    assert v.attributes["tag"].dtype == np.int32


def test_arrays_that_are_already_as_the_inputs_read_them_are_bound_without_a_copy(rng):
    """An (N, 4) float32 array for a vec4 input and (N, 2) int32 for an ivec2 are used as they are (a big
    mesh's arrays are not copied again); one of another type or fewer components, or strided, is filled."""
    program = Program(VS, FS)
    pos, tag = rng.uniform(-1, 1, (6, 4)).astype(np.float32), rng.integers(0, 5, (6, 2)).astype(np.int32)
    for indices in (None, np.array([5, 0, 1, 2, 3, 4], np.uint32)):         # every vertex used, in any order
        v = fetch({"pos": pos, "tag": tag}, indices, 0, None, program.vertex.interface.inputs)
        assert np.shares_memory(v.attributes["pos"], pos) and np.shares_memory(v.attributes["tag"], tag)
        np.testing.assert_array_equal(v.attributes["pos"], pos)
    for other in (pos.astype(np.float64), pos[:, :3], np.asfortranarray(pos)):
        v = fetch({"pos": other}, None, 0, None, program.vertex.interface.inputs)
        assert not np.shares_memory(v.attributes["pos"], other) and v.attributes["pos"].dtype == np.float32


def test_integer_inputs_take_integers_only_and_names_must_exist():
    program = Program(VS, FS)
    fb = Framebuffer(4, 4)
    pos = np.zeros((3, 4), np.float32)
    with pytest.raises(ValueError, match=r"input 'tag' is ivec2, which takes integer data \(glVertexAttribIPointer\)"):
        draw(fb, program, {"pos": pos, "tag": np.zeros((3, 2), np.float32)})
    with pytest.raises(ValueError, match=r"current attribute 'colour' is not a vertex shader input"):
        draw(fb, program, {"pos": pos}, current={"colour": (1, 0, 0, 1)})
    with pytest.raises(ValueError, match=r"indices must be integers"):
        draw(fb, program, {"pos": pos}, indices=np.zeros((1, 3), np.float32))
    with pytest.raises(TypeError, match=r"count must be an integer, got 2.5"):
        draw(fb, program, {"pos": pos}, count=2.5)
