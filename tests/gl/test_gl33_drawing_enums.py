"""GL 3.3 core's drawing commands and the state they read, each either drawn against llvmpipe by a test of
tests/gl/test_drawing_commands.py or left out with its reason in the README."""

from pathlib import Path

from tests.gl import test_drawing_commands as drawing

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()

# Every drawing command and drawing-state enum of GL 3.3 core (and GL_PRIMITIVE_RESTART_FIXED_INDEX, GL 4.3,
# and the base instance of GL 4.2, which llvmpipe has), with the test that diffs it.
COVERED = {
    "glDrawArrays": "test_base_vertex_and_multi_draw",
    "glDrawElements": "test_primitive_restart",
    "glDrawArraysInstanced": "test_instanced_draws_with_divisors_and_base_instance",
    "glDrawElementsInstanced": "test_instanced_draws_with_divisors_and_base_instance",
    "glDrawElementsBaseVertex": "test_base_vertex_and_multi_draw",
    "glDrawElementsInstancedBaseVertex": "test_instanced_draws_with_divisors_and_base_instance",
    "glDrawArraysInstancedBaseInstance": "test_instanced_draws_with_divisors_and_base_instance",
    "glMultiDrawArrays": "test_base_vertex_and_multi_draw",
    "glMultiDrawElements": "test_base_vertex_and_multi_draw",
    "glMultiDrawElementsBaseVertex": "test_base_vertex_and_multi_draw",
    "glVertexAttribDivisor": "test_instanced_draws_with_divisors_and_base_instance",
    "GL_PRIMITIVE_RESTART": "test_primitive_restart",
    "glPrimitiveRestartIndex": "test_primitive_restart",
    "GL_PRIMITIVE_RESTART_FIXED_INDEX": "test_primitive_restart",
    "GL_FIRST_VERTEX_CONVENTION": "test_provoking_vertex_first_and_last",
    "GL_LAST_VERTEX_CONVENTION": "test_provoking_vertex_first_and_last",
    "GL_FILL": "test_provoking_vertex_first_and_last",
    "GL_LINE": "test_polygon_mode_draws_edges_or_corners_after_clipping_and_culling",
    "GL_POINT": "test_polygon_mode_draws_edges_or_corners_after_clipping_and_culling",
    **{f"GL_{mode.upper()}": "test_provoking_vertex_first_and_last" for mode in drawing.MODES},
}
LEFT_OUT = ("glDrawRangeElements", "glDrawRangeElementsBaseVertex", "GL_LINES_ADJACENCY",
            "GL_LINE_STRIP_ADJACENCY", "GL_TRIANGLES_ADJACENCY", "GL_TRIANGLE_STRIP_ADJACENCY")
GL33_DRAWING = {
    "glDrawArrays", "glDrawElements", "glDrawRangeElements", "glDrawArraysInstanced", "glDrawElementsInstanced",
    "glDrawElementsBaseVertex", "glDrawRangeElementsBaseVertex", "glDrawElementsInstancedBaseVertex",
    "glMultiDrawArrays", "glMultiDrawElements", "glMultiDrawElementsBaseVertex", "glVertexAttribDivisor",
    "GL_PRIMITIVE_RESTART", "glPrimitiveRestartIndex", "GL_FIRST_VERTEX_CONVENTION", "GL_LAST_VERTEX_CONVENTION",
    "GL_FILL", "GL_LINE", "GL_POINT", "GL_POINTS", "GL_LINES", "GL_LINE_STRIP", "GL_LINE_LOOP", "GL_TRIANGLES",
    "GL_TRIANGLE_STRIP", "GL_TRIANGLE_FAN", "GL_LINES_ADJACENCY", "GL_LINE_STRIP_ADJACENCY",
    "GL_TRIANGLES_ADJACENCY", "GL_TRIANGLE_STRIP_ADJACENCY",
}


def test_every_drawing_enum_is_diffed_or_left_out_in_the_readme():
    assert GL33_DRAWING <= set(COVERED) | set(LEFT_OUT)
    for name, test in COVERED.items():
        assert callable(getattr(drawing, test, None)), f"{name}: no test {test}"
    for name in LEFT_OUT:
        assert name in README, f"{name} is left out, so the README must say why"
