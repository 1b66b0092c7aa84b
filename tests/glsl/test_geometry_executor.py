"""The executor's geometry shaders, run on their own: each invocation's emitted vertices in order (an
emit in a loop with per-invocation trip counts, EndPrimitive, max_vertices), gl_InvocationID, and the
compiled engine's fallback to the executor with its reason. (Against llvmpipe: tests/gl/test_geometry_shader.py.)"""

import numpy as np

from pipeline.glsl import compile_shader

SOURCE = """#version 400 core
layout(points, invocations = 2) in;
layout(line_strip, max_vertices = 4) out;
in float count[];
out float value;
void main() {
    for (int k = 0; k < int(count[0]); k++) {       // each invocation its own number of emits
        gl_Position = gl_in[0].gl_Position + vec4(float(k), 0.0, 0.0, 0.0);
        value = float(100 * gl_PrimitiveIDIn + 10 * gl_InvocationID + k);
        EmitVertex();
        if (k == 1) EndPrimitive();
    }
}
"""


def test_each_invocation_emits_its_own_list_in_order_up_to_max_vertices():
    shader = compile_shader(SOURCE, "geometry")
    assert (shader.layout.input, shader.layout.output, shader.layout.max_vertices, shader.layout.invocations) == \
        ("points", "line_strip", 4, 2)
    counts = np.float32([[3], [0], [6]])                 # primitive 2 asks for 6: 4 are emitted
    out = shader.run({"count": counts}, builtins={"gl_Position": np.zeros((3, 1, 4), np.float32),
                                                  "gl_PrimitiveIDIn": np.arange(3, dtype=np.int32)})
    assert out.emitted.tolist() == [[3, 3], [0, 0], [4, 4]]
    assert out["value"].tolist() == [0, 1, 2, 10, 11, 12, 200, 201, 202, 203, 210, 211, 212, 213]
    assert out.primitive.tolist() == [0] * 6 + [2] * 8
    assert out.invocation.tolist() == [0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 1, 1, 1, 1]
    assert out.strip.tolist() == [0, 0, 1, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 1]
    assert out.strip_starts.tolist() == [0, 2, 3, 5, 6, 8, 10, 12]
    assert out["gl_Position"][:3, 0].tolist() == [0, 1, 2]


def test_the_compiled_engine_runs_a_geometry_shader_on_the_executor_and_says_why():
    shader = compile_shader(SOURCE, "geometry")
    assert shader.engine == "numpy" and "geometry shaders are not compiled" in shader.engine_reason
    given = {"count": np.float32([[2]])}
    builtins = {"gl_Position": np.zeros((1, 1, 4), np.float32)}
    ours, compiled = shader.run(given, builtins=builtins), shader.run(given, builtins=builtins, engine="compiled")
    assert ours["value"].tolist() == compiled["value"].tolist() == [0, 1, 10, 11]
