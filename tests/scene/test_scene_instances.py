"""Instancing in scene files: a grid's offsets, per-instance attributes with divisors, and the errors."""

import numpy as np
import pytest

from pipeline.errors import SceneError
from pipeline.scene import load_scene, render

HEAD = """
[camera]
eye = [4.0, 3.0, 5.0]
target = [0.0, 0.0, 0.0]
[output]
width = 64
height = 48
"""


def scene(instances: str, shader: str = "instanced.vert") -> str:
    return HEAD + f"""
[[objects]]
mesh = "cube"
vertex_shader = "{shader}"
instances = {instances}
"""


def test_a_grid_places_one_instance_per_cell_x_fastest_and_draws_as_llvmpipe():
    s = load_scene(text=scene("{ grid = [3, 2, 1], spacing = [2.0, 1.0, 1.0], attributes = { iColor = "
                              "[[1, 0, 0], [0, 1, 0]] }, divisors = { iColor = 3 } }"))
    obj = s.objects[0]
    assert obj.instances == 6 and obj.divisors == {"iOffset": 1, "iColor": 3}
    np.testing.assert_array_equal(obj.attributes["iOffset"], [[-2, -0.5, 0], [0, -0.5, 0], [2, -0.5, 0],
                                                              [-2, 0.5, 0], [0, 0.5, 0], [2, 0.5, 0]])
    ours, gl = render(s), render(s, backend="gl")
    np.testing.assert_array_equal(ours.framebuffer.color, gl.framebuffer.color)
    assert np.array_equal(ours.framebuffer.depth, gl.framebuffer.depth)


@pytest.mark.parametrize("instances, shader, key, words", [
    ("{ count = 2, grid = [1, 1, 2] }", "instanced.vert", "objects[0].instances", "exactly one of count, grid"),
    ("{ count = 4, attributes = { iColor = [[1, 0, 0]] }, divisors = { iColor = 2 } }", "instanced.vert",
     "objects[0].instances.attributes.iColor", "1 rows; 4 instances, a row per 2, need 2"),
    ("{ count = 2, attributes = { iTint = [1, 2] } }", "instanced.vert", "objects[0].instances.attributes.iTint",
     "not an input of instanced.vert"),
    ("{ grid = [2, 2, 2] }", "better.vert", "objects[0].instances.grid", "has no input iOffset"),
    ("{ count = 2, attributes = { iColor = [[1, 0, 0], [0, 1, 0]] }, divisors = { iOfset = 1 } }",
     "instanced.vert", "objects[0].instances", "divisors names 'iOfset'"),
    ("{ count = 0 }", "instanced.vert", "objects[0].instances.count", "greater than or equal to 1"),
    ("{ count = 1000001 }", "instanced.vert", "objects[0].instances.count", "less than or equal to 1000000"),
    ("{ grid = [1000, 1000, 2] }", "instanced.vert", "objects[0].instances",
     "a grid of (1000, 1000, 2) is more than 1000000 instances"),
])
def test_bad_instances_name_the_key(instances, shader, key, words):
    with pytest.raises(SceneError) as err:
        load_scene(text=scene(instances, shader))
    assert err.value.key == key and words in err.value.message, str(err.value)


def test_an_objects_state_takes_polygon_mode_and_provoking_vertex_and_draws_as_llvmpipe():
    text = HEAD + """
[[objects]]
mesh = "sphere"
state = { polygon_mode = "line", provoking_vertex = "first", line_width = 2.0 }
"""
    s = load_scene(text=text)
    assert (s.objects[0].state.polygon_mode, s.objects[0].state.provoking_vertex) == ("line", "first")
    ours, gl = render(s), render(s, backend="gl")
    np.testing.assert_array_equal(ours.framebuffer.color, gl.framebuffer.color)
    with pytest.raises(SceneError, match=r"objects\[0\].state.polygon_mode"):
        load_scene(text=text.replace('"line"', '"lines"'))
