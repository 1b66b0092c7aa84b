"""RenderState takes what GL's calls take: a viewport of width 0 (glViewport's error is for negative sizes),
gl_PointSize with filled polygons, glMinSampleShading's value clamped to [0, 1], and a scissor box given as any
sequence of whole numbers, kept as the tuple a state of the same box compares equal to."""

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState


def test_a_viewport_of_width_or_height_0_draws_nothing():
    program = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }", "out vec4 c;\nvoid main() { c = vec4(1.0); }")
    triangle = {"pos": np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)}
    for viewport in ((0, 0, 0, 4), (0, 0, 4, 0)):
        fb = Framebuffer(4, 4)
        fb.clear((0.0, 0.0, 0.0, 0.0))
        draw(fb, program, triangle, state=RenderState(viewport=viewport))
        assert not fb.color.any()
    with pytest.raises(InputError, match="viewport width and height must be >= 0"):
        RenderState(viewport=(0, 0, -1, 4))


def test_program_point_size_goes_with_every_polygon_mode_but_point():
    assert RenderState(program_point_size=True).program_point_size
    assert RenderState(program_point_size=True, polygon_mode="line").program_point_size
    with pytest.raises(InputError, match="polygon_mode 'point' takes its size from point_size"):
        RenderState(program_point_size=True, polygon_mode="point")


def test_min_sample_shading_is_clamped_as_gl_clamps_it():
    assert [RenderState(min_sample_shading=v).min_sample_shading for v in (-0.5, 0.25, 1.5)] == [0.0, 0.25, 1.0]


def test_a_scissor_box_is_kept_as_a_tuple_of_ints():
    given = RenderState(scissor=[np.int64(1), 2, np.int32(3), 4])
    assert given == RenderState(scissor=(1, 2, 3, 4)) and hash(given) == hash(RenderState(scissor=(1, 2, 3, 4)))
    assert type(given.scissor) is tuple and all(type(v) is int for v in given.scissor)
