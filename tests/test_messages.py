"""Messages and reports that tell a newcomer what to write and whether a comparison passed."""

import os
from dataclasses import replace

import numpy as np
import pytest

import pipeline as pl
import pipeline.reference.diff as diff_module
from pipeline import orientation
from pipeline import transforms as tf
from pipeline.gl.program import Program
from pipeline.glsl import compile_shader
from pipeline.glsl.shader import TransposedMatrixWarning
from pipeline.reference.diff import diff_draw

VS = "in vec4 pos;\nuniform mat4 m;\nvoid main() { gl_Position = m * pos; }"
FS = "out vec4 c;\nvoid main() { c = vec4(1.0, 0.5, 0.25, 1.0); }"
TRIANGLE = {"pos": np.array([[-0.8, -0.7, 0.1, 1], [0.7, -0.6, 0.2, 1], [0.1, 0.8, 0.3, 1]], np.float32)}


def test_uniform_shape_message_names_the_glsl_shape():
    vs = compile_shader(VS, "vertex")
    with pytest.raises(ValueError, match=r"uniform 'm' is mat4 and must have shape \(4, 4\) \(m\[row, col\]\), "
                                         r"got shape \(3, 3\)"):
        vs.run({"pos": TRIANGLE["pos"]}, {"m": np.eye(3)})


def test_a_transposed_looking_matrix_is_warned_about():
    vs = compile_shader(VS, "vertex")
    with pytest.warns(TransposedMatrixWarning, match=r"looks transposed") as warned:
        vs.run({"pos": TRIANGLE["pos"]}, {"m": tf.translate(1, 2, 3).T})
    assert not warned[0].filename.startswith(os.path.dirname(pl.__file__))   # the caller's line, not the package's
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        vs.run({"pos": TRIANGLE["pos"]}, {"m": tf.translate(1, 2, 3)})          # row-major: no warning


def test_upper_case_euler_order_says_what_to_write():
    with pytest.raises(ValueError, match=r"scipy's 'XYZ' is order='xyz' with intrinsic=True here"):
        orientation.euler_to_matrix([10, 20, 30], "XYZ")


def test_points_and_vectors_from_rows():
    rows = np.arange(6.0).reshape(2, 3)
    np.testing.assert_array_equal(tf.point(rows), [[0, 1, 2, 1], [3, 4, 5, 1]])
    np.testing.assert_array_equal(tf.vector(rows[0]), [0, 1, 2, 0])
    with pytest.raises(ValueError, match=r"point takes x, y and z, or one \(\.\.\., 3\) array"):
        tf.point(1, 2)


def test_diff_report_has_tolerances_a_verdict_and_both_images(monkeypatch):
    program = Program(VS, FS)
    report = diff_draw((32, 24), program, TRIANGLE, {"m": np.eye(4)})
    assert report.passed and str(report).endswith("PASS: every stage within its tolerance")
    assert all(stage.tolerance for stage in report.stages)
    assert report.reference.color.shape == report.ours.color.shape == (24, 32, 4)
    assert (report.reference.color == report.ours.color).all()

    real = diff_module.shade_vertices

    def nudged(*args, **kwargs):          # our vertex stage made wrong by 1e-3 in x
        shaded = real(*args, **kwargs)
        return replace(shaded, pos_clip=shaded.pos_clip + np.float32([1e-3, 0, 0, 0]))

    monkeypatch.setattr(diff_module, "shade_vertices", nudged)
    report = diff_draw((32, 24), program, TRIANGLE, {"m": np.eye(4)})
    assert not report.passed and not report.stage("clip coordinates").passed
    assert report.stage("clip coordinates").differing == 3
    assert "FAIL: clip coordinates" in str(report).splitlines()[-1]


@pytest.mark.parametrize("make", [
    lambda: pl.RenderState(viewport=(0, 0, np.float64(-1.0), 4)),
    lambda: pl.RenderState(depth_range=(np.float64(0.5), np.float64("nan"))),
    lambda: pl.Texture(np.zeros((2, 2), np.uint8), border_color=np.array([np.nan, -0.0, 0, 0])),
    lambda: pl.Framebuffer(4, 4).clear((np.float32(0.5), np.float32("inf"), -0.0, 1.0)),
    lambda: tf.rotate(np.array([0.0, -0.0, 0.0]), 10),
], ids=["viewport", "depth range", "border colour", "clear colour", "rotation axis"])
def test_messages_show_numbers_plainly(make):
    """Values given as NumPy scalars or arrays read as numbers: no np.float64(...), no -0., no [0. 0. 0.]."""
    with pytest.raises(ValueError) as info:
        make()
    message = str(info.value)
    assert "np." not in message and "-0." not in message and "[" not in message, message


def test_debugger_reports_show_zero_without_a_sign():
    from pipeline.debug.steps import vertex

    pos = np.array([[-0.0, 0.5, -0.0, 1.0], [0.5, -0.5, 0.0, 1.0], [-0.5, -0.5, 0.0, 1.0]], np.float32)
    program = pl.Program("in vec4 pos;\nout vec2 t;\nvoid main() { gl_Position = pos; t = -pos.xz; }",
                         "in vec2 t;\nout vec4 c;\nvoid main() { c = vec4(t, 0.0, 1.0); }")
    trace = pl.draw(pl.Framebuffer(8, 8), program, {"pos": pos}, trace=True)
    text = str(vertex(trace, 1))
    assert "(0.5, -0.5, 0, 1)" in text and "-0," not in text and "-0)" not in text, text
