"""Every Python example of the README runs as written, in order, from a folder outside the repository."""

import re
import textwrap
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
# A block inside a list item is indented with it: dedented, as Markdown reads it.
BLOCKS = [textwrap.dedent(block) for block in re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)]


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 6


def test_readme_examples_run_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for i, block in enumerate(BLOCKS):
        try:
            exec(compile(block, f"README.md python block {i + 1}", "exec"), namespace)
        except Exception as exc:
            pytest.fail(f"README python block {i + 1} fails: {type(exc).__name__}: {exc}\n{block}")
    assert (tmp_path / "out.png").is_file() and (tmp_path / "triangle.png").is_file()
    assert "PASS: every stage within its tolerance" in capsys.readouterr().out
