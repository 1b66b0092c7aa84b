"""rgba16f attachments against llvmpipe, run as a script of its own by test_color_attachments.py (see there why).

Prints "identical" and exits 0 when every attachment of every draw is identical to llvmpipe's.
"""

import sys

import numpy as np
import test_color_attachments as t

from pipeline.gl.draw import DrawCall
from pipeline.gl.program import Program
from pipeline.gl.state import RenderState


def main() -> int:
    rng = np.random.default_rng(2816)
    program = Program(t.VS, t.FS)
    one = Program(t.VS, "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col * 1.5 - 0.25; }")
    cases = [(DrawCall(program, t.triangles(rng), state=state), formats)
             for formats in t.HALF_SETS for state in t.STATES.values()]
    cases += [(DrawCall(program, t.triangles(rng), state=RenderState(cull="none", depth_test=None, blend=b,
                                                                     blend_color=(0.3, 0.6, 0.9, 0.45))),
               t.HALF_SETS[0]) for b in t.FLOAT_BLENDS]
    cases.append((DrawCall(one, t.triangles(rng), state=RenderState(cull="none")), ("rgba16f",)))
    for call, formats in cases:
        fb, ref = t.both(call, formats)
        t.assert_identical(fb, ref)
    print(f"{len(cases)} draws into rgba16f attachments: identical")
    return 0


if __name__ == "__main__":
    sys.exit(main())
