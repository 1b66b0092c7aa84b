"""The stage diff (pipeline.reference.diff): every varying reported, integers exactly, and a difference a stage
inherits from the clip coordinates counted apart from one it makes."""

import numpy as np

import pipeline as pl
import pipeline.reference.diff as diff_module
from pipeline.reference.diff import diff_draw, float_diff

VS = """#version 330 core
in vec4 pos;
flat out int k;
flat out uint u;
out vec2 v;
void main() { gl_Position = pos; k = gl_VertexID * 3 - 7; u = uint(gl_VertexID) * 1000003u; v = pos.xy; }
"""
FS = """#version 330 core
flat in int k;
flat in uint u;
in vec2 v;
out vec4 c;
void main() { c = vec4(float(k & 7) / 7.0, float(u % 5u) / 5.0, v * 0.5 + 0.5); }
"""
POS = np.array([[-0.9, -0.9, 0, 1], [0.9, -0.8, 0, 1], [0.0, 0.9, 0, 1],
                [-0.5, 0.2, 0.5, 1], [0.7, 0.6, 0.5, 1], [-0.2, -0.7, 0.5, 1]], np.float32)


def test_integer_varyings_are_reported_exactly_at_both_ends():
    report = diff_draw((32, 24), pl.Program(VS, FS), {"pos": POS}, state=pl.RenderState(cull="none"))
    names = [s.stage for s in report.stages]
    for name in ("k", "u", "v"):
        assert f"varying {name}" in names and f"interpolated {name}" in names, names
    for name in ("k", "u"):
        for stage in (report.stage(f"varying {name}"), report.stage(f"interpolated {name}")):
            assert stage.compared > 0 and stage.differing == 0 and stage.max_error == 0 and stage.tolerance == "exact"
    assert report.passed, str(report)


def test_an_integer_varying_that_differs_fails_its_row(monkeypatch):
    real = diff_module.run_vertex_shader

    def off_by_one(*args, **kwargs):
        out = real(*args, **kwargs)
        out["k"] = out["k"] + (np.arange(len(out["k"])) == 4)         # vertex 4's k one more on llvmpipe's side
        return out

    monkeypatch.setattr(diff_module, "run_vertex_shader", off_by_one)
    report = diff_draw((32, 24), pl.Program(VS, FS), {"pos": POS}, state=pl.RenderState(cull="none"))
    stage = report.stage("varying k")
    assert stage.differing == 1 and stage.max_error == 1 and stage.first[0][0] == 4


def test_a_window_difference_inherited_from_the_clip_coordinates_does_not_fail_the_window_row(monkeypatch):
    """llvmpipe's gl_Position 2 ULP away (within the clip tolerance) on vertices near the left edge, where the
    viewport transform (x_ndc + 1) * w / 2 turns it into many ULP of window x: inherited, not failed."""
    pos = np.array([[-0.99999, -0.5, 0, 1], [0.5, -0.5, 0, 1], [-0.99998, 0.5, 0, 1]], np.float32)
    real = diff_module.run_vertex_shader

    def two_ulp_apart(*args, **kwargs):
        out = real(*args, **kwargs)
        p = out["gl_Position"].astype(np.float32)
        p[:, 0] = np.nextafter(np.nextafter(p[:, 0], np.float32(1)), np.float32(1))
        out["gl_Position"] = p
        return out

    monkeypatch.setattr(diff_module, "run_vertex_shader", two_ulp_apart)
    report = diff_draw((64, 48), pl.Program(VS, FS), {"pos": pos}, state=pl.RenderState(cull="none"))
    assert report.stage("clip coordinates").passed
    window = report.stage("window (w > 0)")
    assert window.max_error > 4 and window.differing == 0 and window.inherited >= 2, str(window)
    assert "inherited" in str(window)


def test_float_diff_counts_beyond_tolerance_as_inherited_only_where_the_inputs_differed():
    ours = np.array([[1.0], [2.0], [3.0]], np.float32)
    theirs = ours + np.array([[0.0], [1e-3], [1e-3]], np.float32)
    stage = float_diff("x", ours, theirs, upstream=np.array([False, True, False]))
    assert (stage.differing, stage.inherited) == (1, 1) and stage.first[0][0] == 2
