"""The stage pictures (pipeline.debug.pictures) keep GL's +y up in every space, the window's as fb.image() shows it."""

import numpy as np
import pytest

import pipeline as pl
from pipeline.debug.pictures import write_space_picture
from pipeline.images.files import read_image

# A red cube above a blue one, seen from +z: in every space but model space red is drawn above blue.
ABOVE_BELOW = """
[output]
width = 96
height = 72
[camera]
eye = [0, 0, 8]
target = [0, 0, 0]
[[objects]]
name = "above"
mesh = "cube"
color = [0.9, 0.1, 0.1]
transform = { translate = [0, 1.5, 0] }
[[objects]]
name = "below"
mesh = "cube"
color = [0.1, 0.1, 0.9]
transform = { translate = [0, -1.5, 0] }
"""


def _rows(image: np.ndarray) -> tuple[float, float]:
    """Mean row (top = 0) of the reddish and of the bluish pixels."""
    rgb = image[..., :3].astype(np.int32)
    r, b = rgb[..., 0], rgb[..., 2]
    red, blue = (r > 60) & (r > 2 * b), (b > 60) & (b > 2 * r)
    assert red.sum() > 50 and blue.sum() > 50, "both cubes are in the picture"
    rows = np.indices(red.shape)[0]
    return float(rows[red].mean()), float(rows[blue].mean())


@pytest.fixture(scope="module")
def traced():
    scene = pl.load_scene(text=ABOVE_BELOW)
    return scene, pl.render(scene, trace=True)


def test_the_frame_itself_has_red_above_blue(traced):
    _, frame = traced
    red, blue = _rows(frame.framebuffer.image())
    assert red < blue


@pytest.mark.parametrize("space", ["world", "view", "clip", "ndc", "window"])
def test_each_space_is_drawn_with_y_up(traced, space, tmp_path):
    scene, frame = traced
    path = write_space_picture(frame, scene, space, tmp_path / f"{space}.png")
    red, blue = _rows(read_image(path))
    assert red < blue, f"the {space}-space picture is upside down"


def test_the_frustum_is_the_view_volume_cut_at_the_given_depth():
    """The frustum drawn in view space: its corners are those of the perspective's volume worked out from the
    field of view (PyGLM builds the matrix), the far ones moved in to the given depth, and its 12 lines are
    the box's edges: each joins two corners that differ in one of left/right, bottom/top, near/far."""
    import pyvista as pv
    from pyglm import glm

    from pipeline.debug.pictures import _frustum

    near, far, fovy, aspect, depth = 1.0, 10.0, 0.8, 1.5, 4.0
    projection = np.array(glm.perspective(fovy, aspect, near, far))
    assert projection[3, 2] == -1                           # row-major: w_clip = -z_view
    mesh = _frustum(pv, projection, depth)
    corners = {}
    for z in (near, depth):
        h = z * np.tan(fovy / 2)
        for sx in (-1, 1):
            for sy in (-1, 1):
                corners[(sx, sy, z)] = np.array([sx * h * aspect, sy * h, -z])
    points = np.asarray(mesh.points)
    assert len(points) == 8
    found = {}
    for key, corner in corners.items():
        (i,) = np.flatnonzero(np.isclose(points, corner, rtol=1e-6, atol=1e-9).all(axis=1))
        found[i] = key
    lines = np.asarray(mesh.lines).reshape(-1, 3)
    assert (lines[:, 0] == 2).all()
    edges = {frozenset((found[a], found[b])) for _, a, b in lines}
    expected = {frozenset((k, j)) for k in corners for j in corners if sum(u != v for u, v in zip(k, j)) == 1}
    assert len(expected) == 12 and edges == expected


@pytest.mark.parametrize("index, hue", [(0, 0), (1, 2)], ids=["red object", "blue object"])
def test_the_model_space_picture_shows_the_chosen_object_in_its_colour(traced, tmp_path, index, hue):
    scene, frame = traced
    rgb = read_image(write_space_picture(frame, scene, "model", tmp_path / "m.png", model_object=index))
    rgb = rgb[..., :3].astype(np.int32)
    other = 2 - hue
    ours, theirs = ((rgb[..., hue] - rgb[..., other]) > 60).sum(), ((rgb[..., other] - rgb[..., hue]) > 60).sum()
    assert ours > 500 and ours > 10 * theirs, (ours, theirs)        # the other hue: the axes' thin lines


def test_primitives_become_faces_lines_or_points_of_the_picture():
    """Triangles are drawn as VTK triangles, lines as lines, points as vertices (a wireframe or a point cloud
    would show another mesh)."""
    import pyvista as pv

    from pipeline.debug.pictures import _poly

    points = np.random.default_rng(2).random((6, 3))
    triangles = _poly(pv, points, np.array([[0, 1, 2], [3, 4, 5]]))
    assert triangles.n_cells == 2 and set(triangles.cast_to_unstructured_grid().celltypes) == {pv.CellType.TRIANGLE}
    lines = _poly(pv, points, np.array([[0, 1], [2, 3], [4, 5]]))
    assert lines.n_cells == 3 and set(lines.cast_to_unstructured_grid().celltypes) == {pv.CellType.LINE}
    dots = _poly(pv, points, np.arange(6)[:, None])
    assert dots.n_cells == 6 and set(dots.cast_to_unstructured_grid().celltypes) == {pv.CellType.VERTEX}
    np.testing.assert_array_equal(triangles.points, points)
