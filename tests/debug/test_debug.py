"""The stage debugger: a vertex in every space, a pixel's history, stepping, and the scripted session."""

import numpy as np
import pytest

import pipeline as pl
from pipeline.cli import main
from pipeline.debug.steps import Stepper, pixel, primitive, shader_trace, vertex
from pipeline.reference.draw import reference_draw
from pipeline.reference.shaders import run_vertex_shader
from tests.scene.test_scene_geometry import CUBE_AT_FIVE

VS = "in vec4 pos;\nin vec4 col;\nout vec4 v_col;\nvoid main() { gl_Position = pos; v_col = col; }"
FS = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = v_col; }"
# Two triangles over the middle of a 16 x 16 target: the first nearer, the second drawn after it, farther.
POS = np.array([[-1, -1, 0.2, 1], [1, -1, 0.2, 1], [0, 1, 0.2, 1], [-1, -1, 0.6, 1], [1, -1, 0.6, 1], [0, 1, 0.6, 1]],
               np.float32)
COL = np.array([[1, 0, 0, 0.5]] * 3 + [[0, 0, 1, 0.75]] * 3, np.float32)


def test_vertex_0_in_every_space_matches_hand_worked_numbers_and_llvmpipe():
    frame = pl.render(pl.load_scene(text=CUBE_AT_FIVE), trace=True)
    obj = frame.objects[0]
    report = vertex(obj.trace, 0)
    spaces = dict(report.spaces)
    x, y, z = spaces["model space"][:3].astype(float)
    n, f = 1.0, 10.0
    clip = np.array([x, y, (f + n) / (n - f) * (z - 5) + 2 * f * n / (n - f), 5 - z])
    np.testing.assert_array_equal(spaces["world space"], [x, y, z, 1])
    np.testing.assert_array_equal(spaces["view space (eye)"], [x, y, z - 5, 1])
    np.testing.assert_allclose(spaces["clip space (gl_Position)"], clip, rtol=1e-6)
    np.testing.assert_allclose(spaces["NDC"], clip[:3] / clip[3], rtol=1e-6)
    np.testing.assert_allclose(spaces["window (pixels, depth)"],
                               [(clip[0] / clip[3] + 1) * 50, (clip[1] / clip[3] + 1) * 50,
                                (clip[2] / clip[3] + 1) / 2], rtol=1e-5)
    vs = obj.call.program.vertex
    gl = run_vertex_shader(vs, obj.trace.vertices.attributes,
                           {k: v for k, v in obj.call.uniforms.items() if k in vs.interface.uniforms})
    np.testing.assert_allclose(gl["gl_Position"][0], spaces["clip space (gl_Position)"], rtol=1e-6)
    text = str(report)
    for space in ("model space", "world space", "view space (eye)", "clip space (gl_Position)", "NDC", "window"):
        assert space in text


@pytest.mark.parametrize("blend", [None, pl.Blend()], ids=["depth test", "blending"])
def test_pixel_history_lists_both_fragments_and_ends_at_the_framebuffers_colour(blend):
    program = pl.Program(VS, FS)
    state = pl.RenderState(cull="none", depth_test="less" if blend is None else None, blend=blend)
    fb = pl.Framebuffer(16, 16)
    fb.clear((0.1, 0.2, 0.3, 1.0))
    trace = pl.draw(fb, program, {"pos": POS, "col": COL}, state=state, trace=True)
    history = pixel(trace, 8, 6)
    assert [f.primitive for f in history.fragments] == [0, 1]
    np.testing.assert_array_equal(history.final, fb.color[6, 8])
    ref = reference_draw((16, 16), program, {"pos": POS, "col": COL}, state=state, clear_color=(0.1, 0.2, 0.3, 1.0))
    np.testing.assert_array_equal(history.final, ref.color[6, 8])
    first, second = history.fragments
    if blend is None:
        assert first.depth_passed and not second.depth_passed and second.result is None
        assert "FAILED" in str(history).splitlines()[3]
    else:
        np.testing.assert_array_equal(second.blended_from, first.result)      # each blend step shown
        assert str(history).count("->") == 2


