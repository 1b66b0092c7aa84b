"""The geometry stages and the scene's transforms, against numbers worked out independently."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from pipeline.reference.shaders import run_vertex_shader
from pipeline.scene import load_scene, poses, render
from pipeline.scene import schema as s
from pipeline.scene.diff import diff_scene

pytestmark = pytest.mark.usefixtures("pipeline_engine")   # every test on both engines

CUBE_AT_FIVE = """
[output]
width = 100
height = 100
[camera]
eye = [0, 0, 5]
target = [0, 0, 0]
perspective = { fovy = 90, near = 1, far = 10 }
[[objects]]
mesh = "cube"
"""


def test_vertex_0_of_a_unit_cube_in_every_space():
    frame = render(load_scene(text=CUBE_AT_FIVE), trace=True)
    trace = frame.objects[0].trace
    g = trace.geometry
    x, y, z, w = g.pos_model[0].astype(np.float64)
    assert w == 1 and max(abs(x), abs(y), abs(z)) == 0.5          # a corner of the unit cube
    # World: mM is the identity. View: the camera at (0, 0, 5) looking down -z moves the world by -5 in z.
    np.testing.assert_array_equal(g.pos_world[0], [x, y, z, 1])
    np.testing.assert_array_equal(g.pos_view[0], [x, y, z - 5, 1])
    # Clip: fovy 90 and aspect 1 give f = 1/tan(45) = 1; near 1, far 10.
    n, f, zv = 1.0, 10.0, z - 5
    expected_clip = [x, y, (f + n) / (n - f) * zv + 2 * f * n / (n - f), -zv]
    np.testing.assert_allclose(g.pos_clip[0], expected_clip, rtol=1e-6, atol=1e-6)
    # The vertex shader's own gl_Position is the same, to the bit (same products in the same order) ...
    np.testing.assert_array_equal(trace.shaded.pos_clip, g.pos_clip)
    # ... and llvmpipe's, by transform feedback, agrees.
    call = frame.objects[0].call
    vs = call.program.vertex
    gl = run_vertex_shader(vs, call.attributes, {k: v for k, v in call.uniforms.items() if k in vs.interface.uniforms})
    np.testing.assert_allclose(gl["gl_Position"][0], expected_clip, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(gl["v_position_world"][0], [x, y, z], rtol=0, atol=0)


def test_scene_diff_reports_world_and_view_identical_to_llvmpipe():
    (name, report), = diff_scene(load_scene(text=CUBE_AT_FIVE))
    assert [st.stage for st in report.stages[:3]] == ["world coordinates", "view coordinates", "clip coordinates"]
    for stage in ("world coordinates", "view coordinates", "coverage"):
        assert report.stage(stage).compared > 0 and report.stage(stage).differing == 0, str(report)


ORDERS = ["xyz", "zyx", "yxz", "xzx", "zyz"]


@pytest.mark.parametrize("order", ORDERS)
def test_euler_and_fixed_rotations_are_scipys_intrinsic_and_extrinsic(order, rng):
    angles = rng.uniform(-180, 180, 3)
    euler = poses.rotation_matrix(s.Rotation(euler=tuple(angles), order=order))
    fixed = poses.rotation_matrix(s.Rotation(fixed=tuple(angles), order=order))
    np.testing.assert_allclose(euler[:3, :3], Rotation.from_euler(order.upper(), angles, degrees=True).as_matrix(),
                               atol=1e-12)
    np.testing.assert_allclose(fixed[:3, :3], Rotation.from_euler(order, angles, degrees=True).as_matrix(), atol=1e-12)


def test_axis_angle_quaternion_and_about_a_point(rng):
    axis, angle = rng.normal(size=3), 37.0
    expected = Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.radians(angle)).as_matrix()
    np.testing.assert_allclose(poses.rotation_matrix(s.Rotation(axis=tuple(axis), angle=angle))[:3, :3], expected,
                               atol=1e-12)
    q = Rotation.from_matrix(expected).as_quat()                  # scipy is (x, y, z, w), as we are
    np.testing.assert_allclose(poses.rotation_matrix(s.Rotation(quaternion=tuple(q)))[:3, :3], expected, atol=1e-12)
    pivot = np.array([1.0, 2.0, 3.0])
    m = poses.rotation_matrix(s.Rotation(axis=tuple(axis), angle=angle, about=tuple(pivot)))
    np.testing.assert_allclose(m[:3, :3] @ pivot + m[:3, 3], pivot, atol=1e-12)    # the pivot stays put
    p = rng.normal(size=3)
    np.testing.assert_allclose(m[:3, :3] @ p + m[:3, 3], expected @ (p - pivot) + pivot, atol=1e-12)


def test_rotation_about_a_line_keeps_the_line_and_turns_counter_clockwise_seen_from_q():
    p, q = np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.0, 2.0])       # a line parallel to +z
    m = poses.rotation_matrix(s.Rotation(line=(tuple(p), tuple(q)), angle=90))
    for point in (p, q, (p + q) / 2):
        np.testing.assert_allclose(m[:3, :3] @ point + m[:3, 3], point, atol=1e-12)
    # Seen from q looking back towards p (down -z), counter-clockwise takes +x to +y about the line.
    np.testing.assert_allclose(m[:3, :3] @ [2.0, 0.0, 1.0] + m[:3, 3], [1.0, 1.0, 1.0], atol=1e-12)


def test_transform_lists_compose_as_written_and_a_table_is_t_r_s():
    t, r, sc = s.Transform(translate=(1, 2, 3)), s.Transform(rotate=s.Rotation(z=90)), s.Transform(scale=(2, 1, 1))
    p = np.array([1.0, 0.0, 0.0, 1.0])
    trs = poses.transform_matrix([t, r, sc])
    np.testing.assert_allclose(trs @ p, [1, 2 + 2, 3, 1], atol=1e-12)            # S: (2,0,0), R: (0,2,0), T
    np.testing.assert_allclose(poses.transform_matrix(s.Transform(translate=(1, 2, 3), rotate=s.Rotation(z=90),
                                                                   scale=(2, 1, 1))), trs, atol=1e-12)
    srt = poses.transform_matrix([sc, r, t])
    np.testing.assert_allclose(srt @ p, [2 * -2, 2, 3, 1], atol=1e-12)           # T: (2,2,3), R: (-2,2,3), S


def test_an_empty_transform_list_is_the_identity_the_empty_product():
    """``transform = []`` composes no step: the model matrix is I, and the object is drawn where no transform
    draws it."""
    bare = load_scene(text=CUBE_AT_FIVE)
    empty = load_scene(text=CUBE_AT_FIVE + "transform = []\n")
    assert np.array_equal(empty.model_matrix(0, 0.0), np.eye(4))
    drawn, expected = render(empty).framebuffer, render(bare).framebuffer
    assert np.array_equal(drawn.color, expected.color) and np.array_equal(drawn.depth, expected.depth)
    assert (expected.depth < 1).any()


def test_scale_about_a_point_keeps_the_point():
    m = poses.scale_matrix(s.Scale(factor=(2, 3, 4), about=(1, 1, 1)))
    np.testing.assert_allclose(m @ [1, 1, 1, 1], [1, 1, 1, 1])
    np.testing.assert_allclose(m @ [2, 2, 2, 1], [3, 4, 5, 1])


def test_keyframes_slerp_lerp_and_euler_interpolation(rng):
    a, b = (10.0, 20.0, 30.0), (100.0, -40.0, 150.0)
    keys = [s.ObjectKey(time=0.0, translate=(0, 0, 0), rotate=s.Rotation(euler=a)),
            s.ObjectKey(time=2.0, translate=(4, 0, 0), rotate=s.Rotation(euler=b), scale=3.0)]
    t = 0.7
    m = poses.keyed_pose(keys, "slerp", t)
    ends = Rotation.from_euler("XYZ", [a, b], degrees=True)
    np.testing.assert_allclose(m[:3, 3], [4 * t / 2, 0, 0])
    scale = 1 + (3 - 1) * t / 2
    np.testing.assert_allclose(m[:3, :3] / scale, Slerp([0, 2], ends)(t).as_matrix(), atol=1e-12)
    euler = poses.keyed_pose(keys, "euler", t)
    mid = np.array(a) + (np.array(b) - a) * t / 2
    np.testing.assert_allclose(euler[:3, :3] / scale, Rotation.from_euler("XYZ", mid, degrees=True).as_matrix(),
                               atol=1e-12)
    lerped = poses.keyed_pose(keys, "lerp", t)[:3, :3] / scale
    qa, qb = ends.as_quat()
    qb = qb if np.dot(qa, qb) >= 0 else -qb
    q = (1 - t / 2) * qa + t / 2 * qb
    np.testing.assert_allclose(lerped, Rotation.from_quat(q / np.linalg.norm(q)).as_matrix(), atol=1e-12)
    # Before the first key and after the last the pose holds.
    np.testing.assert_allclose(poses.keyed_pose(keys, "slerp", -1.0), poses.keyed_pose(keys, "slerp", 0.0))
    np.testing.assert_allclose(poses.keyed_pose(keys, "slerp", 9.0), poses.keyed_pose(keys, "slerp", 2.0))


def test_parent_world_matrix_is_the_parents_times_the_childs():
    scene = load_scene(text="""
