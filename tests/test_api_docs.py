"""The API reference (``make docs``) builds from the docstrings with no warning."""

import shutil
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs" / "api"


def test_api_reference_builds_without_warnings(tmp_path):
    source = tmp_path / "api"
    shutil.copytree(DOCS, source, ignore=shutil.ignore_patterns("_build", "generated"))
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-q", "-W", "--keep-going", "-b", "html", str(source),
                           str(tmp_path / "html")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    page = (tmp_path / "html" / "generated" / "pipeline.scene.scene.html").read_text()
    assert "load_scene" in page and "SceneError" in page
