"""The built wheel carries everything a user needs: installed outside the repository, it renders the default scene."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from test_cli import ROOT

from pipeline.images.files import read_image
from pipeline.scene import load_scene


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The package's wheel, built from this checkout and installed into a folder of its own: (site, work)."""
    tmp_path = tmp_path_factory.mktemp("wheel")
    source, wheels, site, work = tmp_path / "source", tmp_path / "wheels", tmp_path / "site", tmp_path / "work"
    work.mkdir()
    source.mkdir()
    # Built from a copy of what the wheel is made of, so that builds in parallel workers (and the
    # repository's own build/ and egg-info) never meet.
    for part in ("pyproject.toml", "README.md", "pipeline", "shaders", "scenes"):
        copy = shutil.copytree if (ROOT / part).is_dir() else shutil.copy2
        copy(ROOT / part, source / part, **({"ignore": shutil.ignore_patterns("__pycache__")}
                                            if (ROOT / part).is_dir() else {}))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels),
                    str(source)], check=True, cwd=tmp_path, capture_output=True)
    wheel, = wheels.glob("pipeline-*.whl")
    # Only the wheel itself is installed; its dependencies are the ones this environment already has.
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    return site, work


def test_wheel_installed_outside_the_repository_renders_the_default_scene(installed):
    site, work = installed
    env = {**os.environ, "PYTHONPATH": str(site)}
    where = subprocess.run([sys.executable, "-c", "import pipeline, pipeline.data as d; "
                            "print(pipeline.__file__); print(d.shader_path('better.vert'))"],
                           cwd=work, env=env, capture_output=True, text=True, check=True).stdout.split()
    assert all(p.startswith(str(site)) for p in where), where
    proc = subprocess.run([sys.executable, "-m", "pipeline", "render", "-o", "out.png"], cwd=work, env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    image = read_image(work / "out.png")
    scene = load_scene(ROOT / "scenes" / "default.toml")
    assert image.shape == (scene.size[1], scene.size[0], 4)
    assert len(np.unique(image.reshape(-1, 4), axis=0)) > 100       # a lit picture, not a blank one



SERVE_PAGE = """
import pipeline as pl
from starlette.testclient import TestClient
from pipeline.serve.app import create_app
client = TestClient(create_app(pl.render(size=(8, 6), trace=True), "t"))
for path in ("/", "/static/app.js", "/static/spaces.js", "/static/style.css"):
    answer = client.get(path, params={"token": "t"})
    assert answer.status_code == 200 and len(answer.text) > 500, (path, answer.status_code)
print(pl.serve.app.STATIC)
"""


def test_the_installed_wheel_serves_the_debuggers_page(installed):
    """The page's HTML, JavaScript and CSS are package data: `pipeline serve` works from the wheel alone."""
    site, work = installed
    proc = subprocess.run([sys.executable, "-c", SERVE_PAGE], cwd=work, env={**os.environ, "PYTHONPATH": str(site)},
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().startswith(str(site))

EXERCISES = '''
import numpy as np
import pipeline as pl
from pipeline import transforms as tf
from pipeline.math.quaternion import Quat, slerp

# 1. Transforms, and why their order matters.
T, R, S = tf.translate(2, 0, 0), tf.rotate_z(90), tf.scale(3)
p = tf.point(1, 0, 0)
assert np.allclose(tf.compose(T, R, S) @ p, [2, 3, 0, 1]) and np.allclose(tf.compose(S, R, T) @ p, [0, 9, 0, 1])

# 2. Orientations and their interpolation.
a, b = Quat.from_euler([0, 0, 0], "xyz"), Quat.from_euler([0, 90, 0], "xyz")
assert np.allclose(slerp(a, b, 0.5).to_matrix(), tf.rotate_y(45)[:3, :3])

# 3. A lit cube to a PNG, with the bundled shaders only.
scene = pl.load_scene(text="""
[camera]
eye = [2, 1.5, 3]
target = [0, 0, 0]
[[objects]]
mesh = "cube"
color = [0.9, 0.4, 0.2]
""")
frame = pl.render(scene, trace=True)
frame.save("cube.png")

# 4. The same cube on llvmpipe, diffed.
from pipeline.images.plugin import assert_images_match
assert_images_match(frame, pl.render(scene, backend="gl"), fail=1 / 255 + 1e-6)

# 5. One vertex through the stages, and its vertex shader traced.
trace = frame.objects[0].trace
g = trace.geometry
assert np.array_equal(g.pos_clip[0], trace.shaded.pos_clip[0])
call = frame.objects[0].call
vs = call.program.vertex
steps = list(vs.trace({k: v for k, v in trace.vertices.attributes.items()},
                      {k: v for k, v in call.uniforms.items() if k in vs.interface.uniforms}, invocation=0))
assert any("gl_Position" in str(s) for s in steps)

# 6. Coordinate axes as coloured lines.
program = pl.Program(pl.shader_path("better.vert"), pl.shader_path("vertex_color.frag"))
ends = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 1]], np.float32)
colours = np.repeat(np.eye(3, dtype=np.float32), 2, axis=0)
fb = pl.Framebuffer(64, 64)
fb.clear()
pl.draw(fb, program, {"vPosition": ends, "vColor": colours},
        {"mM": np.eye(4), "mV": scene.view_matrix(), "mP": scene.projection_matrix(), "mN": np.eye(3)},
        mode="lines", state=pl.RenderState(line_width=2))
fb.save("axes.png")
drawn = fb.color[..., :3].reshape(-1, 3)
assert all((drawn == 255 * np.eye(3, dtype=np.uint8)[i]).all(axis=1).any() for i in range(3))
print("six exercises done")
'''


def test_six_first_hour_exercises_with_the_installed_package(installed):
    site, work = installed
    proc = subprocess.run([sys.executable, "-c", EXERCISES], cwd=work, env={**os.environ, "PYTHONPATH": str(site)},
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("six exercises done")
    assert (work / "cube.png").is_file() and (work / "axes.png").is_file()


PLUGIN_TEST = '''
import numpy as np


def test_gradient(image_regression):
    image = np.zeros((8, 8, 4), np.uint8)
    image[..., 0] = np.arange(8)[None, :] * 32
    image[..., 3] = 255
    image_regression.check(image)
'''


def test_installed_wheel_registers_the_image_regression_plugin(installed):
    """The pytest11 entry point of the wheel (pipeline.images.plugin) gives a user's tests the fixture."""
    site, work = installed
    folder = work / "plugin"
    folder.mkdir()
    (folder / "test_gradient.py").write_text(PLUGIN_TEST)
    env = {**os.environ, "PYTHONPATH": str(site)}
    run = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:randomly", "test_gradient.py"]
    first = subprocess.run([*run, "--image-update"], cwd=folder, env=env, capture_output=True, text=True)
    assert first.returncode == 0, first.stdout + first.stderr
    assert (folder / "baseline" / "test_gradient" / "test_gradient.png").is_file()
    second = subprocess.run(run, cwd=folder, env=env, capture_output=True, text=True)
    assert second.returncode == 0 and "1 passed" in second.stdout, second.stdout + second.stderr