def test_primitive_report_says_clipped_and_culled():
    program = pl.Program(VS, FS)
    pos = np.array([[-0.5, -0.5, 0, 1], [0.5, -0.5, 0, 1], [0, 0.5, 0, 1],       # front-facing, inside
                    [-0.5, -0.5, 0, 1], [0, 0.5, 0, 1], [0.5, -0.5, 0, 1],       # back-facing: culled
                    [-3, -0.5, 0, 1], [0.5, -0.5, 0, 1], [0, 0.5, 0, 1]], np.float32)  # crosses the left plane
    trace = pl.draw(pl.Framebuffer(16, 16), program, {"pos": pos, "col": np.ones((9, 4), np.float32)},
                    state=pl.RenderState(cull="back"), trace=True)
    inside, back, crossing = (primitive(trace, k) for k in range(3))
    assert not inside.culled and inside.facing == "front-facing" and inside.fragments > 0
    assert back.culled and back.facing == "back-facing" and back.fragments == 0 and back.signed_area < 0
    assert crossing.clipper_made > 0 and "made by the clipper" in str(crossing)
    assert crossing.planes == ["x < -w"] and inside.planes == [] and "x < -w" in str(crossing)


def test_a_vertex_on_a_plane_of_the_view_volume_is_inside_it():
    # GL's view volume is -w <= x, y, z <= w: vertices on all six planes, none of them outside.
    pos = np.array([[-1, 1, -1, 1], [1, -1, 1, 1], [0, 0, 0, 1], [-2, 2, -2, 2], [2, -2, 2, 2], [0, 0, 0, 2]],
                   np.float32)
    trace = pl.draw(pl.Framebuffer(16, 16), pl.Program(VS, FS), {"pos": pos, "col": np.ones((6, 4), np.float32)},
                    state=pl.RenderState(cull="none"), trace=True)
    assert primitive(trace, 0).planes == [] and primitive(trace, 1).planes == []


def test_primitive_report_of_an_instanced_draw_names_its_instance_and_gl_primitive_id():
    # GL counts gl_PrimitiveID from 0 in each instance; the report's number counts on through the draw.
    trace = pl.draw(pl.Framebuffer(16, 16), pl.Program(VS, FS), {"pos": POS, "col": COL}, instances=3,
                    state=pl.RenderState(cull="none"), trace=True)
    reports = [primitive(trace, k) for k in range(6)]
    assert [(r.instance, r.gl_primitive_id) for r in reports] == [(i, p) for i in range(3) for p in range(2)]
    assert all(r.vertex_ids == [3 * (k % 2), 3 * (k % 2) + 1, 3 * (k % 2) + 2] for k, r in enumerate(reports))


def test_indexed_draw_names_each_primitives_vertices_from_the_index_array(rng):
    """An indexed draw with shuffled indices and unused vertices: primitive k is indices[3k:3k+3], its clip rows
    are those vertices' gl_Position, and vertex i is used by exactly the triangles whose indices hold i."""
    n = 12
    pos = np.concatenate([rng.uniform(-0.9, 0.9, (n, 2)), rng.uniform(-0.5, 0.5, (n, 1)), np.ones((n, 1))],
                         axis=1).astype(np.float32)
    indices = rng.permutation(np.repeat(np.arange(1, n), 3))[:24].astype(np.uint32)   # vertex 0 is never used
    trace = pl.draw(pl.Framebuffer(16, 16), pl.Program(VS, FS), {"pos": pos, "col": np.ones((n, 4), np.float32)},
                    indices=indices, state=pl.RenderState(cull="none"), trace=True)
    triangles = indices.reshape(-1, 3)
    for k, ids in enumerate(triangles):
        report = primitive(trace, k)
        assert report.vertex_ids == ids.tolist()
        np.testing.assert_array_equal(report.clip_space, pos[ids])
    for i in range(1, n):
        assert vertex(trace, i).primitives == np.flatnonzero((triangles == i).any(axis=1)).tolist()
        np.testing.assert_array_equal(dict(vertex(trace, i).spaces)["clip space (gl_Position)"], pos[i])


