"""Bad scenes and bad outputs: one line naming the file, key and value, exit status 2, and no file written."""

import subprocess
import sys

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.images.files import write_image

GOOD = """
[camera]
eye = [0, 0, 5]
target = [0, 0, 0]

[[objects]]
name = "box"
mesh = "cube"
"""

BAD_FRAGMENT = """#version 330 core
out vec4 frag_color;
void main() {
    frag_color = vec4(1.0, 0.0, 0.0);
}
"""

INT_FRAGMENT = """#version 330 core
uniform int n;
uniform uint u;
out vec4 frag_color;
void main() {
    frag_color = vec4(float(n), float(u), 0.0, 1.0);
}
"""

# (scene text with {dir} for the test's folder, words the one-line message must hold)
CASES = {
    "toml syntax": (GOOD + "[[objects]\nmesh = 'cube'\n", ["TOML syntax error", "line 9, column 10"]),
    "unknown key": (GOOD + "trnsform = { translate = [1, 0, 0] }\n", ["objects[0].trnsform", "did you mean 'transform'"]),
    "wrong type": (GOOD + "color = 'red'\n", ["objects[0].color", "'red'"]),
    "bad euler order": (GOOD + "transform = { rotate = { euler = [1, 2, 3], order = 'xzz' } }\n",
                        ["objects[0].transform.rotate.order", "'xzz'", "'zyx'"]),
    "missing mesh file": (GOOD.replace('"cube"', '"nope.ply"'), ["objects[0].mesh", "nope.ply", "no such file"]),
    "mesh without triangles": (GOOD.replace('"cube"', '"line.vtp"'), ["objects[0].mesh", "line.vtp", "no triangles"]),
    "shader that does not compile": (GOOD + "fragment_shader = 'bad.frag'\n", ["objects[0]", "bad.frag:4:"]),
    "uniform not declared": (GOOD + "uniforms = { glow = 2.0 }\n", ["objects[0].uniforms.glow", "declares"]),
    "uniform of the wrong shape": (GOOD + "fragment_shader = 'checker.frag'\nuniforms = { cells_per_unit = [1, 2], "
                                   "color_a = [1, 0, 0], color_b = [0, 0, 1] }\n",
                                   ["objects[0].uniforms.cells_per_unit", "float", "[1, 2]"]),
    "uniform left unset": (GOOD + "fragment_shader = 'checker.frag'\n", ["objects[0].uniforms", "cells_per_unit"]),
    "camera rotated but not placed": ("[camera]\nrotate = { euler = [0, 10, 0] }\n\n[[objects]]\nmesh = 'cube'\n",
                                      ["camera", "needs both 'position' and 'rotate'"]),
    "negative size": ("[output]\nwidth = -4\n" + GOOD, ["output.width", "-4"]),
    "absurd size": ("[output]\nheight = 1000000\n" + GOOD, ["output.height", "1000000", "16384"]),
    "nan in a transform": (GOOD + "transform = { translate = [nan, 0, 0] }\n",
                           ["objects[0].transform.translate[0]", "finite", "nan"]),
    "singular transform": (GOOD + "transform = { scale = 0 }\n", ["objects[0].transform", "singular"]),
    "transposed matrix": (GOOD + "transform = { matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [2, 3, 4, 1]] }\n",
                          ["objects[0].transform", "transposed"]),
    "parent cycle": (GOOD.replace('name = "box"', 'name = "box"\nparent = "lid"') +
                     '\n[[objects]]\nname = "lid"\nparent = "box"\nmesh = "cube"\n',
                     ["objects[0].parent", "cycle", "'box' -> 'lid' -> 'box'"]),
    "unknown parent": (GOOD.replace('name = "box"', 'name = "box"\nparent = "car"'), ["objects[0].parent", "'car'"]),
    "no objects": (GOOD.split("[[objects]]")[0], ["objects", "missing"]),
    "keyframes out of order": (GOOD + "keyframes = [{ time = 1.0 }, { time = 0.5 }]\n",
                               ["objects[0].keyframes[1].time", "increase"]),
    "texture left unset": (GOOD + "fragment_shader = 'textured.frag'\n",
                           ["objects[0].uniforms", "'tex' (sampler2D)", "an image file name"]),
    "missing texture file": (GOOD + "fragment_shader = 'textured.frag'\nuniforms = { tex = 'nope.png' }\n",
                             ["objects[0].uniforms.tex", "nope.png", "no such image file"]),
    "unreadable texture file": (GOOD + "fragment_shader = 'textured.frag'\nuniforms = { tex = 'broken.png' }\n",
                                ["objects[0].uniforms.tex", "broken.png", "cannot read image"]),
    "texture given a number": (GOOD + "fragment_shader = 'textured.frag'\nuniforms = { tex = 3 }\n",
                               ["objects[0].uniforms.tex", "image file name", "3"]),
    "bad texture setting": (GOOD + "fragment_shader = 'textured.frag'\n"
                            "uniforms = { tex = { file = 'grid.png', min_filter = 'trilinear' } }\n",
                            ["objects[0].uniforms.tex", "min_filter", "'trilinear'"]),
    "unknown texture setting": (GOOD + "fragment_shader = 'textured.frag'\n"
                                "uniforms = { tex = { file = 'grid.png', filter = 'linear' } }\n",
                                ["objects[0].uniforms.tex.filter", "not a texture setting"]),
    "eye at the target": (GOOD.replace("[0, 0, 5]", "[0, 0, 0]"), ["camera.target", "(0, 0, 0)", "eye's position"]),
    "up along the view": (GOOD.replace("[0, 0, 5]", "[0, 5, 0]"),
                          ["camera.up", "(0, 1, 0) is parallel to the view direction", "(0, -5, 0)"]),
    "camera keyframed through its target": (GOOD.replace("target = [0, 0, 0]", "target = [0, 0, 0]\nkeyframes = "
                                                         "[{ time = 0 }, { time = 1, eye = [0, 0, -5] }]"),
                                            ["camera.keyframes", "passes through the target, at time 0.5"]),
    "zero up": (GOOD.replace("target = [0, 0, 0]", "target = [0, 0, 0]\nup = [0, 0, 0]"), ["camera.up", "0"]),
    "zero rotation axis": (GOOD + "transform = { rotate = { axis = [0, 0, 0], angle = 30 } }\n",
                           ["objects[0].transform.rotate.axis", "all 3 components are 0"]),
    "zero quaternion": (GOOD.replace("eye = [0, 0, 5]\ntarget = [0, 0, 0]",
                                     "position = [0, 0, 5]\nrotate = { quaternion = [0, 0, 0, 0] }"),
                        ["camera.rotate.quaternion", "all 4 components are 0"]),
    "line through one point": (GOOD + "transform = { rotate = { line = [[1, 2, 3], [1, 2, 3]], angle = 30 } }\n",
                               ["objects[0].transform.rotate.line", "the same point"]),
    "resolution of a mesh file": (GOOD.replace('"cube"', "{ file = 'ball.ply', resolution = 8 }"),
                                  ["objects[0].mesh", "'resolution' goes with a built-in 'shape' only"]),
    "misspelt built-in mesh": (GOOD.replace('"cube"', '"cones"'),
                               ["objects[0].mesh", "no such file", "the built-in meshes are cube, sphere,",
                                "(did you mean 'cone'?)"]),
    "bad keyframes space": (GOOD + "keyframes_space = 'world'\n",
                            ["objects[0].keyframes_space", "'model' or 'parent'", "'world'"]),
    "scale past float32": (GOOD + "transform = { scale = 1e300 }\n",
                           ["objects[0].transform", "reaches 1e+300", "float32's range"]),
    "matrix past float32": (GOOD + "transform = { matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -4e38], [0, 0, 0, 1]] }\n",
                            ["objects[0].transform", "4e+38", "float32's range"]),
    "int uniform past int32": (GOOD + "fragment_shader = 'int.frag'\nuniforms = { n = 1099511627776, u = 1 }\n",
                               ["objects[0].uniforms.n", "int needs one integer, in [-2147483648, 2147483647]",
                                "1099511627776"]),
    "integer literal past 2^63": (GOOD + "fragment_shader = 'int.frag'\nuniforms = { n = 1, u = 99999999999999999999 }\n",
                                  ["objects[0].uniforms.u", "uint", "[0, 4294967295]", "99999999999999999999"]),
    "negative uint uniform": (GOOD + "fragment_shader = 'int.frag'\nuniforms = { n = 1, u = -1 }\n",
                              ["objects[0].uniforms.u", "[0, 4294967295]", "-1"]),
    "float uniform past float32": (GOOD + "fragment_shader = 'checker.frag'\nuniforms = { cells_per_unit = 1e300, "
                                   "color_a = [1, 0, 0], color_b = [0, 0, 1] }\n",
                                   ["objects[0].uniforms.cells_per_unit", "float32", "1e+300"]),
    "arrays nested 1000 deep": (GOOD + "uniforms = { deep = " + "[" * 1000 + "]" * 1000 + " }\n",
                                ["line 9", "nested 1001 deep"]),
    "inline tables nested 1000 deep": (GOOD + "uniforms = " + "{ a = " * 1000 + "1" + " }" * 1000 + "\n",
                                       ["line 9", "nested 1000 deep"]),
    "keyframe scale of 0": (GOOD + "keyframes = [{ time = 0 }, { time = 1, scale = [1, 0, 1] }]\n",
                            ["objects[0].keyframes[1].scale", "flattens the object at time 1", "(1.0, 0.0, 1.0)"]),
    "keyframe scale through 0": (GOOD + "keyframes = [{ time = 0, scale = -1 }, { time = 1 }]\n",
                                 ["objects[0].keyframes[1].scale", "changes sign", "passes through 0"]),
    "keyed pose past float32": (GOOD + "transform = { scale = 10 }\nkeyframes = [{ time = 0, scale = 1e38 }]\n",
                                ["objects[0]: at time 0", "1e+39", "float32's range"]),
    "group node with a colour": (GOOD.replace('name = "box"\nmesh = "cube"', 'name = "car"\ncolor = [1, 0, 0]') +
                                 '\n[[objects]]\nparent = "car"\nmesh = "cube"\n',
                                 ["objects[0].color", "no mesh", "group node"]),
}


