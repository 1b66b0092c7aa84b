"""The scene graph: group nodes (objects with no mesh) and keyframes in the model's or the parent's space.

World matrices are checked against products of the documented transforms
written out by hand, and a group's picture against the same scene with the
group's transform folded into its children.
"""

import io
import re
from pathlib import Path

import numpy as np
import pytest
from image_checks import covered

from pipeline.data import scene_path
from pipeline.debug.session import Debugger
from pipeline.errors import SceneError
from pipeline.images.plugin import assert_images_match
from pipeline.scene import load_scene, render

ONE_STEP = 1.0 / 255 + 1e-6   # colour within 1/255
README = (Path(__file__).resolve().parents[2] / "README.md").read_text()


def translate(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = x, y, z
    return m


def rotate(axis: str, degrees: float) -> np.ndarray:
    """R_x, R_y or R_z of the lecture: counter-clockwise seen from the positive axis."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    m = np.eye(4)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def scale(x: float, y: float, z: float) -> np.ndarray:
    return np.diag([x, y, z, 1.0])


CAR = """
[output]
width = 96
height = 72
[camera]
eye = [3, 3, 5]
target = [0, 0.3, 0]
[[objects]]
name = "car"
transform = { translate = [1, 2, 3], rotate = { y = 90 } }
keyframes = [{ time = 0, translate = [0, 0, 0] }, { time = 2, translate = [2, 0, 0], rotate = { z = 90 } }]
SPACE
[[objects]]
name = "body"
parent = "car"
mesh = "cube"
transform = { scale = [2, 0.5, 1] }
[[objects]]
name = "wheel"
parent = "car"
mesh = "cylinder"
transform = { translate = [0.5, 0, 0.4], rotate = { x = 90 }, scale = 0.3 }
keyframes = [{ time = 0, rotate = { y = 0 } }, { time = 2, rotate = { y = 180 } }]
"""


@pytest.mark.parametrize("space", ["model", "parent", None])
def test_a_wheel_under_a_keyframed_group_node_has_the_world_matrix_worked_out_by_hand(space):
    text = CAR.replace("SPACE", "" if space is None else f'keyframes_space = "{space}"')
    scene = load_scene(text=text)
    # Halfway (t = 1) the car's pose is K = T(1, 0, 0) R_z(45) (slerp halfway to R_z(90)), the wheel's spin R_y(90).
    car_transform, car_pose = translate(1, 2, 3) @ rotate("y", 90), translate(1, 0, 0) @ rotate("z", 45)
    car = car_pose @ car_transform if space == "parent" else car_transform @ car_pose   # "model" is the default
    wheel = car @ translate(0.5, 0, 0.4) @ rotate("x", 90) @ scale(0.3, 0.3, 0.3) @ rotate("y", 90)
    np.testing.assert_allclose(scene.world_matrix(0, 1.0), car, atol=1e-12)
    np.testing.assert_allclose(scene.world_matrix(1, 1.0), car @ scale(2, 0.5, 1), atol=1e-12)
    np.testing.assert_allclose(scene.world_matrix(2, 1.0), wheel, atol=1e-12)
    # The drawn objects are the body and the wheel: mM of each is its node's world matrix.
    assert [o.node for o in scene.objects] == [1, 2]
    np.testing.assert_array_equal(scene.model_matrix(1, 1.0), scene.world_matrix(2, 1.0))
    np.testing.assert_array_equal(scene.draw_calls(1.0)[1].uniforms["mM"], scene.world_matrix(2, 1.0))


def test_parent_space_keyframes_move_along_the_parents_axes_and_model_space_ones_along_the_turned_axes():
    scene = """
[camera]
eye = [0, 0, 5]
target = [0, 0, 0]
[[objects]]
mesh = "cube"
transform = { rotate = { y = 90 } }
keyframes = [{ time = 0, translate = [0, 0, 0] }, { time = 1, translate = [2, 0, 0] }]
"""
    origin = [0, 0, 0, 1]
    model = load_scene(text=scene).model_matrix(0, 0.5)
    parent = load_scene(text=scene + 'keyframes_space = "parent"\n').model_matrix(0, 0.5)
    # Halfway the keyed move is T(1, 0, 0): inside R_y(90) it goes along the turned x axis, which is -z.
    np.testing.assert_allclose(model @ origin, [0, 0, -1, 1], atol=1e-12)
    np.testing.assert_allclose(parent @ origin, [1, 0, 0, 1], atol=1e-12)
    # Both keep the transform's turn: the object's own x axis points along -z.
    for m in (model, parent):
        np.testing.assert_allclose(m[:3, 0], [0, 0, -1], atol=1e-12)


GROUPED = """
[output]
width = 96
height = 72
[camera]
eye = [2.5, 2, 4]
target = [0, 0.2, 0]
[[objects]]
name = "car"
transform = { translate = [0.3, 0.2, 0], rotate = { y = 35 } }
[[objects]]
name = "body"
parent = "car"
mesh = "cube"
color = [0.85, 0.2, 0.2]
transform = { scale = [1.5, 0.4, 0.8] }
[[objects]]
name = "wheel"
parent = "car"
mesh = "cylinder"
color = [0.2, 0.2, 0.2]
transform = { translate = [0.5, -0.2, 0.45], rotate = { x = 90 }, scale = [0.4, 0.15, 0.4] }
"""
# The same scene with the group's transform folded into each child's list of steps.
FOLDED = """
[output]
width = 96
height = 72
[camera]
eye = [2.5, 2, 4]
target = [0, 0.2, 0]
[[objects]]
name = "body"
mesh = "cube"
color = [0.85, 0.2, 0.2]
transform = [{ translate = [0.3, 0.2, 0], rotate = { y = 35 } }, { scale = [1.5, 0.4, 0.8] }]
[[objects]]
name = "wheel"
mesh = "cylinder"
color = [0.2, 0.2, 0.2]
transform = [{ translate = [0.3, 0.2, 0], rotate = { y = 35 } },
             { translate = [0.5, -0.2, 0.45], rotate = { x = 90 }, scale = [0.4, 0.15, 0.4] }]
"""


def test_a_group_node_draws_nothing_and_its_children_look_as_with_its_transform_folded_in():
    grouped, folded = load_scene(text=GROUPED), load_scene(text=FOLDED)
    assert [n.name for n in grouped.nodes] == ["car", "body", "wheel"]
    assert [o.name for o in grouped.objects] == ["body", "wheel"]
    ours = render(grouped)
    assert [o.name for o in ours.objects] == ["body", "wheel"]
    assert covered(ours.image(), grouped.background).mean() > 0.05
    np.testing.assert_array_equal(ours.image(), render(folded).image())
    np.testing.assert_array_equal(ours.framebuffer.depth, render(folded).framebuffer.depth)
    assert_images_match(ours, render(grouped, backend="gl"), fail=ONE_STEP)


def test_the_debugger_lists_the_drawn_objects_of_a_scene_with_a_group():
    out = io.StringIO()
    Debugger(render(load_scene(text=GROUPED), trace=True), stdin=io.StringIO("objects\nobject wheel\nquit\n"),
             stdout=out).cmdloop()
    assert "* 0: body\n  1: wheel\n" in out.getvalue() and "object 1: wheel" in out.getvalue()


def test_the_bundled_group_node_scene_drives_the_car_in_world_coordinates():
    scene = load_scene(scene_path("group_node.toml"))
    car = [n.name for n in scene.nodes].index("car")
    assert scene.nodes[car].spec.mesh is None and "car" not in [o.name for o in scene.objects]
    # At t = 1 the car's keyed pose is T(1, 0, 0) R_y(20), outside its transform T(0, 0.25, 0) R_y(90).
    expected = translate(1, 0, 0) @ rotate("y", 20) @ translate(0, 0.25, 0) @ rotate("y", 90)
    np.testing.assert_allclose(scene.world_matrix(car, 1.0), expected, atol=1e-12)


def test_the_readmes_group_node_example_is_the_bundled_scene():
    (block,) = [b for b in re.findall(r"```toml\n(.*?)```", README, flags=re.S) if "keyframes_space" in b]
    assert block in scene_path("group_node.toml").read_text()


@pytest.mark.parametrize("extra, key, words", [
    ('keyframes_space = "world"\n', "objects[0].keyframes_space", "'model' or 'parent', got 'world'"),
    ("color = [1, 0, 0]\n", "objects[0].color", "no mesh, so it is a group node"),
    ('vertex_shader = "flat.vert"\n', "objects[0].vertex_shader", "no mesh, so it is a group node"),
    # Every other key that says how an object is drawn (the schema's words: a group node takes none of them).
    *[(extra, f"objects[0].{extra.split(' ')[0]}", "no mesh, so it is a group node") for extra in (
        "specular = [1, 1, 1]\n", "shininess = 8.0\n", 'geometry_shader = "billboard.geom"\n',
        'fragment_shader = "flat.frag"\n', "uniforms = { k = 1.0 }\n", 'state = { cull = "none" }\n',
        "instances = { count = 2 }\n")],
])
def test_bad_group_keys_name_the_file_and_key(extra, key, words, tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(GROUPED.replace('name = "car"\n', 'name = "car"\n' + extra))
    with pytest.raises(SceneError, match=f"^{re.escape(f'{path}: {key}: ')}.*{re.escape(words)}"):
        load_scene(path)


def test_a_group_with_no_children_is_an_object_whose_mesh_is_missing(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(GROUPED.replace('parent = "car"\n', ""))
    with pytest.raises(SceneError, match=f"^{re.escape(f'{path}: objects[0].mesh: missing')}.*no object names it"):
        load_scene(path)
