"""Every gallery scene, rendered by our pipeline (on both engines, bit for bit the same) and by llvmpipe (the gl
backend), gives the same picture.

Both pictures are also checked against the scene's golden image in
``baseline/test_scene_gallery/`` by the package's own image-regression
plugin (``pytest --image-update`` rewrites them after an intended change).
"""

import numpy as np
import pytest
from image_checks import covered

from pipeline.data import bundled, scene_path
from pipeline.images.plugin import assert_images_match
from pipeline.scene import load_scene, render

SIZE = (160, 120)        # small: every scene, both backends, in a few seconds
SCENES = bundled("scenes")


def test_the_gallery_has_a_scene_per_idea_of_the_lecture():
    expected = {"default", "model_vs_world", "translation", "scaling_about_point", "nonuniform_scaling",
                "rotation_xyz", "rotation_about_point", "order_matters", "euler_xyz", "gimbal_lock",
                "rotation_about_line", "slerp_lerp_euler", "perspective", "orthographic", "scene_graph",
                "million_vertices", "example_mesh", "stencil_outline", "gbuffer", "shadow_map", "msaa_on_off", "deferred",
                "geometry_shader"}
    assert expected <= {name.removesuffix(".toml") for name in SCENES}


ONE_STEP = 1.0 / 255 + 1e-6   # colour within 1/255


@pytest.mark.parametrize("name", SCENES)
def test_scene_renders_the_same_with_both_backends(name, image_regression):
    scene = load_scene(scene_path(name)).resized(*SIZE)
    ours = render(scene, engine="numpy").framebuffer
    compiled = render(scene, engine="compiled").framebuffer
    gl = render(scene, backend="gl").framebuffer
    # Our two engines: the same bits (then one of them against llvmpipe and the golden image).
    assert np.array_equal(ours.color, compiled.color) and np.array_equal(ours.depth.view(np.uint32),
                                                                         compiled.depth.view(np.uint32))
    # Coverage: the same pixels drawn (depth written) and the same pixels left as background.
    assert np.array_equal(ours.depth != 1.0, gl.depth != 1.0)
    assert np.array_equal(covered(ours.color, scene.background), covered(gl.color, scene.background))
    assert covered(ours.color, scene.background).mean() > 0.01, "the picture is (nearly) blank"
    # Colour within 1/255, compared by OpenImageIO, and both backends against the golden image.
    assert_images_match(ours, gl, fail=ONE_STEP)
    assert np.abs(ours.depth.astype(np.float64) - gl.depth).max() <= 2.0 ** -22
    for i, fmt in enumerate(ours.color_formats[1:], start=1):     # more render targets: float ones within 2^-20
        assert np.array_equal(ours.attachments[i], compiled.attachments[i])
        assert np.allclose(ours.attachments[i], gl.attachments[i], rtol=2.0 ** -20, atol=2.0 ** -20), fmt
    image_regression.check(ours, "numpy", fail=ONE_STEP)
    image_regression.check(gl, "gl", fail=ONE_STEP)


def test_animated_scene_changes_over_time_and_agrees_with_gl_mid_animation():
    scene = load_scene(scene_path("scene_graph.toml")).resized(*SIZE)
    start, middle = render(scene, 0.0), render(scene, 1.3)
    assert not np.array_equal(start.image(), middle.image())
    gl = render(scene, 1.3, backend="gl")
    assert_images_match(middle, gl, fail=ONE_STEP)
