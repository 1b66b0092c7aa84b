"""Generated triangle soups and meshes for the coverage diff against llvmpipe.

Every generator takes a NumPy generator and returns (clip positions (N, 4)
float32, draw mode). Together they cover slivers, shared edges and fans,
vertices on pixel centres and on exact half-pixels, huge triangles,
triangles crossing the near and side planes or behind the eye, zero-area
and back-facing triangles, strips and fans.
"""

from __future__ import annotations

import numpy as np

W, H = 48, 36


def _clip(xy: np.ndarray, z: np.ndarray | None = None, w: np.ndarray | None = None) -> np.ndarray:
    n = len(xy)
    z = np.zeros((n, 1)) if z is None else z
    w = np.ones((n, 1)) if w is None else w
    return np.concatenate([xy * w, z * w, w], axis=1).astype(np.float32)


def _to_ndc(px: np.ndarray) -> np.ndarray:
    return px / [W / 2, H / 2] - 1


def soup(rng):
    n = rng.integers(3, 15)
    return _clip(rng.uniform(-1.1, 1.1, (3 * n, 2)), rng.uniform(-0.9, 0.9, (3 * n, 1))), "triangles"


def pixel_centres(rng):
    n = rng.integers(3, 12)
    px = rng.integers(0, W, (3 * n, 2)) + 0.5
    return _clip(_to_ndc(px)), "triangles"


def half_pixels(rng):
    n = rng.integers(3, 12)
    px = rng.integers(0, 2 * W, (3 * n, 2)) / 2.0
    return _clip(_to_ndc(px)), "triangles"


def subpixel_grid(rng):
    n = rng.integers(3, 12)
    px = rng.integers(0, 256 * W, (3 * n, 2)) / 256.0
    return _clip(_to_ndc(px)), "triangles"


def slivers(rng):
    n = rng.integers(3, 12)
    a, b = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 2))
    c = a + (b - a) * rng.uniform(0, 1, (n, 1)) + rng.normal(0, 0.003, (n, 2))
    return _clip(np.stack([a, b, c], 1).reshape(-1, 2)), "triangles"


def grid(rng):
    k = rng.integers(3, 8)
    gx, gy = np.meshgrid(np.linspace(-1.1, 0.95, k), np.linspace(-0.9, 1.1, k))
    g = np.stack([gx, gy], -1) + rng.normal(0, 0.04, (k, k, 2))
    quads = []
    for i in range(k - 1):
        for j in range(k - 1):
            a, b, c, d = g[i, j], g[i, j + 1], g[i + 1, j + 1], g[i + 1, j]
            quads += [a, b, c, a, c, d] if rng.random() < 0.5 else [a, b, d, b, c, d]
    return _clip(np.array(quads)), "triangles"


def fan(rng):
    m = rng.integers(3, 14)
    # Evenly spread angles (jittered): no gap reaches pi, so the fan never folds over itself.
    ang = np.linspace(0, 2 * np.pi, m, endpoint=False) + rng.uniform(-0.4, 0.4, m) * np.pi / m
    centre = rng.uniform(-0.3, 0.3, 2)
    ring = centre + rng.uniform(0.3, 1.2) * np.stack([np.cos(ang), np.sin(ang)], 1)
    return _clip(np.vstack([centre, ring, ring[:1]])), "triangle_fan"


def strip(rng):
    k = rng.integers(3, 12)
    top = np.stack([np.linspace(-1, 1, k), np.full(k, 0.3)], 1) + rng.normal(0, 0.05, (k, 2))
    bottom = np.stack([np.linspace(-1, 1, k), np.full(k, -0.4)], 1) + rng.normal(0, 0.05, (k, 2))
    return _clip(np.stack([bottom, top], 1).reshape(-1, 2)), "triangle_strip"


def huge(rng):
    n = rng.integers(1, 5)
    return _clip(rng.uniform(-60, 60, (3 * n, 2)), rng.uniform(-0.5, 0.5, (3 * n, 1))), "triangles"


def near_plane(rng):
    n = rng.integers(3, 12)
    w = rng.uniform(0.2, 2.0, (3 * n, 1))
    return _clip(rng.uniform(-1, 1, (3 * n, 2)), rng.uniform(-2.5, 2.5, (3 * n, 1)), w), "triangles"


def behind_eye(rng):
    n = rng.integers(3, 12)
    pos = rng.normal(0, 1, (3 * n, 4))
    pos[:, 3] = rng.uniform(-1.0, 2.0, 3 * n)
    return pos.astype(np.float32), "triangles"


def degenerate(rng):
    n = rng.integers(3, 10)
    a, b = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 2))
    kinds = rng.integers(0, 3, n)
    c = np.where(kinds[:, None] == 0, a, np.where(kinds[:, None] == 1, (a + b) / 2, b + rng.normal(0, 0.3, (n, 2))))
    return _clip(np.stack([a, b, c], 1).reshape(-1, 2)), "triangles"


GENERATORS = [soup, pixel_centres, half_pixels, subpixel_grid, slivers, grid, fan, strip, huge, near_plane,
              behind_eye, degenerate]
