"""``pipeline stages SCENE -o DIR``: one picture per coordinate space, drawn off-screen by pyvista, and an index.html.

Model space shows one object's mesh with its own axes; world space every
object, the world's axes and the camera as its view frustum; view space the
same with the camera at the origin looking down -z; clip space the
gl_Position (x, y, z) of every vertex; NDC the [-1, 1] cube with the
clipped geometry inside; window space the rendered image with the viewport's
rectangle. The positions are the traced records' own arrays.
"""

from __future__ import annotations

import html
import os
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.images.files import ImageWriteError
from pipeline.scene import Frame, Scene

SPACES = ("model", "world", "view", "clip", "ndc", "window")
TITLES = {"model": "model space", "world": "world space", "view": "view space (eye at the origin, looking down -z)",
          "clip": "clip space (x, y, z of gl_Position)", "ndc": "normalised device coordinates",
          "window": "window space (pixels; the viewport outlined)"}
SIZE = (640, 480)


def _faces(trace: Any) -> np.ndarray:
    """(P, k) rows of the traced vertex arrays making each primitive."""
    return trace.primitives.vertices


def _poly(pv: Any, points: np.ndarray, faces: np.ndarray) -> Any:
    k = faces.shape[1]
    cells = np.hstack([np.full((len(faces), 1), k), faces]).astype(np.int64).reshape(-1)
    points = np.asarray(points, np.float64)
    if k == 3:
        return pv.PolyData(points, faces=cells)
    if k == 2:
        return pv.PolyData(points, lines=cells)
    return pv.PolyData(points, verts=cells)


FRUSTUM_EDGES = ((0, 1), (1, 3), (3, 2), (2, 0), (4, 5), (5, 7), (7, 6), (6, 4), (0, 4), (1, 5), (2, 6), (3, 7))


def frustum_corners(projection: np.ndarray, depth: float, view: np.ndarray | None = None) -> np.ndarray:
    """The view volume's 8 corners (near ones first, x fastest), cut at ``depth`` in front of the eye so the
    scene is not lost in it; :data:`FRUSTUM_EDGES` joins them.

    The NDC cube's corners go back through mP^-1 into view space; the far
    corners slide along the frustum's edges (lines, for either projection)
    to the given depth; ``view`` takes them on into world space.
    """
    corners = np.array([[x, y, z, 1.0] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)])
    back = corners @ np.linalg.inv(projection).T
    points = back[:, :3] / back[:, 3:]
    near, far = -points[0, 2], -points[4, 2]
    t = min(1.0, max(0.0, (depth - near) / (far - near))) if far != near else 1.0
    points[4:] = points[:4] + (points[4:] - points[:4]) * t
    if view is not None:
        world = np.c_[points, np.ones(8)] @ np.linalg.inv(view).T
        points = world[:, :3]
    return points


def _frustum(pv: Any, projection: np.ndarray, depth: float, view: np.ndarray | None = None) -> Any:
    """The frustum's edges as lines (:func:`frustum_corners`)."""
    points = frustum_corners(projection, depth, view)
    return pv.PolyData(points, lines=np.hstack([[2, a, b] for a, b in FRUSTUM_EDGES]))


def _colour(obj: Any) -> tuple[float, float, float]:
    return tuple(obj.spec.color[:3])  # type: ignore[return-value]


def _plotter(pv: Any, title: str) -> Any:
    p = pv.Plotter(off_screen=True, window_size=SIZE)
    p.set_background("white")
    p.add_text(title, font_size=12, color="black")
    return p


def _scene_space(pv: Any, frame: Frame, scene: Scene, space: str, out: Path) -> None:
    p = _plotter(pv, TITLES[space])
    for obj, drawn in zip(scene.objects, frame.objects):
        g = drawn.trace.geometry
        positions = {"world": g.pos_world, "view": g.pos_view, "clip": g.pos_clip}[space][:, :3]
        p.add_mesh(_poly(pv, positions, _faces(drawn.trace)), color=_colour(obj), show_edges=False,
                   point_size=6, line_width=2)
    view, projection = scene.view_matrix(frame.time), scene.projection_matrix()
    # The frustum is drawn to a little beyond the farthest vertex, not to the far plane.
    depth = 1.2 * max(float((-o.trace.geometry.pos_view[:, 2]).max()) for o in frame.objects)
    if space in ("world", "view"):
        p.add_mesh(_frustum(pv, projection, depth, view if space == "world" else None), color="black", line_width=2)
        _axes(p)
        p.show_grid(color="grey")
    else:
        p.show_grid(color="grey", xtitle="x_clip", ytitle="y_clip", ztitle="z_clip")
    _y_up(p)
    p.screenshot(out)
    p.close()


def _axes(p: Any, fraction: float = 0.25) -> None:
    """The space's x, y, z axes at its origin, ``fraction`` of the drawn extent long (so their labels stand apart)."""
    x0, x1, y0, y1, z0, z1 = p.bounds
    length = fraction * max(x1 - x0, y1 - y0, z1 - z0, 1e-6)
    p.add_axes_at_origin(labels_off=False).SetTotalLength(length, length, length)


def _y_up(p: Any) -> None:
    """A three-quarter view with +y up, as GL's spaces are drawn (pyvista's default is z up)."""
    p.camera_position = "xy"
    p.camera.azimuth = 35
    p.camera.elevation = 25
    p.reset_camera()


