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

    def read_until_prompt(limit: float = 120.0) -> None:
        nonlocal out
        end = time.monotonic() + limit
        while not out.rstrip().endswith(b"(pipeline)") and time.monotonic() < end:
            if select.select([master], [], [], 0.5)[0]:
                try:
                    out += os.read(master, 65536)
                except OSError:
                    return

    for command in commands:
        read_until_prompt()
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
    assert build_chain("points", state, plain).names[3] == "point setup"
    assert build_chain("lines", state, plain).names[3] == "line setup"
    trace = pl.draw(pl.Framebuffer(8, 8), discarding, {"pos": POS, "col": COL}, mode="lines", trace=True)
    assert Stepper(trace).stages == ["fetch", "vertex shader", "assembly", "clip", "ndc", "viewport", "line setup",
                                     "rasterise", "interpolate", "fragment shader", "depth test"]


def test_every_stage_a_chain_can_have_has_its_space_and_diff_rows():
    """'show' and 'diff' know each stage the stepper can stop at: polygon mode's and polygon offset's too."""
    from pipeline.debug.session import _DIFF_ROWS, _SPACE_OF_STAGE
    from pipeline.gl.chain import build_chain

    plain = pl.Program(VS, FS)
    chains = [build_chain(mode, pl.RenderState(), plain) for mode in ("points", "lines", "triangles")]
    chains += [build_chain("triangles", pl.RenderState(polygon_mode=m, polygon_offset=(1.0, 1.0)), plain)
               for m in ("fill", "line", "point")]
    names = {name for chain in chains for name in chain.names if name != "blend + write"}
    assert {"polygon mode", "polygon offset", "point setup", "line setup"} <= names
    assert names <= set(_SPACE_OF_STAGE) and names <= set(_DIFF_ROWS)
