"""The GLSL interface classes that the language corpus draws whole, checked one rule at a time:
uniform initializers, struct and block varyings, linking rules, clip distances, denormals and the
source adaptations of pipeline.glsl.frontend.adapt."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline import Framebuffer, Program, RenderState, draw
from pipeline.errors import InputError
from pipeline.gl.program import LinkError
from pipeline.glsl import compile_shader
from pipeline.glsl.frontend.compiler import ShaderCompileError
from pipeline.reference.diff import diff_draw
from pipeline.reference.draw import reference_coverage
from pipeline.reference.shaders import run_vertex_shader

BLOCKS_VS = """#version 330 core
in vec4 p;
struct S { float f; vec2 v; };
out S s;
out S sa[2];
out Blk { flat int i; noperspective vec3 x; mat2 m; } ifc;
out Blk2 { vec4 y; };
out Blk3 { float z; } arr[2];
void main() {
    s = S(p.x, p.yz); sa[0] = S(1.0, p.xy); sa[1] = S(p.w, p.zw);
    ifc.i = gl_VertexID; ifc.x = p.xyz; ifc.m = mat2(p); y = p.wzyx; arr[0].z = p.z; arr[1].z = p.y;
    gl_Position = p;
}
"""


def test_struct_and_block_varyings_are_named_as_gl_names_them():
    shader = compile_shader(BLOCKS_VS, "vertex")
    names = [n for n, s in shader.interface.outputs.items() if s.builtin is None]
    assert names == ["s.f", "s.v", "sa[0].f", "sa[0].v", "sa[1].f", "sa[1].v", "Blk.i", "Blk.x", "Blk.m", "y",
                     "Blk3[0].z", "Blk3[1].z"]
    outs = shader.interface.outputs
    assert (outs["Blk.i"].interpolation, outs["Blk.x"].interpolation, outs["Blk.m"].interpolation) == (
        "flat", "noperspective", "smooth")
    p = np.arange(12, dtype=np.float32).reshape(3, 4)
    out = shader.run({"p": p})
    assert np.array_equal(out["sa[1].v"], p[:, 2:]) and np.array_equal(out["Blk.i"], [0, 1, 2])
    assert np.array_equal(out["Blk.m"], np.swapaxes(p.reshape(3, 2, 2), 1, 2))     # m[row, col]
    # Transform feedback captures them under the same names, with the same values.
    gl = run_vertex_shader(shader, {"p": p}, {})
    for name in names:
        assert np.array_equal(out[name], gl[name]), name


def test_arrays_of_matrices_come_back_row_by_column():
    shader = compile_shader("#version 330 core\nin vec4 p;\nout mat2x3 m[2];\n"
                            "void main() { m[0] = mat2x3(1, 2, 3, 4, 5, 6); m[1] = mat2x3(p.xyz, p.wzy); gl_Position = p; }",
                            "vertex")
    out = shader.run({"p": np.ones((1, 4), np.float32)})["m"]
    assert out.shape == (1, 2, 3, 2)
    assert out[0, 0].tolist() == [[1, 4], [2, 5], [3, 6]]       # column 0 is (1, 2, 3)


def test_a_struct_varying_runs_through_diff_draw():
    fs = ("#version 330 core\nstruct S { float f; vec2 v; };\nin S s;\nin Blk { flat int i; noperspective vec3 x; "
          "mat2 m; } ifc;\nout vec4 o;\nvoid main() { o = vec4(s.f, s.v.y, ifc.x.z, ifc.m[1][0]); }")
    program = Program(BLOCKS_VS, fs)
    tri = np.array([[-0.9, -0.9, 0, 1], [0.9, -0.9, 0.2, 1.5], [-0.9, 0.9, -0.3, 0.8]], np.float32)
    report = diff_draw((16, 16), program, {"p": tri}, state=RenderState(cull="none"))
    assert report.passed, str(report)
    assert any(row.stage == "varying s.f" for row in report.stages)


def test_uniform_initializers_are_the_values_until_set():
    shader = compile_shader("#version 330 core\nin vec4 p;\nuniform float k = 2.5;\nuniform mat2 m = mat2(1, 2, 3, 4);\n"
                            "out vec2 r;\nvoid main() { r = k * m[1]; gl_Position = p; }", "vertex")
    assert shader.uniform_defaults["m"].tolist() == [[1, 3], [2, 4]]          # m[row, col]
    p = np.zeros((1, 4), np.float32)
    assert shader.run({"p": p})["r"].tolist() == [[7.5, 10.0]]
    assert shader.run({"p": p}, {"k": 1.0})["r"].tolist() == [[3.0, 4.0]]


def test_an_initializer_in_one_stage_holds_in_both_and_two_must_agree():
    vs = "#version 330 core\nin vec4 p;\nuniform float k;\nflat out float r;\nvoid main() { r = k; gl_Position = p; }"
    fs = "#version 330 core\nflat in float r;\nuniform float k = 0.5;\nout vec4 o;\nvoid main() { o = vec4(r, k, 0, 1); }"
    program = Program(vs, fs)
    fb = Framebuffer(4, 4)
    draw(fb, program, {"p": np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)},
         state=RenderState(cull="none"))
    assert fb.color[0, 0].tolist() == [128, 128, 0, 255]
    with pytest.raises(LinkError, match="uniform 'k' is initialised to 0.25 .* but to 0.5"):
        Program(vs.replace("uniform float k;", "uniform float k = 0.25;"), fs)
    same = Program(vs.replace("uniform float k;", "uniform float k = 0.5;"), fs)    # the same value: it links
    fb = Framebuffer(4, 4)
    draw(fb, same, {"p": np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)},
         state=RenderState(cull="none"))
    assert fb.color[0, 0].tolist() == [128, 128, 0, 255]


@pytest.mark.parametrize("version, links", [("330 core", False), ("430", False), ("440", True), ("450", True)])
def test_interpolation_qualifiers_must_match_before_glsl_440(version, links):
    vs = f"#version {version}\nin vec4 p;\nflat out vec4 c;\nvoid main() {{ c = p; gl_Position = p; }}"
    fs = f"#version {version}\nin vec4 c;\nout vec4 o;\nvoid main() {{ o = c; }}"
    if links:
        assert Program(vs, fs).interpolation == {"c": "smooth"}     # the fragment shader's qualifier
    else:
        with pytest.raises(LinkError, match="'c' is flat in .* but smooth in"):
            Program(vs, fs)


CLIP_VS = """#version 330 core
in vec4 p;
in vec2 d;
out float gl_ClipDistance[2];
void main() { gl_Position = p; gl_PointSize = 3.0; gl_ClipDistance[0] = d.x; gl_ClipDistance[1] = d.y; }
"""


@pytest.mark.parametrize("mode", ["triangles", "lines", "points"])
@pytest.mark.parametrize("planes", [(0,), (1,), (0, 1)])
def test_user_clip_planes_cover_what_llvmpipe_covers(rng, mode, planes):
    program = Program(CLIP_VS, "#version 330 core\nout vec4 o;\nvoid main() { o = vec4(1.0); }")
    n = 90
    p = np.concatenate([rng.uniform(-1.2, 1.2, (n, 2)), rng.uniform(-0.5, 0.5, (n, 1)), rng.uniform(0.7, 1.4, (n, 1))], 1)
    attributes = {"p": p.astype(np.float32), "d": rng.uniform(-1, 1, (n, 2)).astype(np.float32)}
    state = RenderState(cull="none", depth_test=None, clip_distances=planes, program_point_size=True)
    trace = draw(Framebuffer(48, 40), program, attributes, mode=mode, state=state, trace=True)
    ours = np.zeros((40, 48), np.int64)
    for f in trace.fragments:
        np.add.at(ours, (f.y, f.x), 1)
    ref = reference_coverage((48, 40), program, attributes, mode=mode, state=state)
    assert ref.count.sum() > 20
    assert np.array_equal(ours, ref.count)
    clipped_away = draw(Framebuffer(48, 40), program, attributes, mode=mode,
                        state=RenderState(cull="none", depth_test=None, program_point_size=True), trace=True)
    assert sum(len(f.x) for f in clipped_away.fragments) > ours.sum()       # the planes did cut something


def test_enabling_a_clip_distance_the_shader_does_not_write_is_an_error():
    program = Program(CLIP_VS, "#version 330 core\nout vec4 o;\nvoid main() { o = vec4(1.0); }")
    attributes = {"p": np.zeros((3, 4), np.float32), "d": np.zeros((3, 2), np.float32)}
    with pytest.raises(InputError, match=r"GL_CLIP_DISTANCE2, but the vertex shader's gl_ClipDistance has 2 elements"):
        draw(Framebuffer(4, 4), program, attributes, state=RenderState(clip_distances=(0, 2)))
    for bad in [(8,), (0, 0), (1.5,), "01"]:
        with pytest.raises(InputError, match="clip_distances must be distinct plane numbers"):
            RenderState(clip_distances=bad)


DENORMAL_VS = """#version 330 core
in float a;
uniform float s;
out float r;
out float bits;
void main() { r = a * s; bits = intBitsToFloat(floatBitsToInt(a) + 0); gl_Position = vec4(0); }
"""


def test_denormals_are_flushed_in_arithmetic_but_kept_by_bit_casts():
    a = np.array([1e-38, 3e-39, -2e-39, 1e-30], np.float32)
    ieee = a * np.float32(1e-3)
    flushed = compile_shader(DENORMAL_VS, "vertex").run({"a": a}, {"s": 1e-3})
    kept = compile_shader(DENORMAL_VS, "vertex", denormals="preserve").run({"a": a}, {"s": 1e-3})
    assert np.array_equal(kept["r"], ieee) and np.count_nonzero(kept["r"]) == 4
    assert np.array_equal(flushed["r"], np.where(np.abs(ieee) < np.finfo(np.float32).tiny, 0, ieee))
    assert np.signbit(flushed["r"][2])                                   # flushed to zero of its sign
    assert np.array_equal(flushed["bits"].view(np.int32), a.view(np.int32))
    # The setting is the shader's alone: NumPy keeps IEEE denormals after the run.
    assert np.float32(1e-38) * np.float32(1e-3) != 0
    with pytest.raises(InputError, match="denormals must be 'flush' or 'preserve'"):
        compile_shader(DENORMAL_VS, "vertex", denormals="ftz")


def test_old_versions_compile_with_their_own_line_numbers():
    source = "#version 120\n\nattribute vec4 p;\nvarying vec4 c;\nvoid main() {\n    c = p + undefined_name;\n}\n"
    with pytest.raises(ShaderCompileError) as err:
        compile_shader(source, "vertex")
    assert err.value.line == 6 and "undefined_name" in err.value.message


@pytest.mark.parametrize("source, line", [
    ("#version 330 core\n#define TWICE(x) \\\n    ((x) * \\\n     2.0)\nout vec4 o;\nvoid main() {\n    o = vec4(oops); }\n", 7),
    ("#version 420 core\nlayout(location = 2) in Blk { vec4 v; } b;\nout vec4 o;\nvoid main() {\n    o = b.v + oops; }\n", 5),
    ("#version 400 core\nconst mat2 m = transpose(mat2(1.0));\nout vec4 o;\nvoid main() {\n    o = m[0].xyxy + oops; }\n", 5),
])
def test_adapted_sources_keep_their_line_numbers(source, line):
    """Line continuations, block locations and const initialisers glslang does not fold are adapted
    (tests/glsl/language_corpus.py draws each against llvmpipe); errors still name the user's lines."""
    compile_shader(source.replace("oops", "1.0"), "fragment")
    with pytest.raises(ShaderCompileError) as err:
        compile_shader(source, "fragment")
    assert err.value.line == line and "oops" in err.value.message


