"""The view, projection and viewport matrices of OpenGL's fixed pipeline.

``look_at`` maps world space to view space (camera at the origin looking
down -z, y up, right-handed). ``perspective``, ``frustum`` and ``ortho``
map view space to clip space, whose visible volume is -w <= x, y, z <= w,
so that after the divide by w NDC spans [-1, 1] on every axis. ``viewport``
maps NDC to window coordinates. Each matches its GL or GLU namesake
(gluLookAt, gluPerspective, glFrustum, glOrtho, glViewport with
glDepthRange). Angles are in degrees; results are 4x4 float64.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pipeline.errors import InputError, shown
from pipeline.math import checks

# Below this |sin| between the view direction and ``up`` they are parallel.
PARALLEL_TOLERANCE = 1e-9


def _scalar(name: str, value: float) -> float:
    arr = checks.finite(name, value)
    if arr.ndim != 0:
        raise InputError(f"{name} must be a single number, got {shown(value)}")
    return float(arr)


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 1.0, 0.0)) -> np.ndarray:
    """The view matrix of a camera at ``eye`` looking at ``target``, ``up`` pointing up (gluLookAt)."""
    eye = checks.finite("eye", eye, last=3)
    target = checks.finite("target", target, last=3)
    up = checks.finite("up", up, last=3)
    if checks.close_points(eye, target):
        raise InputError(f"eye and target must differ, both are {shown(eye)}")
    up = checks.unit("up", up)
    forward = checks.normalize(target - eye)
    side = np.cross(forward, up)
    if np.linalg.norm(side) < PARALLEL_TOLERANCE:
        raise InputError(f"up {shown(up)} is parallel to the view direction {shown(forward)}")
    side /= np.linalg.norm(side)
    true_up = np.cross(side, forward)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = side, true_up, -forward
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def frustum(left: float, right: float, bottom: float, top: float, near: float, far: float) -> np.ndarray:
    """The perspective projection of the view frustum with the given near-plane rectangle (glFrustum)."""
    l, r, b, t = (_scalar(n, v) for n, v in (("left", left), ("right", right), ("bottom", bottom), ("top", top)))
    n, f = _scalar("near", near), _scalar("far", far)
    if n <= 0:
        raise InputError(f"near must be > 0 for a perspective projection, got {n}")
    if f <= 0:
        raise InputError(f"far must be > 0 for a perspective projection, got {f}")
    _distinct(l, r, b, t, n, f)
    return np.array([
        [2 * n / (r - l), 0.0, (r + l) / (r - l), 0.0],
        [0.0, 2 * n / (t - b), (t + b) / (t - b), 0.0],
        [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
        [0.0, 0.0, -1.0, 0.0],
    ])


def _distinct(l: float, r: float, b: float, t: float, n: float, f: float) -> None:
    for name_a, a, name_b, b_ in (("left", l, "right", r), ("bottom", b, "top", t), ("near", n, "far", f)):
        if a == b_:
            raise InputError(f"{name_a} and {name_b} must differ, both are {a}")


def perspective(fovy: float, aspect: float, near: float, far: float) -> np.ndarray:
    """The symmetric perspective projection of vertical field of view ``fovy`` degrees (gluPerspective)."""
    fovy, aspect = _scalar("fovy", fovy), _scalar("aspect", aspect)
    near, far = _scalar("near", near), _scalar("far", far)
    if not 0 < fovy < 180:
        raise InputError(f"fovy must be in (0, 180) degrees, got {fovy}")
    if aspect <= 0:
        raise InputError(f"aspect must be > 0, got {aspect}")
    if near <= 0:
        raise InputError(f"near must be > 0 for a perspective projection, got {near}")
    if far <= 0:
        raise InputError(f"far must be > 0 for a perspective projection, got {far}")
    if far == near:
        raise InputError(f"near and far must differ, both are {near}")
    f = 1.0 / np.tan(np.radians(fovy) / 2)
    return np.array([
        [f / aspect, 0.0, 0.0, 0.0],
        [0.0, f, 0.0, 0.0],
        [0.0, 0.0, (far + near) / (near - far), 2 * far * near / (near - far)],
        [0.0, 0.0, -1.0, 0.0],
    ])


def ortho(left: float, right: float, bottom: float, top: float, near: float, far: float) -> np.ndarray:
    """The orthographic projection of the box [left, right] x [bottom, top] x [-near, -far] (glOrtho)."""
    l, r, b, t = (_scalar(n, v) for n, v in (("left", left), ("right", right), ("bottom", bottom), ("top", top)))
    n, f = _scalar("near", near), _scalar("far", far)
    _distinct(l, r, b, t, n, f)
    return np.array([
        [2 / (r - l), 0.0, 0.0, -(r + l) / (r - l)],
        [0.0, 2 / (t - b), 0.0, -(t + b) / (t - b)],
        [0.0, 0.0, -2 / (f - n), -(f + n) / (f - n)],
        [0.0, 0.0, 0.0, 1.0],
    ])


def viewport(x: float, y: float, width: float, height: float, near: float = 0.0, far: float = 1.0) -> np.ndarray:
    """NDC to window coordinates, as glViewport(x, y, width, height) and glDepthRange(near, far) do.

    x_w = x + (x_ndc + 1) width / 2, y_w = y + (y_ndc + 1) height / 2 and
    z_w = near + (z_ndc + 1) (far - near) / 2. Window y grows upwards, row 0 at
    the bottom. As in GL, near and far are clamped to [0, 1]; a negative
    width or height is an error (GL_INVALID_VALUE).
    """
    x, y = _scalar("x", x), _scalar("y", y)
    w, h = _scalar("width", width), _scalar("height", height)
    if w < 0:
        raise InputError(f"width must be >= 0, got {w}")
    if h < 0:
        raise InputError(f"height must be >= 0, got {h}")
    n = min(max(_scalar("near", near), 0.0), 1.0)
    f = min(max(_scalar("far", far), 0.0), 1.0)
    return np.array([
        [w / 2, 0.0, 0.0, x + w / 2],
        [0.0, h / 2, 0.0, y + h / 2],
        [0.0, 0.0, (f - n) / 2, (f + n) / 2],
        [0.0, 0.0, 0.0, 1.0],
    ])
