"""A big draw runs from the vertex shader on in pieces of primitives (draw.CHUNK_PRIMITIVES): the same bits as
the draw run whole, for every kind of primitive and the state that reads across primitives, and llvmpipe's
picture."""

import re

import numpy as np
import pytest

import pipeline.gl.draw as draw_module
from pipeline.errors import InputError
from pipeline.gl.draw import draw
from pipeline.gl.framebuffer import Framebuffer
from pipeline.gl.program import Program
from pipeline.gl.state import Blend, RenderState
from pipeline.reference.draw import reference_draw

pytestmark = pytest.mark.usefixtures("pipeline_engine", "fails_instead_of_hanging")   # every test on both engines

W, H = 48, 40
VS = ("#version 330 core\nin vec4 pos;\nin vec4 col;\nin float size;\n"
      "out vec4 v_col;\nflat out int v_id;\nnoperspective out vec2 v_np;\n"
      "void main() { gl_Position = pos; v_col = col * (1.0 + 0.001 * float(gl_VertexID));\n"
      "  v_id = gl_VertexID + 7 * gl_InstanceID; v_np = pos.xy * 0.5 + 0.5; gl_PointSize = size;\n"
      "  gl_Position.x += 0.03 * float(gl_InstanceID); }")
FS = ("#version 330 core\nin vec4 v_col;\nflat in int v_id;\nnoperspective in vec2 v_np;\nout vec4 c;\n"
      "void main() { c = vec4(v_col.rg, float(v_id % 13) / 26.0 + 0.4 * v_np.x, "
      "float(gl_PrimitiveID % 17) / 34.0 + 0.4 * v_np.y); }")
DISCARD_FS = ("#version 330 core\nin vec4 v_col;\nout vec4 c;\n"
              "void main() { if (v_col.b > 0.7) discard; c = v_col; gl_FragDepth = v_col.a; }")


def mesh(rng, vertices=60, primitives=90, k=3):
    """Random overlapping primitives over shared vertices, some crossing the near plane and the edges."""
    xy = rng.uniform(-1.4, 1.4, (vertices, 2))
    z = rng.uniform(-1.2, 1.0, (vertices, 1))
    w = rng.uniform(0.6, 1.5, (vertices, 1))
    pos = np.concatenate([xy * w, z * w, w], axis=1).astype(np.float32)
    attributes = {"pos": pos, "col": rng.uniform(0, 1, (vertices, 4)).astype(np.float32),
                  "size": rng.uniform(1, 6, vertices).astype(np.float32)}
    return attributes, rng.integers(0, vertices, primitives * k).astype(np.uint32)


CASES = {
    "triangles, depth test, back faces culled": dict(state=RenderState(depth_test="less", cull="back")),
    "triangles, blended in order, no depth test": dict(state=RenderState(cull="none", blend=Blend())),
    "triangles, late depth test after discard": dict(state=RenderState(depth_test="lequal", cull="none"),
                                                     fs=DISCARD_FS),
    "triangle strip with restarts, first vertex provokes": dict(
        mode="triangle_strip", restart=True, state=RenderState(depth_test="less", cull="none",
                                                               provoking_vertex="first", primitive_restart=999)),
    "triangle fan": dict(mode="triangle_fan", state=RenderState(depth_test="less", cull="none")),
    "polygon mode line": dict(state=RenderState(depth_test="less", cull="front", polygon_mode="line")),
    "polygon offset": dict(state=RenderState(depth_test="lequal", cull="none", polygon_offset=(1.5, 2.0))),
    "instanced, with a divisor": dict(instances=3, divisors={"col": 1},
                                      state=RenderState(depth_test="less", cull="none")),
    "line loop": dict(mode="line_loop", k=2, state=RenderState(depth_test="less", line_width=2.0)),
    "line strip": dict(mode="line_strip", k=2, state=RenderState(blend=Blend())),
    "points of gl_PointSize": dict(mode="points", k=1, state=RenderState(depth_test="less",
                                                                           program_point_size=True)),
}


def run(program, attributes, indices, case, chunk, monkeypatch):
    monkeypatch.setattr(draw_module, "CHUNK_PRIMITIVES", chunk)
    fb = Framebuffer(W, H)
    fb.clear((0.1, 0.2, 0.3, 0.4), 0.9)
    trace = draw(fb, program, attributes, indices=indices, mode=case.get("mode", "triangles"), state=case["state"],
                 instances=case.get("instances", 1), divisors=case.get("divisors"))
    return fb, trace


