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


def test_the_readme_debugger_example_is_what_the_session_prints(tmp_path, capsys):
    """The `pixel` transcript under 'Stepping through the pipeline' is the output of the command above it."""
    from pipeline.cli import main

    text = README.read_text()
    transcript = re.search(r"```text\n(\(pipeline\) pixel \d+ \d+\n.*?)```", text, flags=re.S).group(1)
    command = re.search(r"^pipeline (debug scenes/default\.toml --size \S+)", text, flags=re.M).group(1).split()
    script = tmp_path / "session.txt"
    script.write_text(transcript.splitlines()[0].removeprefix("(pipeline) ") + "\nquit\n")
    command[1] = str(README.parent / command[1])
    assert main([*command, "--script", str(script)]) == 0
    assert transcript in capsys.readouterr().out
