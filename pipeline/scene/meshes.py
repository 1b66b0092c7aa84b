"""Meshes for scenes: pyvista's built-in shapes, files pyvista reads, and its shipped examples.

Every mesh becomes a :class:`Mesh`: triangles only, model-space positions,
one normal per vertex (pyvista's where the mesh has them, computed with
sharp edges kept otherwise), texture coordinates where the mesh has them,
and per-vertex colours for the coloured coordinate axes. pyvista is imported
here only, on first use, since it takes a while to import.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import PipelineError

# Edges sharper than this (degrees) get a normal per face, so a cone's base
# or a cylinder's caps look flat while their sides look round.
FEATURE_ANGLE = 40.0
# Built-in shapes fit the unit cube centred on the origin; curved ones are
# made with this many segments unless a scene says otherwise.
DEFAULT_RESOLUTION = 32


class MeshError(PipelineError, ValueError):
    """A mesh could not be made or read, or has no triangles."""


@dataclass(frozen=True)
class Mesh:
    """An indexed triangle mesh in model space, ready to be drawn."""

    positions: np.ndarray               # (N, 3) float32, model space
    normals: np.ndarray                 # (N, 3) float32, unit length, model space
    texcoords: np.ndarray | None        # (N, 2) float32, where the mesh has them
    colors: np.ndarray | None           # (N, 3) float32 in [0, 1], where the mesh has them
    triangles: np.ndarray               # (F, 3) int64, counter-clockwise seen from outside

    def edges(self) -> np.ndarray:
        """(E, 2) the triangles' edges, each once: what ``lines`` mode draws."""
        pairs = np.concatenate([self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]])
        return np.unique(np.sort(pairs, axis=1), axis=0)


def builtin(shape: str, resolution: int | None = None) -> Mesh:
    """One of :data:`pipeline.scene.schema.BUILTIN_MESHES`, made by pyvista, y up."""
    import pyvista as pv

    n = resolution or DEFAULT_RESOLUTION
    makers: dict[str, Any] = {
        "cube": lambda: pv.Cube(clean=False),
        "sphere": lambda: pv.Sphere(radius=0.5, theta_resolution=n, phi_resolution=n),
        "plane": lambda: pv.Plane(direction=(0, 1, 0), i_resolution=max(1, n // 4), j_resolution=max(1, n // 4)),
        "cylinder": lambda: pv.Cylinder(direction=(0, 1, 0), radius=0.5, height=1.0, resolution=n),
        "cone": lambda: pv.Cone(direction=(0, 1, 0), radius=0.5, height=1.0, resolution=n),
        "torus": lambda: pv.ParametricTorus(ringradius=0.35, crosssectionradius=0.15, u_res=n, v_res=n, w_res=n)
                 .rotate_x(90, inplace=False),
        "arrow": lambda: pv.Arrow(direction=(1, 0, 0), shaft_resolution=n, tip_resolution=n),
        "axes": lambda: _axes(pv, n),
    }
    return from_pyvista(makers[shape](), f"built-in {shape!r}")


def _axes(pv: Any, n: int) -> Any:
    """Three unit arrows along x, y and z, coloured red, green and blue."""
    parts = []
    for direction in np.eye(3):
        arrow = pv.Arrow(direction=direction, shaft_resolution=n, tip_resolution=n, shaft_radius=0.03,
                         tip_radius=0.08, tip_length=0.2)
        arrow.point_data["colors"] = np.tile(direction, (arrow.n_points, 1))
        parts.append(arrow)
    return parts[0].merge(parts[1:])


def example(name: str) -> Mesh:
    """A mesh shipped inside pyvista's wheel (``pyvista.examples``), so no download is needed."""
    import pyvista.examples

    file = {"globe": "globe.vtk"}.get(name, f"{name}.ply")
    return read(Path(pyvista.examples.__file__).parent / file)


def read(path: str | Path) -> Mesh:
    """A mesh file pyvista reads (OBJ, PLY, STL, VTK/VTP, glTF...), triangulated."""
    import pyvista as pv

    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file {str(path)!r} does not exist")
    try:
        data = pv.read(path)
    except Exception as exc:   # pyvista and VTK raise many kinds for unreadable files
        raise MeshError(f"cannot read mesh file {str(path)!r}: {exc}") from exc
    if isinstance(data, pv.MultiBlock):      # glTF scenes and other multi-part files
        data = data.combine(merge_points=False)
    return from_pyvista(data, f"mesh file {str(path)!r}")


def from_pyvista(data: Any, what: str) -> Mesh:
    """Any pyvista dataset as a :class:`Mesh`: its surface, triangulated, with normals."""
    import pyvista as pv

    surface = data if isinstance(data, pv.PolyData) else data.extract_surface()
    surface = surface.triangulate()
    triangles = np.asarray(surface.regular_faces if surface.n_cells else np.zeros((0, 3)), np.int64)
    if len(triangles) == 0:
        raise MeshError(f"{what} has no triangles ({surface.n_points} points, {surface.n_cells} cells)")
    if "Normals" not in surface.point_data:
        surface = surface.compute_normals(cell_normals=False, split_vertices=True, feature_angle=FEATURE_ANGLE,
                                          consistent_normals=True, auto_orient_normals=False)
        triangles = np.asarray(surface.regular_faces, np.int64)
    positions = np.asarray(surface.points, np.float32)
    if not np.isfinite(positions).all():
        raise MeshError(f"{what} has non-finite vertex positions")
    texcoords = surface.active_texture_coordinates
    colors = surface.point_data.get("colors")
    return Mesh(positions=positions,
                normals=np.asarray(surface.point_data["Normals"], np.float32),
                texcoords=None if texcoords is None else np.asarray(texcoords, np.float32)[:, :2],
                colors=None if colors is None else np.asarray(colors, np.float32)[:, :3],
                triangles=triangles)
