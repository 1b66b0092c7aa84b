"""The built wheel carries everything a user needs: installed outside the repository, it renders the default scene."""

import os
import subprocess
import sys

import numpy as np

from pipeline.image_io import read_image
from pipeline.scene import load_scene

from test_cli import ROOT


def test_wheel_installed_outside_the_repository_renders_the_default_scene(tmp_path):
    wheels, site, work = tmp_path / "wheels", tmp_path / "site", tmp_path / "work"
    work.mkdir()
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels),
                    str(ROOT)], check=True, cwd=tmp_path, capture_output=True)
    wheel, = wheels.glob("pipeline-*.whl")
    # Only the wheel itself is installed; its dependencies are the ones this environment already has.
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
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
