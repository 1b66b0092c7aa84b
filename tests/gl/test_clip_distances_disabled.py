"""A clip distance the vertex shader writes but the state leaves disabled does not clip (GL 4.6, 13.7), and
that is one of the two places where we do not follow llvmpipe (README): Mesa's draw module (draw_llvm.c, draw_cliptest_tmp.h)
clips by every distance a shader writes when none is enabled. Shown exactly, so that a Mesa that changes
its rule (or a change of ours) is seen."""

import numpy as np
import pytest

from pipeline import Framebuffer, Program, RenderState, draw
from pipeline.reference.draw import reference_draw

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

PROGRAM = Program("#version 330 core\nin vec4 pos;\nin vec3 col;\nout vec3 v;\n"
                  "void main() { gl_Position = pos; v = col;\n"
                  "  gl_ClipDistance[0] = 0.3 + pos.x - 0.4 * pos.y; gl_ClipDistance[1] = 0.5 - pos.y; }",
                  "#version 330 core\nin vec3 v;\nout vec4 c;\nvoid main() { c = vec4(v, 1.0); }")
ATTRIBUTES = {"pos": np.float32([[-0.9, -0.8, 0, 1], [0.9, -0.7, 0, 1], [0.1, 0.9, 0, 1]]),
              "col": np.float32([[1, 0, 0], [0, 1, 0], [0, 0, 1]])}


def ours(planes: tuple[int, ...]) -> np.ndarray:
    fb = Framebuffer(48, 40)
    fb.clear((0, 0, 0, 1))
    draw(fb, PROGRAM, ATTRIBUTES, state=RenderState(cull="none", clip_distances=planes))
    return fb.color


def theirs(planes: tuple[int, ...]) -> np.ndarray:
    return reference_draw((48, 40), PROGRAM, ATTRIBUTES, state=RenderState(cull="none", clip_distances=planes)).color


@pytest.mark.parametrize("planes", [(0,), (1,), (0, 1)])
def test_enabled_clip_distances_clip_as_llvmpipe_clips(planes):
    assert np.array_equal(ours(planes), theirs(planes))


def test_written_but_disabled_clip_distances_do_not_clip_but_llvmpipe_clips_by_all_of_them():
    unclipped, clipped = ours(()), ours((0, 1))
    assert np.count_nonzero(np.any(unclipped != clipped, axis=-1)) > 100          # the distances cut the triangle
    assert np.array_equal(theirs(()), clipped)                                     # llvmpipe: as if both enabled
