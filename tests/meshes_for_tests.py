"""Small meshes built in NumPy for tests that need texture coordinates."""

from __future__ import annotations

import numpy as np

from pipeline import camera, transforms


def textured_cube() -> tuple[dict[str, np.ndarray], np.ndarray, dict[str, np.ndarray]]:
    """A unit cube with each face mapped to the whole texture, turned to show three faces, and the
    uniforms better.vert and textured.frag take: (attributes, indices, uniforms)."""
    positions, normals, uvs, indices = [], [], [], []
    corners_uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.roll([1.0, 0.0, 0.0], axis + 1) * (sign if axis != 1 else 1.0)
            v = np.cross(n, u)
            base = len(positions)
            for du, dv in corners_uv * 2 - 1:
                positions.append(0.5 * (n + du * u + dv * v))
                normals.append(n)
            uvs.extend(corners_uv)
            indices.extend([base, base + 1, base + 2, base, base + 2, base + 3])
    model = transforms.rotate_y(35.0) @ transforms.rotate_x(25.0)
    view = camera.look_at([0.0, 0.8, 2.6], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    projection = camera.perspective(45.0, 96 / 72, 0.1, 10.0)
    uniforms = {"mM": model.astype(np.float32), "mV": view.astype(np.float32), "mP": projection.astype(np.float32),
                "mN": np.linalg.inv(model[:3, :3]).T.astype(np.float32),
                "light_direction": np.array([-1.0, -2.0, -1.5], np.float32),
                "light_color": np.array([0.8, 0.8, 0.8], np.float32),
                "point_position": np.array([1.5, 2.0, 2.5], np.float32),
                "point_color": np.array([1.0, 1.0, 1.0], np.float32),
                "ambient": np.array([0.2, 0.2, 0.2], np.float32)}
    attributes = {"vPosition": np.array(positions, np.float32), "vNormal": np.array(normals, np.float32),
                  "vTexCoord": np.array(uvs, np.float32)}
    return attributes, np.array(indices, np.uint32), uniforms
