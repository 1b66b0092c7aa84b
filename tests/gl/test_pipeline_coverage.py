"""Coverage against llvmpipe on 1,200 generated soups and meshes, pixel for pixel.

Isolated mode feeds llvmpipe's clip coordinates into our clipper and
rasteriser; the vertex shader here is one matrix-vector product, which ours
computes bit-identically to llvmpipe, so end to end is checked as well in
the same runs. Coverage is compared as the last primitive id per pixel and
the number of fragments per pixel, so a pixel covered twice or missed by
any triangle shows.
"""

import numpy as np
import pytest

from pipeline.gl.draw import draw_primitives
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.stages.assembly import assemble
from pipeline.gl.stages.fetch import fetch
from pipeline.gl.stages.records import ShadedVertices
from pipeline.gl.stages.vertex import shade_vertices
from pipeline.gl.state import RenderState
from pipeline.reference.draw import reference_coverage
from pipeline.reference.shaders import run_vertex_shader
from tests.gl.coverage_corpus import GENERATORS, H, W

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

PROGRAM = Program("in vec4 pos;\nuniform mat4 m;\nvoid main() { gl_Position = m * pos; }",
                  "out vec4 c;\nvoid main() { c = vec4(1.0); }")
SOUPS_PER_GENERATOR = 100


def our_coverage(shaded: ShadedVertices, mode: str, state: RenderState) -> tuple[np.ndarray, np.ndarray]:
    fb = Framebuffer(W, H)
    trace = draw_primitives(fb, PROGRAM, shaded, assemble(shaded, mode), {}, state, trace=True)
    ids = np.full((H, W), -1, np.int64)
    counts = np.zeros((H, W), np.int64)
    for cov in trace.coverage:
        np.add.at(counts, (cov.y, cov.x), 1)
        ids[cov.y, cov.x] = trace.rasterised.primitive_id[cov.triangle]
    return ids, counts


def compare_coverage(pos: np.ndarray, m: np.ndarray, mode: str, state: RenderState):
    """llvmpipe's coverage of a draw of ``pos`` through PROGRAM, and how ours differs (None if it does not).

    Ours runs twice, isolated (from llvmpipe's clip coordinates) and end to end.
    """
    vertices = fetch({"pos": pos})
    ours_vs = shade_vertices(vertices, PROGRAM.vertex, {"m": m})
    gl_vs = run_vertex_shader(PROGRAM.vertex, vertices.attributes, {"m": m})
    isolated = ShadedVertices(gl_vs["gl_Position"], {}, ours_vs.elements)
    ref = reference_coverage((W, H), PROGRAM, {"pos": pos}, {"m": m}, mode=mode, state=state)
    for name, shaded in (("isolated", isolated), ("end to end", ours_vs)):
        ids, counts = our_coverage(shaded, mode, state)
        wrong = (ids != ref.primitive) | (counts != ref.count)
        if wrong.any():
            y, x = map(int, np.argwhere(wrong)[0])
            return ref, (f"{name}: {int(wrong.sum())} pixels differ; first ({x}, {y}): ours prim {ids[y, x]} "
                         f"x{counts[y, x]}, llvmpipe prim {ref.primitive[y, x]} x{ref.count[y, x]}")
    return ref, None


@pytest.mark.parametrize("generator", GENERATORS, ids=[g.__name__ for g in GENERATORS])
def test_coverage_identical_to_llvmpipe(generator):
    rng = np.random.default_rng(sum(map(ord, generator.__name__)))
    for k in range(SOUPS_PER_GENERATOR):
        pos, mode = generator(rng)
        m = np.eye(4, dtype=np.float32)
        if k % 2:   # a non-trivial but exactly reproduced transform
            m[:3, :3] = np.float32(rng.uniform(0.8, 1.2)) * np.eye(3, dtype=np.float32)
        cull = ["none", "back", "front"][k % 3]
        state = RenderState(depth_test=None, cull=cull, front_face="ccw" if k % 4 < 2 else "cw")
        _, failure = compare_coverage(pos, m, mode, state)
        if failure:
            pytest.fail(f"{generator.__name__} soup {k} (mode {mode}, cull {cull}), {failure}")


@pytest.mark.parametrize("generator_name", ["grid", "fan", "strip"])
def test_shared_edges_cover_each_pixel_once(generator_name):
    generator = next(g for g in GENERATORS if g.__name__ == generator_name)
    rng = np.random.default_rng(7)
    for _ in range(50):
        pos, mode = generator(rng)
        vertices = fetch({"pos": pos})
        shaded = shade_vertices(vertices, PROGRAM.vertex, {"m": np.eye(4)})
        _, counts = our_coverage(shaded, mode, RenderState(depth_test=None, cull="none"))
        assert counts.max() <= 1
        assert counts.sum() > 0


def test_coverage_at_high_resolution_with_clipping():
    """At 1024x768 the float32 rounding of every window position shows on the 1/256 grid.

    Clipped and unclipped triangles both: llvmpipe rounds the viewport transform
    of the vertices its clipper makes differently (no fused multiply-add) from
    that of the others, and the coverage matches only when ours does the same.
    """
    width, height = 1024, 768
    rng = np.random.default_rng(11)
    state = RenderState(depth_test=None, cull="none")
    for k in range(3):
        n = 300
        w = rng.uniform(0.3, 3.0, (3 * n, 1))
        xy = rng.uniform(-1.6, 1.6, (3 * n, 2))
        z = rng.uniform(-1.8, 1.8, (3 * n, 1))
        pos = np.concatenate([xy * w, z * w, w], axis=1).astype(np.float32)
        vertices = fetch({"pos": pos})
        gl_vs = run_vertex_shader(PROGRAM.vertex, vertices.attributes, {"m": np.eye(4)})
        shaded = ShadedVertices(gl_vs["gl_Position"], {}, vertices.elements)
        fb = Framebuffer(width, height)
        trace = draw_primitives(fb, PROGRAM, shaded, assemble(shaded, "triangles"), {}, state, trace=True)
        assert trace.clipped.clipper_made.any(), "the draw should exercise the clipper"
        counts = np.zeros((height, width), np.int64)
        for cov in trace.coverage:
            np.add.at(counts, (cov.y, cov.x), 1)
        ref = reference_coverage((width, height), PROGRAM, {"pos": pos}, {"m": np.eye(4)}, state=state)
        wrong = np.argwhere(counts != ref.count)
        assert len(wrong) == 0, f"draw {k}: {len(wrong)} pixels differ, first (y, x) {wrong[:3].tolist()}"
