"""``[output] samples``: a scene drawn multisampled and resolved, as llvmpipe draws and resolves it."""

import numpy as np
import pytest

from pipeline.errors import SceneError
from pipeline.scene import load_scene, render

SCENE = """
[output]
width = 48
height = 36
samples = {samples}
depth = "depth32f_stencil8"

[camera]
eye = [0, 1.5, 4]
target = [0, 0, 0]

[[objects]]
name = "cube"
mesh = "cube"
transform = {{ rotate = {{ y = 30 }} }}
state = {{ stencil = {{ func = "always", ref = 3, dppass = "replace" }} }}

[[objects]]
name = "sphere"
mesh = "sphere"
transform = {{ translate = [0.6, 0.3, 0.4], scale = 0.6 }}
"""


def test_a_multisampled_scene_resolves_as_llvmpipe_does():
    ours, gl = (render(load_scene(text=SCENE.format(samples=4)), backend=b).framebuffer for b in ("numpy", "gl"))
    assert np.array_equal(ours.color, gl.color)
    assert np.array_equal(ours.depth, gl.depth) and np.array_equal(ours.stencil, gl.stencil)   # sample 0
    single = render(load_scene(text=SCENE.format(samples=0))).framebuffer
    edges = np.any(ours.color != single.color, axis=-1)
    assert 0 < np.count_nonzero(edges) < edges.size // 4          # anti-aliased edges, the same inside


def test_samples_beyond_llvmpipes_are_a_named_error():
    with pytest.raises(SceneError, match="samples"):
        load_scene(text=SCENE.format(samples=8))