[camera]
eye = [0, 0, 5]
target = [0, 0, 0]
[[objects]]
name = "car"
mesh = "cube"
transform = { translate = [1, 0, 0], rotate = { y = 90 } }
keyframes = [{ time = 0, translate = [0, 0, 0] }, { time = 1, translate = [0, 2, 0] }]
[[objects]]
name = "wheel"
parent = "car"
mesh = "cylinder"
transform = { translate = [0.5, 0, 0], scale = 0.3 }
""")
    car, wheel = scene.model_matrix(0, 0.5), scene.model_matrix(1, 0.5)
    # The keyframes act inside the transform: halfway, T(1, 0, 0) R_y(90) T(0, 1, 0) takes the origin to (1, 1, 0).
    np.testing.assert_allclose(car @ [0, 0, 0, 1], [1, 1, 0, 1], atol=1e-12)
    np.testing.assert_allclose(car @ [1, 0, 0, 1], [1, 1, -1, 1], atol=1e-12)
    np.testing.assert_allclose(wheel, car @ poses.transform_matrix(scene.spec.objects[1].transform), atol=1e-12)


def test_camera_posed_by_position_and_rotation_is_the_inverse_of_its_pose():
    scene = load_scene(text="""
[camera]
position = [1, 2, 3]
rotate = { y = 90 }
[[objects]]
mesh = "cube"
""")
    view = scene.view_matrix()
    # The camera's own origin goes to the view-space origin, and its -z (pointing along world -x) stays -z.
    np.testing.assert_allclose(view @ [1, 2, 3, 1], [0, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(view @ [0, 2, 3, 1], [0, 0, -1, 1], atol=1e-12)


def test_camera_keyframes_move_the_eye_linearly():
    scene = load_scene(text="""
