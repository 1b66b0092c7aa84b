"""Hypothesis strategies for angles, axes and quaternions, edge cases included."""

import numpy as np
from hypothesis import strategies as st

finite = dict(allow_nan=False, allow_infinity=False)

# Angles in degrees: anywhere, plus values within a hair of +-90 and of 0/180,
# where Euler decompositions meet gimbal lock.
near_lock = st.builds(lambda base, eps: base + eps,
                      st.sampled_from([-180.0, -90.0, 0.0, 90.0, 180.0]),
                      st.floats(-1e-6, 1e-6, **finite))
angle = st.one_of(st.floats(-360.0, 360.0, **finite), near_lock, st.sampled_from([-90.0, 90.0]))
angles3 = st.tuples(angle, angle, angle).map(np.array)

# Unit-ish axes: random directions and the coordinate axes themselves.
_direction = st.tuples(*[st.floats(-1.0, 1.0, **finite)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3)
axis = st.one_of(
    _direction.map(np.array),
    st.sampled_from([(0, 0, 1), (0, 0, -1), (0, 1, 0), (1, 0, 0), (0, -1, 0)]).map(lambda v: np.array(v, float)),
)


def _unit4(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


unit_quat_xyzw = st.tuples(*[st.floats(-1.0, 1.0, **finite)] * 4).filter(
    lambda v: np.linalg.norm(v) > 1e-2).map(_unit4)
point3 = st.tuples(*[st.floats(-100.0, 100.0, **finite)] * 3).map(np.array)