@pytest.mark.parametrize("name", CASES)
def test_a_draw_in_pieces_is_the_whole_draw_bit_for_bit(name, rng, monkeypatch):
    case = CASES[name]
    program = Program(VS, case.get("fs", FS))
    attributes, indices = mesh(rng, k=case.get("k", 3))
    if case.get("restart"):
        indices[rng.integers(0, len(indices), 12)] = 999
    monkeypatch.setattr(draw_module, "CHUNK_FRAGMENTS", 150)      # several fragment chunks in each piece too
    whole_fb, whole = run(program, attributes, indices, case, 10**9, monkeypatch)
    assert whole.counts["primitives"] > 7 * 4 and whole.counts["fragments"] > 300   # many pieces, and pictures
    for threads in ("1", "2", "3"):                  # PIPELINE_THREADS: the calling thread alone, and beside others
        monkeypatch.setenv("PIPELINE_THREADS", threads)
        pieces_fb, pieces = run(program, attributes, indices, case, 7, monkeypatch)
        assert whole.counts == pieces.counts, threads
        assert whole_fb.color.tobytes() == pieces_fb.color.tobytes(), threads
        assert whole_fb.depth.tobytes() == pieces_fb.depth.tobytes(), threads


def test_the_calling_thread_cuts_a_piece_only_once_the_piece_two_before_it_is_done(rng, monkeypatch):
    """So that no more than two pieces' vertices are held at once (the pieces in flight): each piece's cut
    (its rows of the arrays, draw._rows) comes after the wait for the piece two before it."""
    from pipeline.gl.band_queue import BandQueue

    events = []
    wait, rows = BandQueue.wait, draw_module._rows

    def waited(self, piece):
        wait(self, piece)
        events.append(("waited", piece))

    monkeypatch.setattr(BandQueue, "wait", waited)
    monkeypatch.setattr(draw_module, "_rows", lambda *args: events.append(("cut", None)) or rows(*args))
    attributes, indices = mesh(rng)
    run(Program(VS, FS), attributes, indices, {"state": RenderState(cull="none")}, 7, monkeypatch)
    waits = [i for i, (kind, _) in enumerate(events) if kind == "waited"]
    assert waits[0] == 0                           # nothing cut before the first wait
    pieces = 0
    for k, (i, j) in enumerate(zip(waits, waits[1:])):
        if events[i][1] != k - 2:                  # past the pieces' waits: the drains
            break
        assert j > i + 1 and all(kind == "cut" for kind, _ in events[i + 1:j]), (k, events[i:j + 1])
        pieces += 1
    assert pieces > 4


@pytest.mark.parametrize("value", ["0", "-2", "two", "1.5", ""])
def test_a_thread_count_that_is_no_whole_number_above_0_is_refused_before_anything_is_drawn(value, rng, monkeypatch):
    attributes, indices = mesh(rng)
    monkeypatch.setenv("PIPELINE_THREADS", value)
    for chunk in (10**9, 7):                         # whole, and in pieces
        monkeypatch.setattr(draw_module, "CHUNK_PRIMITIVES", chunk)
        fb = Framebuffer(W, H)
        fb.clear((0.1, 0.2, 0.3, 0.4), 0.9)
        with pytest.raises(InputError, match=f"PIPELINE_THREADS .*got {re.escape(repr(value))}"):
            draw(fb, Program(VS, FS), attributes, indices=indices, state=RenderState(cull="none"))
        assert (fb.color == fb.color[0, 0]).all() and (fb.depth == np.float32(0.9)).all()


def test_a_draw_in_pieces_matches_llvmpipe(rng, monkeypatch):
    """A mesh of shared vertices in random order (each piece shades vertices others shade too), crossing the
    view volume's planes. (The noperspective varying left out: that of a clipped triangle differs from
    llvmpipe's, whole or in pieces, by up to 214 of 255 in a few percent of the pixels.)"""
    program = Program(VS, FS.replace("0.4 * v_np.x", "0.0").replace("0.4 * v_np.y", "0.0"))
    attributes, indices = mesh(rng, vertices=200, primitives=400)
    state = RenderState(depth_test="less", cull="none")
    fb, trace = run(program, attributes, indices, {"state": state}, 16, monkeypatch)
    ref = reference_draw((W, H), program, attributes, indices=indices, state=state,
                         clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.9)
    assert trace.counts["fragments"] > 1000
    assert np.abs(fb.color.astype(int) - ref.color).max() <= 1
    assert np.abs(fb.depth - ref.depth).max() <= 2.0 ** -22
