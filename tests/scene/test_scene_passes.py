"""Render passes in scene files ([[passes]]): objects drawn from a pass's camera into its targets, which the
output's objects sample (a shadow map); the same picture as llvmpipe's, and bad passes named."""

from pathlib import Path

import numpy as np
import pytest

from pipeline.data import scene_path
from pipeline.errors import SceneError
from pipeline.scene import load_scene, render

SHADOW = scene_path("shadow_map.toml").read_text()


def test_the_shadow_pass_feeds_the_output_as_llvmpipe_draws_it():
    scene = load_scene(scene_path("shadow_map.toml")).resized(96, 72)
    ours, gl = render(scene).framebuffer, render(scene, backend="gl").framebuffer
    assert np.array_equal(ours.color, gl.color) and np.array_equal(ours.depth, gl.depth)
    targets, theirs = scene.draw_passes(0.0), scene.draw_passes(0.0, "gl")
    assert np.array_equal(targets["light"].depth, theirs["light"].depth)     # the shadow map itself
    # Without the occluders in the light pass, nothing is in shadow: a brighter floor.
    unshadowed = load_scene(text=SHADOW.replace('objects = ["floor", "torus", "ball"]', 'objects = ["floor"]'))
    lit = render(unshadowed.resized(96, 72)).framebuffer
    assert lit.color[..., :3].astype(int).sum() > ours.color[..., :3].astype(int).sum()
    calls = scene.pass_calls("light")
    assert len(calls) == 3 and all(np.array_equal(c.uniforms["mV"], scene.pass_view_projection("light")[0])
                                   for c in calls)


@pytest.mark.parametrize("old, new, words", [
    ('objects = ["floor", "torus", "ball"]', 'objects = ["floor", "teapot"]',
     ["passes[0].objects[1]", "no object is named 'teapot'"]),
    ('name = "light"', 'name = "sun"', ["uniforms.shadow_map.pass", "no render pass is named 'light'", "'sun'"]),
    ('target = "depth", compare_mode', 'target = 2, compare_mode', ["uniforms.shadow_map.target", "got 2"]),
    ('matrix = "view_projection"', 'matrix = "model"', ["uniforms.light_view_projection.matrix", "view_projection"]),
    ('compare_mode = "compare_ref_to_texture"', 'compare_mode = "on"', ["uniforms.shadow_map", "compare_mode"]),
    ('mag_filter = "linear", wrap_s', 'mipmaps = true, wrap_s', ["uniforms.shadow_map.mipmaps", "not a setting"]),
    ('fragment_shader = "depth.frag"', 'fragment_shader = "textured.frag"', ["passes[0].fragment_shader", "uniform"]),
    ('width = 512\n', 'width = 0\n', ["passes[0].width"]),
])
def test_bad_passes_are_named(old, new, words):
    assert old in SHADOW
    with pytest.raises(SceneError) as info:
        load_scene(text=SHADOW.replace(old, new, 1))
    assert all(w in str(info.value) for w in words), str(info.value)


def test_two_passes_of_one_name_are_refused():
    text = SHADOW.replace("[[passes]]", '[[passes]]\nname = "light"\ncamera = { eye = [0, 5, 0], target = [0, 0, 0], '
                                        'up = [0, 0, 1] }\nobjects = ["ball"]\n\n[[passes]]', 1)
    with pytest.raises(SceneError, match=r"passes\[1\]\.name.*'light' is already the name of passes\[0\]"):
        load_scene(text=text)


def test_a_pass_shader_beside_the_scene_travels_in_a_cluster_bundle(tmp_path):
    from pipeline.cluster.bundle import SceneBundle

    (tmp_path / "mine.frag").write_text("#version 330 core\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n")
    (tmp_path / "s.toml").write_text(SHADOW.replace('fragment_shader = "depth.frag"', 'fragment_shader = "mine.frag"'))
    bundle = SceneBundle.of(load_scene(tmp_path / "s.toml"))
    assert sorted(Path(f).name for f in bundle.files) == ["mine.frag", "s.toml"]


DEFERRED = scene_path("deferred.toml").read_text()


def test_deferred_lighting_reads_the_gbuffer_pass_as_llvmpipe_does():
    """The G-buffer pass, then one full-screen quad lighting each pixel from its targets: the picture identical
    to llvmpipe's; the objects drawn in the pass only; and the light the same as lit.frag's forward lighting of
    the same objects, but for the albedo's 8 bits in the G-buffer."""
    small = DEFERRED.replace('name = "gbuffer"\nwidth = 640\nheight = 480', 'name = "gbuffer"\nwidth = 96\nheight = 72')
    assert small != DEFERRED
    scene = load_scene(text=small).resized(96, 72)          # the G-buffer the output's size: texel for pixel
    ours, gl = render(scene).framebuffer, render(scene, backend="gl").framebuffer
    assert np.array_equal(ours.color, gl.color) and np.array_equal(ours.depth, gl.depth)
    targets, theirs = scene.draw_passes(0.0), scene.draw_passes(0.0, "gl")
    assert np.array_equal(targets["gbuffer"].attachments[0], theirs["gbuffer"].attachments[0])
    assert [c.count for c in scene.draw_calls(0.0, targets)] == [0, 0, 0, None]    # output = false: nothing drawn
    drawn = ours.depth != 1.0
    assert 0.3 < drawn.mean() < 1.0                      # the quad is discarded where the G-buffer is empty
    # Forward: the same objects lit by lit.frag with the lighting quad's material, drawn into the output.
    forward = small.replace('fragment_shader = "gbuffer.frag"', 'fragment_shader = "lit.frag"\nspecular = [0.4, 0.4, 0.4]\n'
                               'shininess = 48.0').replace("output = false", "output = true")
    forward = forward[:forward.index('name = "lighting"')].rsplit("[[objects]]", 1)[0]
    lit = render(load_scene(text=forward).resized(96, 72)).framebuffer
    assert np.array_equal(lit.depth != 1.0, drawn)
    assert np.abs(lit.color.astype(int) - ours.color)[drawn].max() <= 1


def test_an_object_drawn_nowhere_is_refused():
    with pytest.raises(SceneError, match=r"objects\[1\]\.output.*'torus' is drawn neither into the output"):
        load_scene(text=DEFERRED.replace('objects = ["floor", "torus", "ball"]', 'objects = ["floor", "ball"]'))