def test_stepper_walks_the_stages_in_order():
    trace = pl.draw(pl.Framebuffer(8, 8), pl.Program(VS, FS), {"pos": POS, "col": COL}, trace=True)
    steps = Stepper(trace)
    assert steps.stage == "fetch" and steps.record is trace.vertices
    assert steps.step() == "vertex shader" and steps.record is trace.shaded
    assert steps.goto("clip") == "clip" and steps.record is trace.clipped
    assert steps.back() == "assembly"
    with pytest.raises(ValueError, match="no stage 'world'"):
        steps.goto("world")                        # a plain draw has no matrices to make one


def test_shader_trace_of_a_pixel_runs_the_fragment_that_was_drawn():
    program = pl.Program(VS, FS)
    fb = pl.Framebuffer(16, 16)
    trace = pl.draw(fb, program, {"pos": POS, "col": COL}, state=pl.RenderState(cull="none"), trace=True)
    steps = shader_trace(pl.DrawCall(program, {"pos": POS, "col": COL}), trace, pixel=(8, 6))
    assert steps.inputs == {"v_col": "(1, 0, 0, 0.5)"}                        # the nearer, red triangle


def test_scripted_session_answers_each_command_and_survives_bad_ones(tmp_path, capsys):
    script = tmp_path / "session.txt"
    script.write_text("objects\nstage clip\nvertex 0\ntri 0\npixel 50 50\nshader vertex 0\n"
                      "vertex 99999\ntri -1\npixel 100 0\nstage geometryy\nfrobnicate\nshader pixel 0 0\nquit\n")
    scene = tmp_path / "cube.toml"
    scene.write_text(CUBE_AT_FIVE)
    assert main(["debug", str(scene), "--script", str(script)]) == 0
    out = capsys.readouterr().out
    assert "(pipeline) vertex 0\nvertex 0\n  model space" in out
    assert "[clip]" in out and "primitive 0" in out and "framebuffer colour" in out and "invocation 0" in out
    errors = [line for line in out.splitlines() if line.startswith("error:")]
    assert len(errors) == 6, errors
    assert "vertex 99999 is not in this draw" in errors[0]
    assert "outside the 100 x 100 framebuffer" in errors[2]
    assert "unknown command 'frobnicate'" in errors[4]
    assert out.rstrip().endswith("(pipeline) quit")


def test_world_and_view_are_stages_and_show_draws_each_space_or_says_why_not(tmp_path, capsys):
    """'stage world' and 'stage view' exist in a scene's trace, between fetch and the vertex shader; 'show'
    draws the stage's space; a folder that does not exist is one error line, and the session goes on."""
    from pipeline.images.files import read_image

    scene = tmp_path / "cube.toml"
    scene.write_text(CUBE_AT_FIVE)
    script = tmp_path / "session.txt"
    script.write_text(f"stage world\nshow {tmp_path}\nstage view\nshow {tmp_path / 'view.png'}\n"
                      f"show {tmp_path / 'missing' / 'x.png'}\nshow {tmp_path / 'missing'}\n"
                      f"heat -o {tmp_path / 'missing' / 'heat.png'}\nstages\nquit\n")
    assert main(["debug", str(scene), "--script", str(script)]) == 0
    out = capsys.readouterr().out
    assert "fetch -> [world] -> view -> vertex shader" in out and "fetch -> world -> [view] -> vertex shader" in out
    world, view = read_image(next(tmp_path.glob("*_world.png"))), read_image(tmp_path / "view.png")
    assert world.shape == view.shape and not np.array_equal(world, view)
    errors = [line for line in out.splitlines() if line.startswith("error:")]
    assert len(errors) == 3 and all("does not exist" in e and "missing" in e for e in errors), errors
    assert out.rstrip().endswith("(pipeline) quit")


def test_stage_pictures_are_six_different_non_blank_images_and_an_index(tmp_path, capsys):
    from pipeline.images.files import read_image

    assert main(["stages", "--size", "160x120", "--object", "cube", "-o", str(tmp_path / "stages")]) == 0
    names = ["1_model.png", "2_world.png", "3_view.png", "4_clip.png", "5_ndc.png", "6_window.png"]
    assert sorted(p.name for p in (tmp_path / "stages").iterdir()) == sorted(names + ["index.html"])
    pictures = [read_image(tmp_path / "stages" / n)[..., :3] for n in names]
    for name, image in zip(names, pictures):
        assert len(np.unique(image.reshape(-1, 3), axis=0)) > 20, f"{name} is (nearly) blank"
    for i in range(len(pictures)):
        for j in range(i + 1, len(pictures)):
            assert not np.array_equal(pictures[i], pictures[j]), (names[i], names[j])
    index = (tmp_path / "stages" / "index.html").read_text()
    assert all(n in index for n in names) and "mM of cube" in index and "mP (view -&gt; clip)" in index


