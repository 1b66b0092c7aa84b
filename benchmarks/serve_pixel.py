"""``pipeline serve`` on a 1080p frame of a 100k-triangle sphere: the page's first requests (target: open
within 2 s) and a click on a pixel (``/api/pixel``, target: within 300 ms), through the app itself.

The scene is written to a temporary folder and rendered once with trace=True; each request is timed
through Starlette's test client, so the numbers are the app's (JSON included) without a network.
"""

import tempfile
import time
from pathlib import Path

from starlette.testclient import TestClient

import pipeline as pl
from pipeline.serve.app import create_app

SCENE = """
[output]
width = 1920
height = 1080
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
[[objects]]
name = "sphere"
mesh = { shape = "sphere", resolution = 224 }
"""


def timed(client: TestClient, path: str, **params) -> float:
    t0 = time.perf_counter()
    answer = client.get(path, params={"token": "t", **params})
    seconds = time.perf_counter() - t0
    assert answer.status_code == 200, answer.text
    return seconds


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        scene = Path(folder) / "sphere.toml"
        scene.write_text(SCENE)
        t0 = time.perf_counter()
        frame = pl.render(scene, trace=True)
        traced = time.perf_counter() - t0
    client = TestClient(create_app(frame, "t"))
    trace = frame.objects[0].trace
    stage = "fragment shader"
    opening = {"/": {}, "/api/scene": {}, "/api/objects/0/framebuffer": {"stage": stage},
               "/api/objects/0/framebuffer.png": {"stage": stage}, f"/api/objects/0/stages/{stage}": {},
               "/api/objects/0/spaces": {}, "/api/camera": {}}
    seconds = {path: timed(client, path, **params) for path, params in opening.items()}
    print(f"{len(trace.primitives.primitive_id)} triangles at 1920x1080 (traced in {traced:.1f} s)")
    print(f"opening the page: {sum(seconds.values()) * 1e3:.0f} ms in all (target < 2000 ms): " +
          ", ".join(f"{path} {s * 1e3:.0f} ms" for path, s in seconds.items()))
    for x, y in ((960, 540), (5, 5)):
        print(f"click on pixel ({x}, {y}): {timed(client, '/api/pixel', x=x, y=y) * 1e3:.0f} ms (target < 300 ms)")


if __name__ == "__main__":
    main()