@pytest.mark.parametrize("source, message", [
    ("#version 300 es\nvoid main() {}", r"<string>:1: OpenGL ES GLSL \('#version 300 es'\) is not supported"),
    ("#version 120\n// gl_Vertex in a comment is fine\nvoid main() {\n  gl_Position = ftransform();\n}",
     r"<string>:4: 'ftransform' is a compatibility-profile built-in"),
    ("#version 330 compatibility\nvoid main() { gl_Position = gl_ModelViewMatrix * vec4(1); }",
     r"<string>:2: 'gl_ModelViewMatrix' .* use a uniform of your own"),
])
def test_sources_glslang_cannot_take_are_refused_by_name(source, message):
    with pytest.raises(ShaderCompileError, match=message):
        compile_shader(source, "vertex")


def test_gl_depth_range_is_filled_in_from_the_draw_and_keeps_line_numbers():
    fs = ("#version 330 core\n#extension GL_ARB_explicit_attrib_location : enable\nout vec4 o;\n"
          "void main() { o = vec4(gl_DepthRange.near, gl_DepthRange.far, gl_DepthRange.diff, 1.0); }\n")
    program = Program("in vec4 p;\nvoid main() { gl_Position = p; }", fs)
    assert program.uniforms == set()                 # nothing for the application to set
    fb = Framebuffer(2, 2)
    draw(fb, program, {"p": np.array([[-1, -1, 0, 1], [3, -1, 0, 1], [-1, 3, 0, 1]], np.float32)},
         state=RenderState(cull="none", depth_range=(0.2, 0.6)))
    assert fb.color[0, 0].tolist() == [51, 153, 102, 255]
    with pytest.raises(ShaderCompileError) as err:
        compile_shader(fs.replace("1.0); }", "oops); }"), "fragment")
    assert err.value.line == 4
