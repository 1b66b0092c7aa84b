"""noperspective varyings of primitives the clipper cuts, against llvmpipe's 8-bit pictures exactly: the near
plane, vertices with w <= 0, user clip distances, and lines. Triangles cut by the side planes are left
out: where an edge lies along a side plane Mesa's clipper makes the varying NaN (0/0, its choice of axis),
which we do not copy (README, "Two places where we do not follow Mesa"; diff_draw counts those pixels)."""

import numpy as np
import pytest

from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState
from pipeline.reference.draw import reference_draw

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

W, H = 64, 48
VS = ("#version 330 core\nin vec4 pos;\nin vec3 col;\nnoperspective out vec3 v_np;\n"
      "void main() { gl_Position = pos; v_np = col; }")
# Both distances enabled wherever the shader writes them: llvmpipe clips by every one written, enabled or not.
CLIP_VS = VS.replace("v_np = col;", "v_np = col;\n"
                     "  gl_ClipDistance[0] = 0.3 + pos.x - 0.4 * pos.y; gl_ClipDistance[1] = pos.w - 0.9 * pos.y;")
FS = "#version 330 core\nnoperspective in vec3 v_np;\nout vec4 c;\nvoid main() { c = vec4(v_np, 1.0); }"
CLEAR = (0.1, 0.2, 0.3, 0.4)

# (xy range in NDC, z range in NDC, w range, mode, enabled clip distances)
CASES = {
    "near plane": ((-0.8, 0.8), (-2.5, 0.8), (0.5, 1.5), "triangles", ()),
    "w <= 0 vertices": ((-1.2, 1.2), (-0.9, 0.9), (-0.8, 1.5), "triangles", ()),
    "user clip distances": ((-0.9, 0.9), (-0.5, 0.5), (0.5, 1.5), "triangles", (0, 1)),
    "lines": ((-1.8, 1.8), (-1.6, 1.6), (-0.5, 1.5), "lines", (0, 1)),
}


@pytest.mark.parametrize("name", CASES)
def test_clipped_noperspective_matches_llvmpipe(name, rng):
    xy, z, w, mode, planes = CASES[name]
    n = 120 if mode == "triangles" else 160
    ws = rng.uniform(*w, (n, 1))
    pos = np.concatenate([rng.uniform(*xy, (n, 2)) * ws, rng.uniform(*z, (n, 1)) * ws, ws], axis=1)
    attributes = {"pos": pos.astype(np.float32), "col": rng.uniform(0, 1, (n, 3)).astype(np.float32)}
    state = RenderState(cull="none", clip_distances=planes, line_width=2.0)
    program = Program(CLIP_VS if planes else VS, FS)
    fb = Framebuffer(W, H)
    fb.clear(CLEAR, 1.0)
    trace = draw(fb, program, attributes, mode=mode, state=state, trace=True)
    ref = reference_draw((W, H), program, attributes, mode=mode, state=state, clear_color=CLEAR, clear_depth=1.0)
    assert trace.counts["fragments"] > 1000
    assert np.count_nonzero(trace.clipped.clipper_made) > 20          # the clipper made many of the vertices
    differing = np.any(fb.color != ref.color, axis=-1)
    assert not differing.any(), f"{int(differing.sum())} pixels differ from llvmpipe's"
    untraced = Framebuffer(W, H)        # the compiled engine's fused front end and clipper, untraced
    untraced.clear(CLEAR, 1.0)
    draw(untraced, program, attributes, mode=mode, state=state)
    assert np.array_equal(untraced.color, ref.color)
