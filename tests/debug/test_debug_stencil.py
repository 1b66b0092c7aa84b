"""The debugger on the per-fragment state: a stencil outline's pixel history, and the stencil row of the diff."""

import numpy as np

from pipeline.cli import main
from pipeline.data import scene_path
from pipeline.reference.diff import diff_draw
from pipeline.scene import load_scene, render


def test_the_session_shows_the_stencil_of_an_outlined_pixel(tmp_path, capsys):
    """A pixel of the ball's outline: the ball wrote no 1 there, so the outline's stencil test passed."""
    scene = load_scene(scene_path("stencil_outline.toml")).resized(160, 120)
    fb = render(scene).framebuffer
    rim = np.argwhere((fb.stencil == 0) & (fb.color[..., 0] == 255) & (np.arange(160)[None, :] > 80))
    y, x = (int(v) for v in rim[0])
    script = tmp_path / "s.txt"
    script.write_text(f"pixel {x} {y}\nquit\n")
    assert main(["debug", str(scene_path("stencil_outline.toml")), "--size", "160x120", "--script", str(script)]) == 0
    out = capsys.readouterr().out
    assert "(ball outline)" in out and "stencil (front) 0 -> 0" in out
    assert f"stencil {int(fb.stencil[y, x])}" in out.splitlines()[-2]


def test_diff_draw_compares_the_stencil_buffers(rng):
    from pipeline.gl.program import Program
    from pipeline.gl.state import RenderState, Stencil

    program = Program("in vec4 pos;\nvoid main() { gl_Position = pos; }", "out vec4 c;\nvoid main() { c = vec4(1); }")
    xy = rng.uniform(-1.3, 1.3, (24, 2))
    pos = np.concatenate([xy, rng.uniform(-0.9, 0.9, (24, 1)), np.ones((24, 1))], 1).astype(np.float32)
    state = RenderState(cull="none", stencil=Stencil("always", 3, dppass="incr"), polygon_offset=(1.0, 1.0))
    report = diff_draw((40, 30), program, {"pos": pos}, state=state, depth_format="depth24_stencil8")
    rows = {s.stage: s for s in report.stages}
    assert rows["stencil"].compared == 1200 and rows["stencil"].differing == 0
    assert all(s.differing == 0 for s in report.stages)