def _pty_session(argv: list[str], commands: list[str]) -> str:
    """Run the command in a pseudo-terminal, typing each command after its prompt; the transcript, as shown."""
    import os
    import pty
    import re
    import select
    import subprocess
    import sys
    import time

    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", *argv], stdin=slave, stdout=slave, stderr=slave,
                            close_fds=True, env={**os.environ, "TERM": "dumb"})
    os.close(slave)
    out = b""

    def read_until_prompt(since: int, limit: float = 120.0) -> None:
        """Read until a prompt that came after byte ``since`` (the last command's), so that no command is typed
        ahead of the program (the terminal would echo it in the middle of the output before it)."""
        nonlocal out
        end = time.monotonic() + limit
        while not (len(out) > since and out.rstrip().endswith(b"(pipeline)")) and time.monotonic() < end:
            if select.select([master], [], [], 0.5)[0]:
                try:
                    out += os.read(master, 65536)
                except OSError:
                    return

    since = -1
    for command in commands:
        read_until_prompt(since)
        since = len(out)
        os.write(master, (command + "\n").encode())
    proc.wait(timeout=120)
    while select.select([master], [], [], 0.2)[0]:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out.decode()).replace("\r\n", "\n").replace("\r", "")
    return text


def test_a_session_in_a_real_terminal_prints_what_the_script_prints(tmp_path, capsys):
    commands = ["object cube", "stage clip", "vertex 0", "tri 2", "pixel 40 30", "nonsense", "quit"]
    (tmp_path / "s.txt").write_text("\n".join(commands) + "\n")
    argv = ["debug", "--size", "80x60"]
    assert main(argv + ["--script", str(tmp_path / "s.txt")]) == 0
    scripted = capsys.readouterr().out
    interactive = _pty_session(argv, commands)
    assert "model space" in interactive and "error: unknown command 'nonsense'" in interactive
    assert interactive.strip() == scripted.strip()


def test_diff_marks_the_current_stages_rows_and_show_writes_its_picture(tmp_path, capsys):
    from pipeline.images.files import read_image

    (tmp_path / "s.txt").write_text(f"object cube\nstage viewport\ndiff\nshow {tmp_path}\nquit\n")
    assert main(["debug", "--size", "80x60", "--script", str(tmp_path / "s.txt")]) == 0
    out = capsys.readouterr().out
    marked = [line for line in out.splitlines() if line.startswith("> ")]
    assert marked and all(line[2:].startswith("window") for line in marked)
    assert "PASS: every stage within its tolerance" in out
    picture = tmp_path / "cube_window.png"
    assert str(picture) in out and read_image(picture).shape[:2] == (480, 640)


def test_the_chain_is_built_from_mode_state_and_shader_and_the_stepper_walks_it():
    from pipeline.gl.chain import build_chain

    plain = pl.Program(VS, FS)
    discarding = pl.Program(VS, "in vec4 v_col;\nout vec4 c;\nvoid main() { if (v_col.a < 0.5) discard; c = v_col; }")
    state = pl.RenderState()
    assert str(build_chain("triangles", state, plain, "numpy")) == (
        "clip -> ndc -> viewport -> cull -> rasterise -> interpolate -> depth test -> fragment shader -> blend + write")
    assert "interpolate (compiled) ->" in str(build_chain("triangles", state, plain, "compiled"))
    # A traced draw steps through the reference stages, unless it names the compiled engine (the same records).
    assert build_chain("triangles", state, plain, "auto", trace=True, pixels=1 << 22).engine == "numpy"
    assert build_chain("triangles", state, plain, "compiled", trace=True).engine == "compiled"
    late = build_chain("triangles", state, discarding)
    assert not late.early_z and late.names.index("fragment shader") < late.names.index("depth test")
    assert build_chain("points", state, plain, trace=True).names[3] == "point setup"
    assert build_chain("lines", state, plain, trace=True).names[3] == "line setup"
    # Untraced on the compiled engine, no record between clipping and setup is kept: fused stages.
    assert build_chain("lines", state, plain, "compiled").names[:3] == ["clip", "ndc + viewport", "line setup"]
    assert build_chain("triangles", state, plain, "compiled").names[0] == "clip + ndc + viewport + cull"
    trace = pl.draw(pl.Framebuffer(8, 8), discarding, {"pos": POS, "col": COL}, mode="lines", trace=True)
    assert Stepper(trace).stages == ["fetch", "vertex shader", "assembly", "clip", "ndc", "viewport", "line setup",
                                     "rasterise", "interpolate", "fragment shader", "depth test"]


