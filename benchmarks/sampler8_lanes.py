"""The native 8-bit texture lookup alone (pipeline.glsl.compiled.sampler8) on the textured 1080p quad's lanes.

The lanes of benchmarks/texture_quad.py's frame, in 2x2 quads: a 512x512
RGBA8 texture with generated mipmaps, linear_mipmap_linear, repeated 6 times
up the screen (lod about 0.6, so every quad blends two levels). Times the
lookup (ns a lane, best of several runs on one thread) beside the executor's
NumPy sampler on the same lanes, and checks the two give the same bits.
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from timing import best_of

from pipeline import Texture
from pipeline.glsl.compiled import sampler8


def quad_lanes(width: int = 1920, height: int = 1080) -> np.ndarray:
    """(width * height, 2) float32 texture coordinates at the pixel centres, quad by quad (TL, TR, BL, BR)."""
    x = (np.arange(width, dtype=np.float32) + np.float32(0.5)) / np.float32(width)
    y = (np.arange(height, dtype=np.float32) + np.float32(0.5)) / np.float32(height)
    s = x * np.float32(6.0 * width / height)
    t = y * np.float32(6.0)
    grid = np.stack(np.broadcast_arrays(s[None, :], t[:, None]), -1)               # (h, w, 2)
    quads = grid.reshape(height // 2, 2, width // 2, 2, 2).transpose(0, 2, 1, 3, 4)  # (qy, qx, dy, dx, 2)
    return np.ascontiguousarray(quads.reshape(-1, 2), np.float32)


def main() -> None:
    rng = np.random.default_rng(0)
    texture = Texture(rng.integers(0, 256, (512, 512, 4), dtype=np.uint8), min_filter="linear_mipmap_linear",
                      mipmaps="generate")
    coords = quad_lanes()
    ours = sampler8.sample(texture, coords)
    reference = sampler8.numpy_sample(texture, coords)
    assert ours is not None and np.array_equal(ours.view(np.uint32), reference.view(np.uint32))
    native = best_of(lambda: sampler8.sample(texture, coords), repeat=7)
    numpy = best_of(lambda: sampler8.numpy_sample(texture, coords), repeat=2)
    lanes = len(coords)
    print(f"trilinear RGBA8 lookup, {lanes} lanes (1080p quad): the same bits as the executor's sampler")
    print(f"  native {native * 1e3:7.1f} ms ({native / lanes * 1e9:5.1f} ns a lane)   "
          f"NumPy sampler {numpy * 1e3:7.1f} ms ({numpy / lanes * 1e9:5.1f} ns a lane)")


if __name__ == "__main__":
    main()
