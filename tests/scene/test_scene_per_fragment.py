"""Per-object stencil, scissor, polygon offset and depth clamp in scene files: what they draw, and bad values."""

import numpy as np
import pytest

from pipeline.errors import SceneError
from pipeline.scene import load_scene, render

SCENE = """
[output]
width = 64
height = 48
depth = "{depth}"

[camera]
eye = [0, 0, 5]
target = [0, 0, 0]

[[objects]]
name = "mask"
mesh = "cube"
fragment_shader = "flat.frag"
color = [1.0, 0.0, 0.0]
state = {{ stencil = {{ func = "always", ref = 1, dppass = "replace" }}, scissor = [0.0, 0.0, 0.5, 1.0] }}

[[objects]]
name = "through the mask"
mesh = "plane"
fragment_shader = "flat.frag"
color = [0.0, 1.0, 0.0]
transform = {{ rotate = {{ x = 90 }}, scale = 3.0 }}
state = {{ depth_test = "none", cull = "none", stencil = {{ func = "equal", ref = 1 }}, {extra} }}
"""


def scene(depth="depth24_stencil8", extra="depth_clamp = true"):
    return load_scene(text=SCENE.format(depth=depth, extra=extra))


def test_stencil_and_scissor_in_a_scene_draw_as_llvmpipe_does():
    ours, gl = (render(scene(), backend=b).framebuffer for b in ("numpy", "gl"))
    assert np.array_equal(ours.color, gl.color) and np.array_equal(ours.stencil, gl.stencil)
    green = ours.color[..., 1] == 255
    # The plane shows only where the cube wrote 1, and the cube wrote only in the scissor's left half.
    assert green.any() and np.array_equal(green, ours.stencil == 1) and not green[:, 32:].any()


def test_the_scissor_box_follows_the_output_size():
    small, big = (scene().resized(*size).draw_calls()[0].state.scissor for size in ((64, 48), (128, 96)))
    assert small == (0, 0, 32, 48) and big == (0, 0, 64, 96)


def test_polygon_offset_in_a_scene():
    offset = scene(extra="polygon_offset = [1.0, 2.0]").draw_calls()[1].state.polygon_offset
    assert offset == (1.0, 2.0)
    state = scene(extra='polygon_offset = [-1.0, -2.0], polygon_offset_modes = ["line", "fill"], '
                        'polygon_mode = "line"').draw_calls()[1].state
    assert state.polygon_offset_modes == ("line", "fill") and state.polygon_mode == "line"


@pytest.mark.parametrize("depth, extra, words", [
    ("depth24", "depth_clamp = true", ["objects[0].state.stencil", "needs a stencil buffer", "depth24_stencil8"]),
    ("depth24_stencil8", "polygon_offset = [1.0]", ["objects[1].state.polygon_offset"]),
    ("depth24_stencil8", "scissor = [0.0, 0.0, 1.5, 1.0]", ["objects[1].state.scissor"]),
    ("depth24_stencil8", "polygon_offset_modes = ['line']", ["objects[1].state", "needs 'polygon_offset'"]),
    ("depth24_stencil8", "polygon_offset = [1.0, 1.0], polygon_offset_modes = ['line', 'line']",
     ["objects[1].state", "names a mode twice"]),
    ("depth24_stencil8", "polygon_offset = [1.0, 1.0], polygon_offset_modes = ['lines']",
     ["objects[1].state.polygon_offset_modes", "'lines'"]),
    ("depth24_stencil8", "stencil_back = { func = 'never', dppass = 'increment' }", ["dppass", "'increment'"]),
    ("depth25", "depth_clamp = true", ["output.depth", "'depth25'"]),

])
def test_bad_per_fragment_state_in_a_scene_is_named(depth, extra, words):
    with pytest.raises(SceneError) as info:
        scene(depth, extra)
    assert all(w in str(info.value) for w in words), str(info.value)


def test_stencil_back_without_stencil_is_named():
    text = SCENE.format(depth="depth24_stencil8", extra="depth_clamp = true").replace(
        'stencil = { func = "equal", ref = 1 }', "stencil_back = { func = 'never' }")
    with pytest.raises(SceneError, match=r"objects\[1\]\.state.*'stencil_back' needs 'stencil'"):
        load_scene(text=text)


@pytest.mark.parametrize("color, words", [('["rgba32f"]', ["output.color", "the first colour target is the picture"]),
                                          ('["rgba8", "rgb8"]', ["output.color", "'rgb8'"])])
def test_bad_output_colour_targets_are_named(color, words):
    text = SCENE.format(depth="depth24_stencil8", extra="depth_clamp = true").replace(
        'depth = "depth24_stencil8"', f'depth = "depth24_stencil8"\ncolor = {color}')
    with pytest.raises(SceneError) as info:
        load_scene(text=text)
    assert all(w in str(info.value) for w in words), str(info.value)