# Three triangles over one pixel, drawn far, near, middle: which of them pass the depth test depends on whether
# each one's depth is written, so a replay that ignores depth_write or the order shows a different history.
UNEVEN = np.array([[-1, -1, z, 1] for z in (0.6, 0.6, 0.6)] + [[-1, -1, 0.2, 1]] * 3 + [[-1, -1, 0.4, 1]] * 3,
                  np.float32)
UNEVEN[1::3, 0] = 1
UNEVEN[2::3, :2] = (0, 1)
UNEVEN_COL = np.repeat(np.array([[1, 0, 0, 1], [0, 1, 0, 0.7], [0, 0, 1, 0.4]], np.float32), 3, axis=0)


@pytest.mark.parametrize("depth_write", [True, False], ids=["depth writes", "no depth writes"])
def test_pixel_history_replays_the_depth_test_with_and_without_depth_writes(depth_write):
    """With writes on, the middle triangle fails against the near one; with writes off every fragment is tested
    against the cleared depth and passes. The replay ends at llvmpipe's colour either way."""
    program = pl.Program(VS, FS)
    state = pl.RenderState(cull="none", depth_write=depth_write)
    fb = pl.Framebuffer(24, 12)
    trace = pl.draw(fb, program, {"pos": UNEVEN, "col": UNEVEN_COL}, state=state, trace=True)
    x, y = 15, 4                                          # a non-square target, x > height: no x/y swap goes unseen
    history = pixel(trace, x, y)
    ref = reference_draw((24, 12), program, {"pos": UNEVEN, "col": UNEVEN_COL}, state=state)
    np.testing.assert_array_equal(history.final, ref.color[y, x])
    np.testing.assert_array_equal(history.final, fb.color[y, x])
    depths = [f.depth for f in history.fragments]
    np.testing.assert_allclose(depths, [0.8, 0.6, 0.7], rtol=1e-6)         # (z + 1) / 2
    # The depth each fragment met: the buffer's as the earlier fragments left it, by hand.
    met, expected_passed = 1.0, []
    for z in depths:
        expected_passed.append(z < met)
        assert history.fragments[len(expected_passed) - 1].depth_before == pytest.approx(met)
        if z < met and depth_write:
            met = z
    assert [f.depth_passed for f in history.fragments] == expected_passed
    assert all(f.shaded for f in history.fragments if f.depth_passed)
    assert not any(f.shaded or f.color is not None for f in history.fragments if not f.depth_passed)  # early z
    text = str(history).splitlines()
    assert text[0] == f"pixel ({x}, {y}) (window coordinates, row 0 at the bottom)"
    assert [("passed" in line, "FAILED" in line) for line in text[2:-1]] == [(p, not p) for p in expected_passed]
    assert text[-1].split(None, 2) == ["final", "colour", str(ref.color[y, x].tolist())]


def test_pixel_history_of_a_discarding_shader_says_so_and_ends_at_llvmpipes_colour():
    program = pl.Program(VS, "in vec4 v_col;\nout vec4 c;\nvoid main() { if (v_col.a > 0.5 && v_col.a < 0.8) "
                             "discard; c = v_col; }")
    state = pl.RenderState(cull="none", depth_test=None)
    trace = pl.draw(pl.Framebuffer(24, 12), program, {"pos": UNEVEN, "col": UNEVEN_COL}, state=state, trace=True)
    history = pixel(trace, 15, 4)
    ref = reference_draw((24, 12), program, {"pos": UNEVEN, "col": UNEVEN_COL}, state=state)
    np.testing.assert_array_equal(history.final, ref.color[4, 15])
    assert [f.discarded for f in history.fragments] == [False, True, False]
    lines = str(history).splitlines()
    assert lines[3].endswith("(no depth test), discarded by the shader") and "primitive 1" in lines[3]
    assert all(f.shaded for f in history.fragments)          # a late depth test: every fragment is shaded


