"""Meshes for scenes: built-in shapes and files in the formats pyvista reads, as indexed triangles with normals."""

import numpy as np
import pytest
import pyvista as pv

from pipeline.scene import load_scene, render
from pipeline.scene.meshes import builtin
from pipeline.scene.schema import BUILTIN_MESHES


@pytest.mark.parametrize("shape", BUILTIN_MESHES)
def test_builtin_meshes_are_counter_clockwise_from_outside_with_unit_normals(shape):
    mesh = builtin(shape, 16)
    p, t = mesh.positions.astype(np.float64), mesh.triangles
    face = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    # Back-face culling relies on this: each face's winding agrees with its vertices' normals.
    assert (np.einsum("ij,ij->i", face, mesh.normals[t].sum(axis=1)) > 0).all()
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-5)
    assert t.min() >= 0 and t.max() < len(p)


@pytest.mark.parametrize("suffix", [".ply", ".stl", ".vtp", ".vtk", ".obj"])
def test_a_mesh_file_renders_like_the_same_built_in_mesh(suffix, tmp_path):
    pv.Sphere(radius=0.5, theta_resolution=12, phi_resolution=12).save(tmp_path / f"ball{suffix}")
    scene = """
[output]
width = 64
height = 48
[camera]
eye = [0, 0, 3]
target = [0, 0, 0]
[[objects]]
mesh = "MESH"
state = { cull = "none" }
"""
    (tmp_path / "scene.toml").write_text(scene.replace("MESH", f"ball{suffix}"))
    loaded = load_scene(tmp_path / "scene.toml")
    assert len(loaded.objects[0].mesh.triangles) > 100
    ours, gl = render(loaded), render(loaded, backend="gl")
    covered = ours.framebuffer.depth < 1
    assert 0.05 < covered.mean() < 0.9
    assert np.array_equal(covered, gl.framebuffer.depth < 1)
    built_in = render(load_scene(text=scene.replace('"MESH"', '{ shape = "sphere", resolution = 12 }')))
    assert np.array_equal(covered, built_in.framebuffer.depth < 1)
