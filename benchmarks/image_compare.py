"""Comparing two 4K RGBA images (8-bit, as PNG frames are): pipeline.images.compare against the target of 0.5 s.

The second image differs from the first by one step on 1% of its pixels.
Both the whole comparison (conversion to float, ImageBufAlgo.compare,
verdict) and the diff picture are timed, best of five.
"""

import numpy as np
from timing import best_of

from pipeline.images.compare import Thresholds, compare_images, diff_image


def main() -> None:
    rng = np.random.default_rng(0)
    a = rng.integers(0, 255, (2160, 3840, 4), dtype=np.uint8)
    b = a.copy()
    flat = b.reshape(-1, 4)
    flat[rng.choice(len(flat), len(flat) // 100, replace=False), 0] += 1
    thresholds = Thresholds(fail=1.5 / 255, warn=0.5 / 255)
    t = best_of(lambda: compare_images(b, a, thresholds))
    result = compare_images(b, a, thresholds)
    d = best_of(lambda: diff_image(result))
    print(f"compare two 3840x2160 RGBA images: {t * 1e3:.0f} ms (target < 500 ms); diff image: {d * 1e3:.0f} ms; "
          f"{result.warning} pixels warn, verdict {result.status}")


if __name__ == "__main__":
    main()
