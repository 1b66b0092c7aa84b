"""What load_scene refuses that only the whole file shows: a camera with nowhere to look, or no up, at any
moment, and a mesh name that is neither a file nor a built-in. Each error names the file and the key and
writes its numbers plainly."""

import re

import pytest

from pipeline.errors import SceneError
from pipeline.scene import load_scene, render
from pipeline.scene.schema import BUILTIN_MESHES

OBJECT = '\n[[objects]]\nmesh = "cube"\n'


def refused(tmp_path, text: str, key: str, *words: str) -> str:
    """The message load_scene gives for ``text`` written to a file: it starts with the file and key, holds
    ``words`` and has no NumPy reprs, no -0 and no traceback-like noise."""
    path = tmp_path / "scene.toml"
    path.write_text(text)
    with pytest.raises(SceneError, match=f"^{re.escape(f'{path}: {key}: ')}") as caught:
        load_scene(path)
    message = str(caught.value)
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"
    assert not re.search(r"np\.|array\(|\[ *-?\d+\. |-0(?![.\d])", message), message
    return message


def test_eye_equal_to_target(tmp_path):
    refused(tmp_path, "[camera]\neye = [1, 2, 3]\ntarget = [1.0, 2.0, 3.0]\n" + OBJECT,
            "camera.target", "(1, 2, 3) is the eye's position too")


def test_up_parallel_to_the_view_direction_is_written_with_plain_numbers(tmp_path):
    # -0.0 - 0.0 is -0.0: the view direction's x and z come out as negative zeros, and up's x is one.
    message = refused(tmp_path, "[camera]\neye = [0.0, 5.0, 0.0]\ntarget = [-0.0, 0.0, -0.0]\nup = [-0.0, 2, 0]\n"
                      + OBJECT, "camera.up", "(0, 2, 0) is parallel to the view direction", "(0, -5, 0)")
    assert "target - eye" in message


def test_up_opposite_to_the_view_direction_is_parallel_too(tmp_path):
    refused(tmp_path, "[camera]\neye = [0, 0, 0]\ntarget = [0, 3, 0]\n" + OBJECT, "camera.up", "(0, 3, 0)")


def test_a_keyframe_whose_eye_is_its_target(tmp_path):
    text = ("[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n"
            "keyframes = [{ time = 0, eye = [0, 0, 5] }, { time = 1.5, eye = [0, 0, 0] }]\n" + OBJECT)
    refused(tmp_path, text, "camera.keyframes[1]", "at time 1.5", "both (0, 0, 0)")


def test_a_keyframe_whose_target_is_above_the_eye(tmp_path):
    text = ("[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n"
            "keyframes = [{ time = 0 }, { time = 2, target = [0, 9, 5] }]\n" + OBJECT)
    refused(tmp_path, text, "camera.keyframes[1]", "at time 2", "(0, 9, 0)", "parallel to camera.up (0, 1, 0)")


def test_an_eye_that_flies_through_the_target_between_keyframes(tmp_path):
    # The eye goes from (0, 0, 5) to (0, 0, -3) over 2 s: it is at the target after 5/8 of the way, t = 1.25.
    text = ("[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n"
            "keyframes = [{ time = 0 }, { time = 2, eye = [0, 0, -3] }]\n" + OBJECT)
    refused(tmp_path, text, "camera.keyframes", "between keyframes[0] (time 0) and keyframes[1] (time 2)",
            "passes through the target, at time 1.25")


def test_a_view_that_turns_through_up_between_keyframes(tmp_path):
    # The target swings from in front of the eye (0, 0, -1) to behind and above (0, 3, 3): the view direction
    # (0, 0, -1) + u (0, 3, 4) is straight up at u = 1/4, t = 1 + 0.25 * 4 = 2.
    text = ("[camera]\neye = [0, 0, 0]\ntarget = [0, 0, -1]\n"
            "keyframes = [{ time = 1 }, { time = 5, target = [0, 3, 3] }]\n" + OBJECT)
    refused(tmp_path, text, "camera.keyframes", "turns through camera.up (0, 1, 0), at time 2")
    scene = load_scene(text=text.replace("[0, 3, 3]", "[0.5, 3, 3]"))       # passing beside up is fine
    assert render(scene, 2.0, size=(8, 6)).image().shape == (6, 8, 4)


def test_a_keyframed_camera_that_never_meets_trouble_loads_and_renders_at_every_key_time():
    scene = load_scene(text="[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n"
                            "keyframes = [{ time = 0 }, { time = 2, eye = [5, 0, 0] }, { time = 3, eye = [0, 1, -5] }]"
                            + OBJECT)
    for t in (0.0, 1.0, 2.0, 2.5, 3.0):
        render(scene, t, size=(8, 6))


@pytest.mark.parametrize("name, near", [("cones", "cone"), ("Sphere", "sphere"), ("torrus", "torus")])
def test_a_misspelt_built_in_mesh_is_named_with_the_built_ins(name, near, tmp_path):
    message = refused(tmp_path, f'[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[[objects]]\nmesh = "{name}"\n',
                      "objects[0].mesh", "no such file", f"the built-in meshes are {', '.join(BUILTIN_MESHES)}")
    assert message.endswith(f"(did you mean {near!r}?)")


def test_a_missing_mesh_file_is_not_taken_for_a_built_in(tmp_path):
    message = refused(tmp_path, '[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[[objects]]\nmesh = "cube.obj"\n',
                      "objects[0].mesh", f"no such file {str(tmp_path / 'cube.obj')!r}", "built-in meshes are")
    assert "did you mean" not in message
