"""Camera matrices against PyGLM (the GLM library's gluLookAt, glFrustum, ...)."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from pyglm import glm

from pipeline import camera
from tests.strategies import point3


def glm_to_np(m) -> np.ndarray:
    return np.array(m.to_list(), dtype=np.float64).T


@given(point3, point3, point3)
def test_look_at_matches_pyglm(eye, target, up):
    f = target - eye
    assume(np.linalg.norm(f) > 1e-3 and np.linalg.norm(up) > 1e-3)
    assume(np.linalg.norm(np.cross(f / np.linalg.norm(f), up / np.linalg.norm(up))) > 1e-3)
    expected = glm_to_np(glm.lookAt(glm.dvec3(*eye), glm.dvec3(*target), glm.dvec3(*up)))
    np.testing.assert_allclose(camera.look_at(eye, target, up), expected, atol=1e-7, rtol=1e-7)


def test_look_at_puts_target_on_negative_z():
    v = camera.look_at([0, 0, 5], [0, 0, 0], [0, 1, 0])
    np.testing.assert_allclose(v @ [0, 0, 0, 1], [0, 0, -5, 1])


@given(st.floats(1.0, 179.0), st.floats(0.1, 10.0), st.floats(0.01, 10.0), st.floats(1.1, 1000.0))
def test_perspective_matches_pyglm(fovy, aspect, near, far_factor):
    far = near * far_factor
    # PyGLM computes perspective in float32: compare to float32 precision.
    expected = glm_to_np(glm.perspective(float(np.radians(fovy)), aspect, near, far))
    np.testing.assert_allclose(camera.perspective(fovy, aspect, near, far), expected, rtol=2e-6, atol=1e-6)


@given(st.floats(-10, 10), st.floats(0.1, 10), st.floats(-10, 10), st.floats(0.1, 10),
       st.floats(0.01, 10), st.floats(1.1, 100))
def test_frustum_and_ortho_match_pyglm(l, w, b, h, n, ff):
    r, t, f = l + w, b + h, n * ff
    # PyGLM works in float32, and r - l, t - b cancel: allow float32 error
    # amplified by the conditioning (|l| + |r|) / (r - l) of these inputs.
    for ours, theirs in ((camera.frustum(l, r, b, t, n, f), glm.frustum(l, r, b, t, n, f)),
                         (camera.ortho(l, r, b, t, n, f), glm.ortho(l, r, b, t, n, f))):
        expected = glm_to_np(theirs)
        cond = max((abs(l) + abs(r)) / w, (abs(b) + abs(t)) / h, (n + f) / (f - n))
        np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-6 * cond * np.abs(expected).max())


def test_frustum_maps_near_rectangle_to_ndc_corners():
    l, r, b, t, n, f = -0.3, 0.7, -0.2, 0.4, 0.5, 9.0
    p = camera.frustum(l, r, b, t, n, f)
    for x, y, ndc in ((l, b, (-1, -1, -1)), (r, t, (1, 1, -1))):
        clip = p @ [x, y, -n, 1.0]
        np.testing.assert_allclose(clip[:3] / clip[3], ndc, atol=1e-14)
    far_corner = p @ [r * f / n, t * f / n, -f, 1.0]
    np.testing.assert_allclose(far_corner[:3] / far_corner[3], (1, 1, 1), atol=1e-14)


def test_perspective_maps_near_and_far_to_ndc_minus_one_and_one():
    p = camera.perspective(60, 1.5, 0.5, 20)
    for z, ndc in ((-0.5, -1.0), (-20.0, 1.0)):
        clip = p @ [0.0, 0.0, z, 1.0]
        assert clip[2] / clip[3] == pytest.approx(ndc)


def test_viewport_maps_ndc_corners_to_window():
    m = camera.viewport(10, 20, 640, 480, 0.25, 0.75)
    np.testing.assert_allclose(m @ [-1, -1, -1, 1], [10, 20, 0.25, 1])
    np.testing.assert_allclose(m @ [1, 1, 1, 1], [650, 500, 0.75, 1])
    np.testing.assert_allclose(m @ [0, 0, 0, 1], [330, 260, 0.5, 1])
    # glDepthRange clamps to [0, 1]
    np.testing.assert_allclose(camera.viewport(0, 0, 2, 2, -1.0, 3.0), camera.viewport(0, 0, 2, 2, 0.0, 1.0))


@pytest.mark.parametrize("call, match", [
    (lambda: camera.perspective(60, 1, 0, 10), r"near must be > 0 for a perspective projection, got 0"),
    (lambda: camera.perspective(60, 1, -1, 10), r"near must be > 0.*got -1"),
    (lambda: camera.perspective(60, 1, 2, 2), r"near and far must differ, both are 2"),
    (lambda: camera.perspective(0, 1, 1, 2), r"fovy must be in \(0, 180\) degrees, got 0"),
    (lambda: camera.perspective(180, 1, 1, 2), r"fovy must be in \(0, 180\) degrees, got 180"),
    (lambda: camera.perspective(60, 0, 1, 2), r"aspect must be > 0, got 0"),
    (lambda: camera.perspective(60, -2, 1, 2), r"aspect must be > 0, got -2"),
    (lambda: camera.perspective(np.nan, 1, 1, 2), r"fovy must be finite, got nan"),
    (lambda: camera.look_at([1, 2, 3], [1, 2, 3], [0, 1, 0]), r"eye and target must differ, both are \(1.0, 2.0, 3.0\)"),
    (lambda: camera.look_at([0, 0, 0], [0, 5, 0], [0, 1, 0]), r"up \(0.0, 1.0, 0.0\) is parallel to the view direction"),
    (lambda: camera.look_at([0, 0, 0], [0, 0, -1], [0, 0, 0]), r"up must have non-zero length"),
    (lambda: camera.frustum(-1, 1, -1, 1, 1, 1), r"near and far must differ"),
    (lambda: camera.frustum(1, 1, -1, 1, 1, 2), r"left and right must differ, both are 1"),
    (lambda: camera.frustum(-1, 1, -1, 1, 0, 2), r"near must be > 0"),
    (lambda: camera.ortho(-1, 1, 2, 2, 1, 2), r"bottom and top must differ"),
    (lambda: camera.viewport(0, 0, -5, 10), r"width must be >= 0, got -5"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