def _numbers(text: str) -> list[float]:
    import re

    return [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]


def test_report_rows_read_back_as_the_values_they_show(rng):
    """Each row of a vertex report is '(a, b, c, d)': the numbers read back are the record's, to 6 digits."""
    trace = pl.draw(pl.Framebuffer(24, 12), pl.Program(VS, FS), {"pos": UNEVEN, "col": UNEVEN_COL}, trace=True)
    report = vertex(trace, 4)
    lines = str(report).splitlines()[1:]
    for space, value in report.spaces:
        (row,) = [line[2:].removeprefix(space).strip() for line in lines if line[2:].startswith(space + " ")]
        assert row.startswith("(") and row.endswith(")"), row
        np.testing.assert_allclose(_numbers(row), value.astype(float), rtol=1e-5)


def test_shader_traces_of_gl_vertexid_and_of_a_pixel_are_the_invocations_llvmpipe_ran():
    """A vertex shader reading gl_VertexID and a fragment shader reading gl_FragCoord, on a non-square target:
    the traced outputs are llvmpipe's, for that vertex and that pixel."""
    vs = ("in vec4 pos;\nin vec4 col;\nout vec4 v_col;\n"
          "void main() { gl_Position = pos + vec4(0.0, 0.0, 0.05 * float(gl_VertexID), 0.0); v_col = col; }")
    fs = "in vec4 v_col;\nout vec4 c;\nvoid main() { c = vec4(gl_FragCoord.x / 32.0, gl_FragCoord.y / 16.0, 0, 1); }"
    program = pl.Program(vs, fs)
    state = pl.RenderState(cull="none", depth_test=None)
    attributes = {"pos": UNEVEN, "col": UNEVEN_COL}
    fb = pl.Framebuffer(24, 12)
    trace = pl.draw(fb, program, attributes, state=state, trace=True)
    call = pl.DrawCall(program, attributes, state=state)
    gl = run_vertex_shader(program.vertex, attributes, {})
    for i in (2, 7):
        steps = shader_trace(call, trace, vertex=i)
        np.testing.assert_allclose(steps[-1].variables["gl_Position"], gl["gl_Position"][i], rtol=1e-6)
    # Indexed, skipping vertex 0: the vertex fetched first is gl_VertexID 1, and its trace says so.
    indices = np.array([2, 1, 3], np.uint32)
    indexed = pl.draw(pl.Framebuffer(24, 12), program, attributes, indices=indices, state=state, trace=True)
    steps = shader_trace(pl.DrawCall(program, attributes, indices=indices, state=state), indexed, vertex=1)
    np.testing.assert_allclose(steps[-1].variables["gl_Position"], gl["gl_Position"][1], rtol=1e-6)
    ref = reference_draw((24, 12), program, attributes, state=state)
    x, y = 19, 3
    c = shader_trace(call, trace, pixel=(x, y))[-1].variables["c"]
    np.testing.assert_array_equal(np.round(np.asarray(c) * 255), ref.color[y, x])