@pytest.fixture
def folder(tmp_path):
    import pyvista as pv

    pv.Line().save(tmp_path / "line.vtp")
    (tmp_path / "bad.frag").write_text(BAD_FRAGMENT)
    (tmp_path / "int.frag").write_text(INT_FRAGMENT)
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n not an image")
    write_image(tmp_path / "grid.png", np.zeros((4, 4, 3), np.uint8))
    return tmp_path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.err.strip()


@pytest.mark.parametrize("case", CASES)
def test_bad_scene_is_one_line_exit_2_and_nothing_written(case, folder, capsys):
    text, words = CASES[case]
    scene = folder / "scene.toml"
    scene.write_text(text)
    out = folder / "out.png"
    code, err = run(capsys, "render", scene, "-o", out)
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"pipeline render: {scene}: "), err
    for word in words:
        assert word in err, f"{word!r} not in {err!r}"
    assert sorted(p.name for p in folder.iterdir()) == ["bad.frag", "broken.png", "grid.png", "int.frag", "line.vtp",
                                                        "scene.toml"]


@pytest.mark.parametrize("output, words", [("missing/out.png", ["does not exist"]), ("out.nosuchformat", ["cannot write"]),
                                           (".", ["is a folder"])])
def test_unwritable_output_is_one_line_exit_2_and_nothing_written(output, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.toml").write_text(GOOD)
    code, err = run(capsys, "render", "scene.toml", "-o", output)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert all(w in err for w in words), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_missing_scene_file(tmp_path, capsys):
    code, err = run(capsys, "render", tmp_path / "nope.toml", "-o", tmp_path / "out.png")
    assert code == 2 and "nope.toml" in err and "cannot read" in err
    assert not (tmp_path / "out.png").exists()


def test_no_traceback_from_the_real_command_and_debug_shows_one(tmp_path):
    (tmp_path / "scene.toml").write_text(GOOD + "colr = [1, 0, 0]\n")
    plain = subprocess.run([sys.executable, "-m", "pipeline", "render", "scene.toml"], cwd=tmp_path,
                           capture_output=True, text=True)
    assert plain.returncode == 2
    assert plain.stderr.strip() == "pipeline render: scene.toml: objects[0].colr: unknown key; did you mean 'color'?"
    debug = subprocess.run([sys.executable, "-m", "pipeline", "--debug", "render", "scene.toml"], cwd=tmp_path,
                           capture_output=True, text=True)
    assert debug.returncode != 0 and "Traceback" in debug.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def _long_list(n: int) -> str:
    return "[" + ", ".join(["1"] * n) + "]"


@pytest.mark.parametrize("text, key, message", [
    (GOOD.replace("[camera]", "[camera]\nzzzz = 1"), "camera.zzzz", "unknown key; valid keys here: {camera}"),
    (GOOD + "qqqq = 1\n", "objects[0].qqqq", "unknown key; valid keys here: {object}"),
    (GOOD + "transform = { rotate = { qqqq = 1 } }\n", "objects[0].transform.rotate.qqqq",
     "unknown key; valid keys here: {rotation}"),
    (GOOD + "transform = { translate = [1, 2] }\n", "objects[0].transform.translate", "expected 3 values, got [1, 2]"),
    (GOOD + "transform = { translate = [1, 2, 3, 4] }\n", "objects[0].transform.translate",
     "expected at most 3 values, got [1, 2, 3, 4]"),
    (GOOD + "transform = { rotate = { euler = [1, 2, 3], axis = [0, 0, 1], angle = 3 } }\n",
     "objects[0].transform.rotate", "a rotation needs exactly one of euler, fixed, axis, quaternion, line, x, y, z; "
                                    "got euler, axis"),
    (GOOD + "transform = { rotate = { angle = 3 } }\n", "objects[0].transform.rotate",
     "a rotation needs exactly one of euler, fixed, axis, quaternion, line, x, y, z; got none"),
    # a value shown whole up to 80 characters of repr, cut to 77 and '...' past them
    (GOOD + f"color = {_long_list(26)}\n", "objects[0].color", repr([1] * 26)),
    (GOOD + f"color = {_long_list(27)}\n", "objects[0].color", repr([1] * 27)[:77] + "..."),
])
def test_messages_name_the_key_and_show_the_value(text, key, message):
    """The valid keys of a table (the schema's fields) when no key is near; how many values a vector takes;
    values shown whole up to 80 characters."""
    from pipeline.errors import SceneError
    from pipeline.scene import load_scene
    from pipeline.scene import schema as s

    with pytest.raises(SceneError) as error:
        load_scene(text=text)
    said = str(error.value)
    assert said.startswith(f"<scene>: {key}: "), said          # text without a file is named <scene>
    if message:
        message = message.format(camera=", ".join(s.Camera.model_fields), object=", ".join(s.SceneObject.model_fields),
                                 rotation=", ".join(s.Rotation.model_fields))
        assert message in said, said
        if message.endswith("..."):
            assert len(message) == 80 and repr([1] * 27)[:78] not in said


def test_a_scene_file_that_is_not_utf8_or_not_a_file_names_the_byte_or_the_reason(tmp_path):
    from pipeline.errors import SceneError
    from pipeline.scene import load_scene

    (tmp_path / "latin1.toml").write_bytes(GOOD.encode() + b"# caf\xe9\n")
    with pytest.raises(SceneError, match=rf"not UTF-8 text \(byte {len(GOOD) + 5}\); TOML files are UTF-8"):
        load_scene(tmp_path / "latin1.toml")
    with pytest.raises(SceneError, match=r"cannot read the scene file: Is a directory"):
        load_scene(tmp_path)
