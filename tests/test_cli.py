"""The command line as a user runs it."""

import subprocess
import sys

from pipeline.cli import main


def test_info_names_llvmpipe(capsys):
    assert main(["info"]) == 0
    assert "llvmpipe" in capsys.readouterr().out


def test_render_says_it_is_not_there_yet_and_writes_nothing(tmp_path):
    out = tmp_path / "out.png"
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli", "render", "scenes/default.toml", "-o", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "scene files are not supported yet" in proc.stderr
    assert "pipeline.draw.draw()" in proc.stderr
    assert not out.exists()