def test_session_pixel_shader_and_glsl_find_an_object_that_is_not_the_last_on_a_non_square_frame(tmp_path, capsys):
    """On a 96 x 72 frame of two cubes, a pixel only the first cube covers: 'pixel' gives that object's history
    and the frame's colour, 'shader pixel' and 'glsl pixel' find the first object's fragment, 'continue' runs to
    the end and shows where; bad requests are one-line errors."""
    from tests.debug.test_pictures import ABOVE_BELOW

    scene_file = tmp_path / "two.toml"
    scene_file.write_text(ABOVE_BELOW)
    frame = pl.render(pl.load_scene(text=ABOVE_BELOW))
    color = frame.framebuffer.color
    red = (color[..., 0] > 100) & (color[..., 2] < 60)
    y, x = (int(v) for v in np.argwhere(red)[len(np.argwhere(red)) // 2])     # window coordinates, row 0 at the bottom
    assert x > frame.framebuffer.height or y > 36, "the pixel tells x from y"
    script = tmp_path / "s.txt"
    script.write_text(f"pixel {x} {y}\nshader pixel {x} {y}\nglsl pixel {x} {y}\ncontinue\nglsl end\n"
                      "glsl pixel 0 0\nglsl frobnicate\nshader frobnicate\nquit\n")
    assert main(["debug", str(scene_file), "--script", str(script)]) == 0
    out = capsys.readouterr().out
    assert "object 0 (above):" in out and "object 1 (below)" not in out
    assert f"framebuffer colour {color[y, x].tolist()}" in out
    assert "object above:\ninvocation" in out
    started = out.split(f"(pipeline) glsl pixel {x} {y}\n", 1)[1].splitlines()[0]
    lines_run = len(shader_trace(frame.objects[0].call, pl.render(pl.load_scene(text=ABOVE_BELOW), trace=True)
                                 .objects[0].trace, pixel=(x, y)))
    assert started.endswith(f": {lines_run} lines run; 'step', 'next', 'finish', 'back', 'continue', "
                            "'break LINE [if COND]', 'watch EXPR', 'glsl end'")
    ran = out.split("(pipeline) continue\n", 1)[1].splitlines()
    assert ran[0].startswith("ran to the end; last line ") and ran[1].startswith(f"main: line {ran[0].split()[-1]}: ")
    errors = [line for line in out.splitlines() if line.startswith("error:")]
    assert errors == ["error: no object shaded a fragment at pixel (0, 0)",
                      "error: use 'glsl pixel X Y', 'glsl vertex I' or 'glsl end'",
                      "error: use 'shader vertex I' or 'shader pixel X Y'"]


def test_check_draw_finds_gl_vertexid_division_by_zero_and_negative_modulo_on_every_fragment_llvmpipe_drew():
    """The vertex shader divides by gl_VertexID - 1 (zero for vertex 1 only, fetched first by an index array that
    skips vertex 0: the example names gl_VertexID 1, not the row); the fragment shader takes % of a negative uniform on every fragment,
    which llvmpipe's coverage counts; a single point is a chunk of one fragment."""
    from pipeline.debug.steps import check_draw

    vs = ("in vec4 pos;\nin vec4 col;\nflat out int r;\n"
          "void main() {\n    r = 100 / (gl_VertexID - 1);\n    gl_Position = pos;\n}")
    fs = "flat in int r;\nuniform int d;\nout vec4 c;\nvoid main() {\n    int q = int(gl_FragCoord.x) % d;\n" \
         "    c = vec4(float(q + r), 0, 0, 1);\n}"
    program = pl.Program(vs, fs)
    state = pl.RenderState(cull="none", depth_test=None)
    attributes = {"pos": np.concatenate([UNEVEN[6:7], UNEVEN[:3]]), "col": UNEVEN_COL[:4]}
    indices = np.array([2, 1, 3], np.uint32)
    call = pl.DrawCall(program, attributes, {"d": -3}, indices, state=state)
    trace = pl.draw(pl.Framebuffer(24, 12), program, attributes, {"d": -3}, indices, state=state, trace=True)
    ref = reference_draw((24, 12), program, attributes, {"d": -3}, indices, state=state, clear_color=(0, 0, 1, 1))
    covered = ref.color[..., 2] == 0
    division, modulo = check_draw(call, trace)
    assert (division.rule, division.line, division.count) == ("integer division by zero", 5, 1)
    assert division.examples == [1]                   # gl_VertexID 1, fetched as row 0
    assert (modulo.rule, modulo.line, modulo.count) == ("% with a negative operand", 5, covered.sum())
    assert all(covered[y, x] for x, y in modulo.examples) and len(modulo.examples) > 1
    point = {"pos": np.array([[0.3, -0.4, 0, 1]], np.float32), "col": UNEVEN_COL[:1]}
    one = pl.draw(pl.Framebuffer(24, 12), program, point, {"d": -3}, mode="points", state=state, trace=True)
    drawn = reference_draw((24, 12), program, point, {"d": -3}, mode="points", state=state, clear_color=(0, 0, 1, 1))
    (y, x), = np.argwhere(drawn.color[..., 2] == 0)
    findings = check_draw(pl.DrawCall(program, point, {"d": -3}, mode="points", state=state), one)
    assert [(f.rule, f.count, f.examples) for f in findings] == [("% with a negative operand", 1, [(x, y)])]


def test_a_draw_traced_without_records_is_refused_with_how_to_keep_them():
    from pipeline.errors import InputError

    untraced = pl.draw(pl.Framebuffer(4, 4), pl.Program(VS, FS), {"pos": POS, "col": COL})
    for query in (lambda: vertex(untraced, 0), lambda: primitive(untraced, 0), lambda: pixel(untraced, 1, 1),
                  lambda: Stepper(untraced)):
        with pytest.raises(InputError, match=r"^this DrawTrace kept no records: draw with trace=True$"):
            query()


def test_every_stage_a_chain_can_have_has_its_space_and_diff_rows():
    """'show' and 'diff' know each stage the stepper can stop at: polygon mode's and polygon offset's too."""
    from pipeline.debug.session import _DIFF_ROWS, _SPACE_OF_STAGE
    from pipeline.gl.chain import build_chain

    plain = pl.Program(VS, FS)       # traced chains, as the debugger has them (untraced ones may fuse stages)
    chains = [build_chain(mode, pl.RenderState(), plain, trace=True) for mode in ("points", "lines", "triangles")]
    chains += [build_chain("triangles", pl.RenderState(polygon_mode=m, polygon_offset=(1.0, 1.0)), plain, trace=True)
               for m in ("fill", "line", "point")]
    names = {name for chain in chains for name in chain.names if name != "blend + write"}
    assert {"polygon mode", "polygon offset", "point setup", "line setup"} <= names
    assert names <= set(_SPACE_OF_STAGE) and names <= set(_DIFF_ROWS)


def test_glsl_and_shader_pixel_let_a_shaders_own_error_through_as_one_line(tmp_path, capsys, monkeypatch):
    """'glsl pixel' and 'shader pixel' look for the object drawn last on the pixel; an error of the shader's trace
    there (its watchdog, here) is that error's one line, not 'no object shaded a fragment', and the session
    goes on. A pixel no object covers still says so."""
    from pipeline.glsl.executor.watchdog import ShaderTimeout
    from tests.debug.test_pictures import ABOVE_BELOW

    def timed_out(self, *args, **kwargs):
        raise ShaderTimeout("lit.frag", 12, 0, "30 s")

    scene_file = tmp_path / "two.toml"
    scene_file.write_text(ABOVE_BELOW)
    frame = pl.render(pl.load_scene(text=ABOVE_BELOW))
    y, x = (int(v) for v in np.argwhere(frame.framebuffer.color[..., 0] > 100)[0])
    monkeypatch.setattr(pl.glsl.Shader, "trace", timed_out)
    script = tmp_path / "s.txt"
    script.write_text(f"glsl pixel {x} {y}\nshader pixel {x} {y}\nglsl pixel 0 0\nstages\nquit\n")
    assert main(["debug", str(scene_file), "--script", str(script)]) == 0
    out = capsys.readouterr().out
    errors = [line for line in out.splitlines() if line.startswith("error:")]
    timeout = ("error: lit.frag:12: this loop was still running in invocation 0 after 30 s: stopped by the watchdog "
               "(pass watchdog=Watchdog(...) to allow more)")
    assert errors == [timeout, timeout, "error: no object shaded a fragment at pixel (0, 0)"]
    assert "fetch" in out.split("(pipeline) stages\n", 1)[1]         # the session went on


@pytest.mark.parametrize("mode", ["lines", "points"])
def test_primitive_report_of_a_line_or_a_point_has_no_area_or_facing(mode):
    # GL's facing is of polygons only: lines and points are always front-facing and have no area to report.
    trace = pl.draw(pl.Framebuffer(16, 16), pl.Program(VS, FS), {"pos": POS, "col": COL}, mode=mode,
                    state=pl.RenderState(cull="none"), trace=True)
    report = primitive(trace, 0)
    assert report.signed_area is None and report.facing is None and report.clipped_into == 1
