"""A scene object with a geometry shader: drawn as llvmpipe draws it, and a mode it cannot take named."""

import numpy as np
import pytest

from pipeline.errors import SceneError
from pipeline.scene import load_scene, render

SCENE = """
[camera]
eye = [2.0, 1.5, 3.0]
target = [0.0, 0.0, 0.0]
[output]
width = 48
height = 40
[[objects]]
mesh = {{ shape = "sphere", resolution = 8 }}
vertex_shader = "mesh_gs.vert"
geometry_shader = "flat_normals.geom"
fragment_shader = "{fragment}"
{state}
"""


def test_flat_normals_in_a_scene_draw_as_llvmpipe_and_flatten_the_shading():
    flat = load_scene(text=SCENE.format(fragment="normals.frag", state=""))
    ours, gl = render(flat), render(flat, backend="gl")
    np.testing.assert_array_equal(ours.framebuffer.color, gl.framebuffer.color)
    assert np.array_equal(ours.framebuffer.depth, gl.framebuffer.depth)
    smooth = load_scene(text=SCENE.format(fragment="normals.frag", state="").replace(
        'geometry_shader = "flat_normals.geom"\n', "").replace("mesh_gs.vert", "mesh.vert"))
    colours = [len(np.unique(render(s).framebuffer.color.reshape(-1, 4), axis=0)) for s in (flat, smooth)]
    assert colours[0] < colours[1] / 3          # one colour per face, not one per pixel


def test_a_mode_the_geometry_shader_does_not_take_is_named():
    with pytest.raises(SceneError, match=r"objects\[0\].geometry_shader.*GL_INVALID_OPERATION"):
        load_scene(text=SCENE.format(fragment="normals.frag", state='state = { mode = "points" }'))


def test_a_uniform_only_the_geometry_shader_declares_is_set_from_the_scene():
    """billboard.geom's `size`, which neither the vertex nor the fragment shader declares: the scene's value
    reaches it (a bigger size, more pixels covered), drawn as llvmpipe draws it."""
    text = SCENE.format(fragment="vertex_color.frag", state='state = { mode = "points" }\nuniforms = { size = %s }')
    text = text.replace("flat_normals.geom", "billboard.geom")
    covered = []
    for size in ("0.05", "0.15"):
        scene = load_scene(text=text % size)
        ours, gl = render(scene), render(scene, backend="gl")
        np.testing.assert_array_equal(ours.framebuffer.color, gl.framebuffer.color)
        covered.append(np.count_nonzero(ours.framebuffer.depth != 1.0))
    assert 0 < covered[0] < covered[1]
