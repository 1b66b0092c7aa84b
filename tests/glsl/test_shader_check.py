"""Shader.check and pipeline check: each undefined-behaviour rule at the right GLSL line with the right count
(an independent NumPy count of the inputs that break it), and nothing reported where nothing is wrong."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.glsl import compile_shader

N = 64


def _inputs(rng):
    return {"i": rng.integers(-5, 40, N).astype(np.int32), "x": rng.uniform(-3, 3, N).astype(np.float32),
            "y": rng.uniform(-3, 3, N).astype(np.float32), "v": rng.uniform(-1, 1, (N, 3)).astype(np.float32)}


# (expression, rule, NumPy count of the invocations that break it, a safe twin of the expression)
RULES = [
    ("float(100 / i)", "integer division by zero", lambda d: d["i"] == 0, "float(100 / (abs(i) + 1))"),
    ("float(i % 7)", "% with a negative operand", lambda d: d["i"] < 0, "float(abs(i) % 7)"),
    ("float(7 % i)", "% by zero", lambda d: d["i"] == 0, "float(7 % (abs(i) + 1))"),
    ("float(1 << i)", "shift by a negative amount or by 32 or more", lambda d: (d["i"] < 0) | (d["i"] >= 32),
     "float(1 << (abs(i) % 32))"),
    ("w[i]", "index out of range", lambda d: (d["i"] < 0) | (d["i"] >= 4), "w[abs(i) % 4]"),
    ("sqrt(x)", "sqrt of a negative number", lambda d: d["x"] < 0, "sqrt(abs(x))"),
    ("log(x)", "log of a number <= 0", lambda d: d["x"] <= 0, "log(abs(x) + 1.0)"),
    ("log2(x)", "log2 of a number <= 0", lambda d: d["x"] <= 0, "log2(abs(x) + 1.0)"),
    ("inversesqrt(x)", "inversesqrt of a number <= 0", lambda d: d["x"] <= 0, "inversesqrt(abs(x) + 1.0)"),
    ("pow(x, y)", "pow(x, y) with x < 0, or x = 0 and y <= 0", lambda d: d["x"] < 0, "pow(abs(x) + 0.5, y)"),
    ("asin(x)", "asin of a number outside [-1, 1]", lambda d: np.abs(d["x"]) > 1, "asin(clamp(x, -1.0, 1.0))"),
    ("acosh(x)", "acosh of a number < 1", lambda d: d["x"] < 1, "acosh(abs(x) + 1.0)"),
    ("normalize(v * float(i > 30 ? 0 : 1)).x", "normalize of a zero vector", lambda d: d["i"] > 30,
     "normalize(v + vec3(4.0)).x"),
    ("clamp(x, y, 1.0)", "clamp with minVal > maxVal", lambda d: d["y"] > 1, "clamp(x, min(y, 1.0), 1.0)"),
    ("smoothstep(y, 0.5, x)", "smoothstep with edge0 >= edge1", lambda d: d["y"] >= 0.5, "smoothstep(-4.0, 4.0, x)"),
    ("x * 1e37 * 1e3", "NaN or infinity from finite operands",
     lambda d: np.abs(d["x"].astype(np.float64) * 1e37 * 1e3) > np.finfo(np.float32).max, "x * 1e30"),
]


def _shader(expr: str):
    return compile_shader("#version 400 core\nin int i;\nin float x;\nin float y;\nin vec3 v;\nout float r;\n"
                          "void main() {\n    float w[4] = float[4](1.0, 2.0, 3.0, 4.0);\n"
                          f"    r = {expr};\n    gl_Position = vec4(r);\n}}\n", "vertex")


@pytest.mark.parametrize("expr, rule, expected, safe", RULES, ids=[r[1] for r in RULES])
def test_each_rule_is_reported_at_its_line_with_its_count(rng, expr, rule, expected, safe):
    data = _inputs(rng)
    want = expected(data)
    assert want.any() and not want.all()
    findings = [f for f in _shader(expr).check(data) if f.rule == rule]
    assert len(findings) == 1, [str(f) for f in _shader(expr).check(data)]
    finding = findings[0]
    assert (finding.line, finding.count) == (9, int(want.sum()))
    assert finding.examples == np.flatnonzero(want)[:4].tolist()
    assert finding.section.startswith("GLSL 4.60 ") and expr in finding.source
    assert _shader(safe).check(data) == []


def test_a_loop_counts_each_invocation_once():
    shader = compile_shader("#version 330 core\nin int i;\nflat out int r;\nvoid main() {\n    r = 0;\n"
                            "    for (int k = 0; k < 5; k++) {\n        r += 10 / (i - k);\n    }\n"
                            "    gl_Position = vec4(0.0);\n}\n", "vertex")
    i = np.arange(8, dtype=np.int32)                  # i - k is 0 for i in 0..4 at some k
    (finding,) = shader.check({"i": i})
    assert (finding.rule, finding.line, finding.count, finding.examples) == (
        "integer division by zero", 7, 5, [0, 1, 2, 3])


def test_discarded_and_inactive_invocations_are_not_blamed():
    shader = compile_shader("#version 330 core\nflat in int i;\nout vec4 o;\nvoid main() {\n"
                            "    if (i == 0) discard;\n    o = vec4(float(10 / i));\n}\n", "fragment")
    assert shader.check({"i": np.array([0, 0, 1, 2], np.int32)}) == []


def test_pipeline_check_is_clean_on_the_default_scene_and_names_the_line_otherwise(tmp_path, capsys):
    assert main(["check", "--size", "80x60"]) == 0
    assert capsys.readouterr().out.strip() == "0 findings in 4 objects"
    (tmp_path / "bad.frag").write_text("#version 330 core\nin vec3 v_normal_world;\nout vec4 color;\nvoid main() {\n"
                                       "    color = vec4(sqrt(v_normal_world.x), 0.0, 0.0, 1.0);\n}\n")
    (tmp_path / "bad.toml").write_text('[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n\n'
                                       '[[objects]]\nname = "ball"\nmesh = "sphere"\nfragment_shader = "bad.frag"\n')
    assert main(["check", str(tmp_path / "bad.toml"), "--size", "64x48"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("ball: ") and "bad.frag:5: sqrt of a negative number (GLSL 4.60 8.2)" in out[0]
    assert out[-1] == "1 finding in 1 objects"


def test_a_variable_read_before_it_is_written(rng):
    d = _inputs(rng)
    source = ("#version 330 core\nin float x;\nout float r;\nvoid main() {\n    float b;\n"
              "    if (x > 0.5) b = 1.0;\n    r = b;\n    gl_Position = vec4(r);\n}\n")
    findings = compile_shader(source, "vertex").check({"x": d["x"]})
    assert [(f.line, f.rule, f.section) for f in findings] == [(7, "a variable read before it is written",
                                                                "GLSL 4.60 4.3")]
    assert findings[0].count == int((d["x"] <= 0.5).sum())
    safe = source.replace("float b;", "float b = 0.0;")
    assert compile_shader(safe, "vertex").check({"x": d["x"]}) == []


def test_texel_fetch_outside_the_texture(rng):
    import pipeline as pl

    d = _inputs(rng)
    source = ("#version 330 core\nuniform sampler2D tex;\nflat in int i;\nout vec4 c;\nvoid main() {\n"
              "    c = texelFetch(tex, ivec2(i, 1), i / 20);\n}\n")
    tex = pl.Texture(np.zeros((8, 8, 4), np.uint8), min_filter="nearest_mipmap_nearest", mipmaps="generate")
    findings = compile_shader(source, "fragment").check({"i": d["i"]}, {"tex": tex})
    level = d["i"] // 20 * (d["i"] >= 0) + np.trunc(d["i"] / 20).astype(int) * (d["i"] < 0)   # GLSL's / truncates
    size = np.maximum(1, 8 >> np.clip(level, 0, 3))
    outside = (level < 0) | (level > 3) | (d["i"] < 0) | (d["i"] >= size) | (1 >= size)
    assert [(f.line, f.rule) for f in findings] == [(6, "texelFetch outside the texture's levels or size")]
    assert findings[0].count == int(outside.sum()) > 0
    safe = source.replace("ivec2(i, 1), i / 20", "ivec2(clamp(i, 0, 7), 1), 0")
    assert compile_shader(safe, "fragment").check({"i": d["i"]}, {"tex": tex}) == []


def test_pipeline_check_names_a_fragment_input_no_stage_writes(tmp_path, capsys):
    """Linked as GL links it, with a warning; `pipeline check` counts it as a finding and says what it reads."""
    (tmp_path / "odd.frag").write_text("#version 330 core\nin vec3 v_normal_world;\nin vec2 v_uv_never;\n"
                                       "out vec4 color;\nvoid main() {\n    color = vec4(v_uv_never, 0.5, 1.0);\n}\n")
    (tmp_path / "odd.toml").write_text('[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n\n'
                                       '[[objects]]\nname = "ball"\nmesh = "sphere"\nfragment_shader = "odd.frag"\n')
    assert main(["check", str(tmp_path / "odd.toml"), "--size", "64x48"]) == 1
    captured = capsys.readouterr()
    out = captured.out.splitlines()
    assert captured.err.startswith("pipeline check: warning: ") and "'v_uv_never' (vec2)" in captured.err
    assert captured.err.count("\n") == 1                     # the warning as one line, as the command's errors
    assert out[0].startswith("ball: ") and "input 'v_uv_never' (vec2) is written by no stage" in out[0]
    assert "it reads 0 here; GL leaves it undefined" in out[0] and out[-1] == "1 finding in 1 objects"
