"""``pipeline diff SCENE``: each object's draw compared with llvmpipe, stage by stage, geometry stages included.

Each object is drawn alone (on the scene's background) by
:func:`pipeline.reference.diff.diff_draw`. In front of its rows come the
world and view coordinates: our NumPy geometry stage against a probe
vertex shader that llvmpipe runs with the object's own mM and mV, read back
by transform feedback.
"""

from __future__ import annotations

from pipeline.gl.stages.geometry import model_to_clip
from pipeline.glsl import compile_shader
from pipeline.reference.diff import DiffReport, diff_draw, float_diff
from pipeline.reference.shaders import run_vertex_shader
from pipeline.scene.scene import Scene

_PROBE = """#version 330 core
in vec4 vPosition;
uniform mat4 mM;
uniform mat4 mV;
out vec4 probe_world;
out vec4 probe_view;
void main() {
    probe_world = mM * vPosition;
    probe_view = mV * probe_world;
    gl_Position = probe_view;
}
"""


def diff_scene(scene: Scene, time: float | None = None, only: int | None = None) -> list[tuple[str, DiffReport]]:
    """(object name, report) for every object of ``scene`` (or object ``only``) at ``time`` (None: the scene's
    still time)."""
    time = scene.spec.animation.time if time is None else time
    probe = compile_shader(_PROBE, "vertex")
    view = scene.view_matrix(time)
    out = []
    for index, (obj, call) in enumerate(zip(scene.objects, scene.draw_calls(time))):
        if only is not None and index != only:
            continue
        model = scene.model_matrix(index, time)
        geometry = model_to_clip(obj.mesh.positions, model, view, scene.projection_matrix())
        gl = run_vertex_shader(probe, {"vPosition": geometry.pos_model}, {"mM": model, "mV": view})
        report = diff_draw(scene.size, call.program, call.attributes, call.uniforms, call.indices, call.mode,
                           call.state, clear_color=scene.background, instances=call.instances,
                           divisors=call.divisors, depth_format=scene.spec.output.depth)
        report.stages[:0] = [float_diff("world coordinates", geometry.pos_world, gl["probe_world"]),
                             float_diff("view coordinates", geometry.pos_view, gl["probe_view"])]
        out.append((obj.name, report))
    return out