def _model_space(pv: Any, frame: Frame, scene: Scene, index: int, out: Path) -> None:
    obj, drawn = scene.objects[index], frame.objects[index]
    p = _plotter(pv, f"{TITLES['model']}: {obj.name}")
    p.add_mesh(_poly(pv, drawn.trace.geometry.pos_model[:, :3], _faces(drawn.trace)), color=_colour(obj),
               point_size=6, line_width=2, opacity=0.6)    # see-through: the axes start inside it
    _axes(p, 0.8)
    p.show_grid(color="grey")
    _y_up(p)
    p.screenshot(out)
    p.close()


def _ndc_space(pv: Any, frame: Frame, scene: Scene, out: Path) -> None:
    p = _plotter(pv, TITLES["ndc"])
    p.add_mesh(pv.Box((-1, 1, -1, 1, -1, 1)).extract_all_edges(), color="black", line_width=2)
    for obj, drawn in zip(scene.objects, frame.objects):
        ndc = drawn.trace.ndc.pos_ndc                       # (T, k, 3): the clipped primitives
        if len(ndc):
            k = ndc.shape[1]
            faces = np.arange(len(ndc) * k).reshape(-1, k)
            p.add_mesh(_poly(pv, ndc.reshape(-1, 3), faces), color=_colour(obj), point_size=6, line_width=2)
    p.show_grid(color="grey", xtitle="x_ndc", ytitle="y_ndc", ztitle="z_ndc")
    _y_up(p)
    p.screenshot(out)
    p.close()


def _window_space(pv: Any, frame: Frame, out: Path) -> None:
    fb = frame.framebuffer
    p = _plotter(pv, TITLES["window"])
    plane = pv.Plane(center=(fb.width / 2, fb.height / 2, 0), direction=(0, 0, 1), i_size=fb.width,
                     j_size=fb.height)
    plane.texture_map_to_plane(inplace=True)
    # A texture's rows run top first, as an image file's: fb.image(), not fb.color (bottom row first).
    p.add_mesh(plane, texture=pv.numpy_to_texture(np.ascontiguousarray(fb.image()[..., :3])))
    x, y, w, h = frame.objects[0].trace.state.viewport
    rect = np.array([[x, y, 1], [x + w, y, 1], [x + w, y + h, 1], [x, y + h, 1]], float)
    p.add_mesh(pv.PolyData(rect, lines=[5, 0, 1, 2, 3, 0]), color="red", line_width=3)
    p.view_xy()
    p.screenshot(out)
    p.close()


def write_space_picture(frame: Frame, scene: Scene, space: str, path: str | os.PathLike[str],
                        model_object: int = 0) -> Path:
    """Write the picture of one coordinate space (one of :data:`SPACES`) to ``path``."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ImageWriteError(f"{path}: the folder {str(path.parent)!r} does not exist")
    _use_offscreen_window()
    import pyvista as pv

    if space == "model":
        _model_space(pv, frame, scene, model_object, path)
    elif space in ("world", "view", "clip"):
        _scene_space(pv, frame, scene, space, path)
    elif space == "ndc":
        _ndc_space(pv, frame, scene, path)
    else:
        _window_space(pv, frame, path)
    return path


def _use_offscreen_window() -> None:
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        # No display: VTK's off-screen Mesa window, rather than an X window that fails with a warning first.
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")


def write_stage_pictures(frame: Frame, scene: Scene, folder: str | os.PathLike[str], model_object: int = 0) -> list[Path]:
    """Write 1_model.png ... 6_window.png and index.html into ``folder``; the frame must be traced."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {space: folder / f"{i + 1}_{space}.png" for i, space in enumerate(SPACES)}
    for space, path in paths.items():
        write_space_picture(frame, scene, space, path, model_object)
    index = folder / "index.html"
    index.write_text(_index_html(frame, scene, model_object, paths), encoding="utf-8")
    return [*paths.values(), index]


def _matrix(name: str, m: np.ndarray) -> str:
    rows = "\n".join("  ".join(f"{v:9.4f}" for v in row) for row in np.asarray(m))
    return f"<pre><b>{html.escape(name)}</b>\n{rows}</pre>"


def _index_html(frame: Frame, scene: Scene, index: int, paths: dict[str, Path]) -> str:
    between = {"model": _matrix(f"mM of {scene.objects[index].name} (model -> world)",
                                scene.model_matrix(index, frame.time)),
               "world": _matrix("mV (world -> view)", scene.view_matrix(frame.time)),
               "view": _matrix("mP (view -> clip)", scene.projection_matrix()),
               "clip": "<p>divide by w (perspective division)</p>",
               "ndc": f"<p>viewport {frame.objects[0].trace.state.viewport} and depth range "
                      f"{frame.objects[0].trace.state.depth_range}</p>"}
    body = []
    for space in SPACES:
        body.append(f"<h2>{html.escape(TITLES[space])}</h2><img src='{paths[space].name}' alt='{space}'>")
        if space in between:
            body.append(between[space])
    return ("<!doctype html><html><head><meta charset='utf-8'><title>pipeline stages: "
            f"{html.escape(scene.file)}</title></head><body><h1>{html.escape(scene.file)}: the coordinate "
            f"spaces in pipeline order</h1>{''.join(body)}</body></html>\n")
