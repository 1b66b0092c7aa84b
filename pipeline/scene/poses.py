"""What a scene file's transforms, rotations, cameras and keyframes mean, as 4x4 matrices.

Everything is built with the math library (:mod:`pipeline.math.transforms`,
:mod:`pipeline.math.orientation`, :mod:`pipeline.math.quaternion`, :mod:`pipeline.math.camera`)
in float64, in the lecture's conventions: column vectors, M = T R S applies
S first, angles in degrees.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pipeline.math import camera as cam
from pipeline.math import transforms as tf
from pipeline.math.orientation import euler_to_matrix
from pipeline.math.quaternion import Quat, lerp, slerp
from pipeline.scene import schema as s


def rotation_matrix(rot: s.Rotation) -> np.ndarray:
    """The 4x4 matrix of one rotation, about the origin or about ``rot.about``."""
    form = rot.form
    if form == "line":
        p, q = rot.line  # type: ignore[misc]
        return tf.rotate_about_line(p, q, rot.angle)
    if form in ("euler", "fixed"):
        m = np.eye(4)
        m[:3, :3] = euler_to_matrix(getattr(rot, form), rot.order, intrinsic=form == "euler")
    elif form == "axis":
        m = tf.rotate(rot.axis, rot.angle)
    elif form == "quaternion":
        m = Quat(rot.quaternion).normalized().to_matrix4()
    else:
        m = {"x": tf.rotate_x, "y": tf.rotate_y, "z": tf.rotate_z}[form](getattr(rot, form))
    if rot.about is not None:
        m = tf.compose(tf.translate(*rot.about), m, tf.translate(*(-np.asarray(rot.about))))
    return m


def rotation_quat(rot: s.Rotation) -> Quat:
    """The rotation part of ``rot`` as a unit quaternion (for slerp and lerp)."""
    if rot.form == "quaternion":
        return Quat(rot.quaternion).normalized()
    return Quat.from_matrix(rotation_matrix(rot)[:3, :3])


def scale_matrix(value: float | Sequence[float] | s.Scale) -> np.ndarray:
    """A uniform or per-axis scale, about the origin or about a point."""
    if isinstance(value, s.Scale):
        return tf.scale(*_three(value.factor), about=value.about)
    return tf.scale(*_three(value))


def _three(value: float | Sequence[float]) -> tuple[float, float, float]:
    return (value, value, value) if isinstance(value, (int, float)) else tuple(value)  # type: ignore[return-value]


def step_matrix(step: s.Transform) -> np.ndarray:
    """One step: its ``matrix``, or T R S of the keys it has (identity for those it lacks)."""
    if step.matrix is not None:
        return np.array(step.matrix, np.float64)
    parts = [np.eye(4)]
    if step.translate is not None:
        parts.append(tf.translate(*step.translate))
    if step.rotate is not None:
        parts.append(rotation_matrix(step.rotate))
    if step.scale is not None:
        parts.append(scale_matrix(step.scale))
    return tf.compose(*parts)


def transform_matrix(transform: s.Transform | list[s.Transform]) -> np.ndarray:
    """A transform as written: a list [A, B, C] composes to A B C, so C acts first."""
    steps = transform if isinstance(transform, list) else [transform]
    return tf.compose(np.eye(4), *(step_matrix(step) for step in steps))


def _segment(times: np.ndarray, t: float) -> tuple[int, float]:
    """The keyframe interval holding ``t`` and how far along it ``t`` is; held before and after the keys."""
    if t <= times[0] or len(times) == 1:
        return 0, 0.0
    if t >= times[-1]:
        return len(times) - 2, 1.0
    i = int(np.searchsorted(times, t, side="right")) - 1
    return i, float((t - times[i]) / (times[i + 1] - times[i]))


def _lerp(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    return (1.0 - u) * a + u * b


def keyed_pose(keys: Sequence[s.ObjectKey], interpolation: str, t: float) -> np.ndarray:
    """T(t) R(t) S(t) of an object's keyframes at time ``t``.

    Translation and scale are interpolated linearly; rotation by ``slerp``
    (constant angular speed), ``lerp`` (normalised lerp of the quaternions)
    or ``euler`` (each Euler angle linearly, which shows how Euler angles
    take another path).
    """
    times = np.array([k.time for k in keys])
    i, u = _segment(times, t)
    a, b = keys[i], keys[min(i + 1, len(keys) - 1)]

    def channel(get, identity: np.ndarray) -> np.ndarray:
        va, vb = get(a), get(b)
        return _lerp(identity if va is None else np.asarray(_three(va), float),
                     identity if vb is None else np.asarray(_three(vb), float), u)

    translate = channel(lambda k: k.translate, np.zeros(3))
    scale = channel(lambda k: k.scale, np.ones(3))
    if interpolation == "euler" and (a.rotate is not None or b.rotate is not None):
        form = (a.rotate or b.rotate).form           # load_scene checked that both are alike
        angles = channel(lambda k: None if k.rotate is None else getattr(k.rotate, form), np.zeros(3))
        rotation = np.eye(4)
        rotation[:3, :3] = euler_to_matrix(angles, (a.rotate or b.rotate).order, intrinsic=form == "euler")
    else:
        qa = Quat.identity() if a.rotate is None else rotation_quat(a.rotate)
        qb = Quat.identity() if b.rotate is None else rotation_quat(b.rotate)
        rotation = (slerp if interpolation == "slerp" else lerp)(qa, qb, u).to_matrix4()
    return tf.compose(tf.translate(*translate), rotation, tf.scale(*scale))


def view_matrix(camera: s.Camera, t: float = 0.0) -> np.ndarray:
    """mV at time ``t``: look_at, or the inverse of the camera's pose T(position) R."""
    keys = camera.keyframes
    i, u = _segment(np.array([k.time for k in keys]), t) if keys else (0, 0.0)
    a, b = (keys[i], keys[min(i + 1, len(keys) - 1)]) if keys else (None, None)

    def keyed(name: str) -> np.ndarray:
        base = np.asarray(getattr(camera, name), float)
        if a is None:
            return base
        va, vb = getattr(a, name), getattr(b, name)
        return _lerp(base if va is None else np.asarray(va, float), base if vb is None else np.asarray(vb, float), u)

    if camera.eye is not None:
        return cam.look_at(keyed("eye"), keyed("target"), camera.up)
    rotation = rotation_quat(camera.rotate)  # type: ignore[arg-type]
    if a is not None:
        qa = rotation if a.rotate is None else rotation_quat(a.rotate)
        qb = rotation if b.rotate is None else rotation_quat(b.rotate)
        rotation = slerp(qa, qb, u)
    pose = tf.compose(tf.translate(*keyed("position")), rotation.to_matrix4())
    return tf.inverse_affine(pose)


def projection_matrix(camera: s.Camera, aspect: float) -> np.ndarray:
    """mP: gluPerspective (the default) or glOrtho, with the output's aspect ratio."""
    if camera.orthographic is None:
        p = camera.perspective or s.Perspective()
        return cam.perspective(p.fovy, aspect, p.near, p.far)
    o = camera.orthographic
    if o.height is not None:
        half_h = o.height / 2
        return cam.ortho(-half_h * aspect, half_h * aspect, -half_h, half_h, o.near, o.far)
    return cam.ortho(o.left, o.right, o.bottom, o.top, o.near, o.far)