[camera]
eye = [0, 0, 5]
target = [0, 0, 0]
keyframes = [{ time = 0, eye = [0, 0, 5] }, { time = 2, eye = [4, 0, 5] }]
[[objects]]
mesh = "cube"
""")
    view = scene.view_matrix(0.5)                   # the eye a quarter of the way: (1, 0, 5)
    np.testing.assert_allclose(np.linalg.inv(view)[:3, 3], [1, 0, 5], atol=1e-12)


def test_keyframes_at_uneven_times_interpolate_each_segment(rng):
    """Four keys at uneven times, some without a rotation or a scale (identity there): at times in every segment,
    on the keys, before and after, translation and scale are np.interp's and the rotation scipy's Slerp of the
    keys (the identity where a key has none): T R S."""
    times = [0.0, 0.25, 2.0, 2.1]
    translate = rng.uniform(-3, 3, (4, 3))
    scale = [None, (1.0, 2.0, 0.5), 3.0, None]
    axes = [(0, 0, 1), None, (1, 1, 0), (0, 1, 0)]
    angles = [40.0, 0.0, 170.0, -60.0]
    keys = [s.ObjectKey(time=t, translate=tuple(tr), scale=sc,
                        rotate=None if ax is None else s.Rotation(axis=ax, angle=an))
            for t, tr, sc, ax, an in zip(times, translate, scale, axes, angles)]
    scales = np.array([[1, 1, 1], [1, 2, 0.5], [3, 3, 3], [1, 1, 1]], float)
    rotations = Rotation.from_rotvec([np.radians(an) * np.asarray(ax, float) / np.linalg.norm(ax) if ax else (0, 0, 0)
                                      for ax, an in zip(axes, angles)])
    slerp = Slerp(times, rotations)
    for t in (-0.5, 0.0, 0.1, 0.25, 1.3, 2.0, 2.05, 2.1, 5.0):
        m = poses.keyed_pose(keys, "slerp", t)
        tc = min(max(t, times[0]), times[-1])
        expected_t = [np.interp(tc, times, translate[:, i]) for i in range(3)]
        expected_s = [np.interp(tc, times, scales[:, i]) for i in range(3)]
        np.testing.assert_allclose(m[:3, 3], expected_t, atol=1e-12)
        np.testing.assert_allclose(m[:3, :3], slerp(tc).as_matrix() * expected_s, atol=1e-12)


def test_camera_keyframes_at_uneven_times_look_from_the_interpolated_eye():
    """Three camera keys at uneven times, the target keyed on two of them: mV is PyGLM's lookAt from the eye and
    target np.interp gives."""
    from pyglm import glm

    scene = load_scene(text=CUBE_AT_FIVE.replace("target = [0, 0, 0]", "target = [0, 0, 0]\nkeyframes = ["
                                                 "{ time = 0, eye = [0, 0, 5] }, { time = 0.5, eye = [3, 1, 4], "
                                                 "target = [0, 1, 0] }, { time = 3, eye = [-2, 2, 6] }]"))
    times = [0, 0.5, 3]
    eyes = np.array([[0, 0, 5], [3, 1, 4], [-2, 2, 6]], float)
    targets = np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]], float)
    for t in (0.2, 0.5, 1.0, 2.9):
        eye = [np.interp(t, times, eyes[:, i]) for i in range(3)]
        target = [np.interp(t, times, targets[:, i]) for i in range(3)]
        expected = np.array(glm.lookAt(glm.dvec3(*eye), glm.dvec3(*target), glm.dvec3(0, 1, 0)))
        np.testing.assert_allclose(scene.view_matrix(t), expected, atol=1e-12)


@pytest.mark.parametrize("times, bad", [((0.0, 1.0, 1.0), 2), ((0.0, 2.0, 1.5, 3.0), 2), ((1.0, 1.0), 1)])
def test_keyframes_at_equal_or_decreasing_times_are_refused_naming_the_key(times, bad):
    from pipeline.errors import SceneError

    keys = ", ".join(f"{{ time = {t} }}" for t in times)
    with pytest.raises(SceneError, match=rf"objects\[0\]\.keyframes\[{bad}\]\.time.*must increase, got "
                                         rf"{times[bad - 1]:g} then {times[bad]:g}"):
        load_scene(text=CUBE_AT_FIVE + f"keyframes = [{keys}]\n")


@pytest.mark.parametrize("projection", ["perspective = { near = 2.0, far = 2.0 }",
                                        "orthographic = { height = 4, near = 2.0, far = 2.0 }"])
def test_far_equal_to_near_is_refused_naming_the_key(projection):
    from pipeline.errors import SceneError

    with pytest.raises(SceneError, match=r"camera\.(perspective|orthographic): (far \(2\) must be greater than "
                                         r"near \(2\)|near and far must differ)$"):      # the check's own words
        load_scene(text=CUBE_AT_FIVE.replace("perspective = { fovy = 90, near = 1, far = 10 }", projection))


@pytest.mark.parametrize("projection, expected", [
    ("orthographic = { left = -2, right = 3, bottom = -1, top = 4, near = 0.5, far = 20 }",
     lambda aspect, glm: glm.ortho(-2, 3, -1, 4, 0.5, 20)),
    ("orthographic = { height = 6, near = -1, far = 9 }",
     lambda aspect, glm: glm.ortho(-3 * aspect, 3 * aspect, -3, 3, -1, 9)),
    ("perspective = { fovy = 50, near = 0.25, far = 70 }",
     lambda aspect, glm: glm.perspective(np.radians(50), aspect, 0.25, 70)),
])
def test_projections_are_pyglms_on_a_non_square_output(projection, expected):
    from pyglm import glm

    text = CUBE_AT_FIVE.replace("perspective = { fovy = 90, near = 1, far = 10 }", projection)
    scene = load_scene(text=text.replace("width = 100", "width = 160"))
    np.testing.assert_allclose(scene.projection_matrix(), np.array(expected(1.6, glm)), rtol=1e-6, atol=1e-12)


SPHERE_IN_MODE = """
[output]
width = 40
height = 30
[camera]
eye = [1.5, 1.2, 3]
target = [0, 0, 0]
perspective = { fovy = 60, near = 1, far = 10 }
[[objects]]
mesh = "sphere"
state = { mode = "%s", cull = "none" }
"""


@pytest.mark.parametrize("mode", ["points", "lines", "line_strip", "line_loop", "triangles", "triangle_strip",
                                  "triangle_fan"])
def test_a_scene_draws_in_each_of_gls_primitive_modes_as_llvmpipe_does(mode):
    scene = load_scene(text=SPHERE_IN_MODE % mode)
    assert scene.draw_calls()[0].mode == mode
    (_, report), = diff_scene(scene)
    assert report.stage("colour").compared == 40 * 30 and report.stage("colour").differing == 0, str(report)


def test_each_built_in_mesh_the_readme_names_is_drawn_as_llvmpipe_draws_it():
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    (line,) = [row for row in readme.splitlines() if "# built-in:" in row]
    names = [name.strip() for name in line.split("# built-in:")[1].split(",")]
    assert len(names) == 8
    for name in names:
        scene = load_scene(text=(SPHERE_IN_MODE % "triangles").replace('mesh = "sphere"', f'mesh = "{name}"'))
        (_, report), = diff_scene(scene)
        colour = report.stage("colour")
        assert colour.compared == 40 * 30 and colour.differing == 0, f"{name}: {report}"
        assert len(np.unique(render(scene).framebuffer.color.reshape(-1, 4), axis=0)) > 1, name


def test_euler_keyframes_with_keys_lacking_a_rotation_take_each_angle_from_zero():
    """Fixed (extrinsic) angles in zyx order keyed on some keys only: each angle np.interp's of the keys' (0 where
    a key has none), the rotation scipy's of those angles; a segment of two keys without one is the identity. A
    uniform scale keyed on two keys is interpolated too."""
    times = [0.0, 1.0, 3.0, 4.0, 6.0]
    a, b = (10.0, 20.0, 30.0), (50.0, -40.0, 90.0)
    rotations = [a, None, b, None, None]
    keys = [s.ObjectKey(time=t, rotate=None if r is None else s.Rotation(fixed=r, order="zyx"), scale=sc)
            for t, r, sc in zip(times, rotations, [None, None, None, 2.0, 0.5])]
    angles = np.array([r or (0.0, 0.0, 0.0) for r in rotations])
    for t in (0.4, 1.0, 2.2, 3.5, 5.0):
        m = poses.keyed_pose(keys, "euler", t)
        scale = np.interp(t, times, [1, 1, 1, 2, 0.5])
        expected = Rotation.from_euler("zyx", [np.interp(t, times, angles[:, i]) for i in range(3)], degrees=True)
        np.testing.assert_allclose(m[:3, :3], expected.as_matrix() * scale, atol=1e-12, err_msg=f"t = {t}")


@pytest.mark.parametrize("interpolation", ["slerp", "lerp"])
def test_quaternion_keyframes_interpolate_the_unit_quaternions(interpolation, rng):
    """Keys given as quaternions (not of unit length): slerp is scipy's Slerp, lerp the normalised lerp of the
    unit quaternions on one hemisphere."""
    q = rng.normal(size=(2, 4)) * [[2.0], [0.5]]
    keys = [s.ObjectKey(time=t, rotate=s.Rotation(quaternion=tuple(v))) for t, v in zip((0.0, 2.0), q)]
    ends = Rotation.from_quat(q)
    for t in (0.3, 1.0, 1.9):
        m = poses.keyed_pose(keys, interpolation, t)[:3, :3]
        if interpolation == "slerp":
            expected = Slerp([0.0, 2.0], ends)(t)
        else:
            qa, qb = ends.as_quat()
            qb = qb if np.dot(qa, qb) >= 0 else -qb
            expected = Rotation.from_quat((1 - t / 2) * qa + t / 2 * qb)
        np.testing.assert_allclose(m, expected.as_matrix(), atol=1e-12)


def test_a_posed_camera_with_keyframes_is_the_inverse_of_its_interpolated_pose():
    """position linear and rotate slerped (scipy's Slerp) between the keys, the camera's own where a key has
    none; mV is the inverse of T(position) R."""
    scene = load_scene(text="""
[camera]
position = [1, 2, 3]
rotate = { quaternion = [0.1, 0.7, 0.0, 0.7] }
keyframes = [{ time = 0, rotate = { y = 30 } }, { time = 1, position = [0, 0, 5] },
             { time = 3, position = [2, 0, 0], rotate = { axis = [1, 1, 0], angle = 80 } }]
[[objects]]
mesh = "cube"
""")
    times = [0.0, 1.0, 3.0]
    positions = np.array([[1, 2, 3], [0, 0, 5], [2, 0, 0]], float)
    own = Rotation.from_quat([0.1, 0.7, 0.0, 0.7])
    keyed = Rotation.concatenate([Rotation.from_euler("y", 30, degrees=True), own,
                                  Rotation.from_rotvec(np.radians(80) * np.array([1, 1, 0]) / np.sqrt(2))])
    for t in (0.0, 0.5, 1.0, 2.5, 4.0):
        tc = min(t, 3.0)
        pose = np.eye(4)
        pose[:3, :3] = Slerp(times, keyed)(tc).as_matrix()
        pose[:3, 3] = [np.interp(tc, times, positions[:, i]) for i in range(3)]
        np.testing.assert_allclose(scene.view_matrix(t), np.linalg.inv(pose), atol=1e-12, err_msg=f"t = {t}")
    np.testing.assert_allclose(poses.view_matrix(scene.spec.camera), scene.view_matrix(0.0))   # time 0 by default


def test_a_camera_of_one_keyframe_holds_it_and_looks_along_its_own_up():
    from pyglm import glm

    scene = load_scene(text=CUBE_AT_FIVE.replace("target = [0, 0, 0]", "target = [0, 0, 0]\nup = [1, 1, 0]\n"
                                                 "keyframes = [{ time = 1, eye = [3, 1, 4] }]"))
    expected = np.array(glm.lookAt(glm.dvec3(3, 1, 4), glm.dvec3(0, 0, 0), glm.dvec3(1, 1, 0)))
    for t in (0.0, 1.0, 2.0):
        np.testing.assert_allclose(scene.view_matrix(t), expected, atol=1e-12)
