"""tools/mutate's source mode for modules of Numba kernels: mutmut's mutants made in the file itself."""

import ast
import importlib.machinery
import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("mutmut")

TOOL = Path(__file__).resolve().parents[1] / "tools" / "mutate"
KERNELS = '''import numba


@numba.njit(cache=True, nogil=True)
def _span(a, b):  # pragma: no cover - compiled
    if a < b:
        return a + 1
    return b  # pragma: no mutate


def plain(x):
    return x * 2


class Span:
    width: int = 1 + 2

    def grown(self, k):
        return self.width + k
'''


def _tool():
    loader = importlib.machinery.SourceFileLoader("mutate_tool", str(TOOL))
    module = importlib.util.module_from_spec(importlib.util.spec_from_loader("mutate_tool", loader))
    loader.exec_module(module)
    return module


def test_kernels_are_mutated_in_the_source_one_change_each(tmp_path):
    (tmp_path / "pyproject.toml").write_text('[tool.mutmut]\nsource_paths = ["pkg"]\n')
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "kernels.py").write_text(KERNELS)
    mutants = _tool().compiled_mutants(tmp_path, "pkg/kernels.py")
    assert {n.rsplit("__mutmut_", 1)[0] for n in mutants} == {"pkg.kernels.x__span", "pkg.kernels.x_plain",
                                                              "pkg.kernels.xǁSpanǁgrown"}   # a class's field: none
    changed = {}
    for name, make in mutants.items():
        source, diff = make()
        ast.parse(source)                                              # each a whole module that parses
        lines = [k for k, (a, b) in enumerate(zip(KERNELS.splitlines(), source.splitlines())) if a != b]
        assert len(lines) == 1 and len(source.splitlines()) == len(KERNELS.splitlines()), name
        changed[name] = KERNELS.splitlines()[lines[0]]
        body = diff.splitlines()[3:]                                  # after the ---, +++ and @@ lines
        assert [line[0] for line in body if line[0] in "-+"] == ["-", "+"], diff
    assert "    if a < b:" in changed.values() and "        return a + 1" in changed.values()
    assert not any("numba" in line or "return b" in line for line in changed.values())   # decorator, pragma kept


def test_a_change_clears_the_caches_of_the_module_and_its_importers(tmp_path):
    package = tmp_path / "pkg"
    (package / "__pycache__").mkdir(parents=True)
    (package / "a.py").write_text("X = 1\n")
    (package / "b.py").write_text("from pkg.a import X\n")
    (package / "c.py").write_text("Y = 2\n")
    for stem in "abc":
        (package / "__pycache__" / f"{stem}._f-3.py311.nbi").touch()
        (package / "__pycache__" / f"{stem}._f-3.py311.1.nbc").touch()
    stale = _tool().numba_caches(tmp_path, "pkg/a.py")
    assert sorted(p.name.split(".")[0] for p in stale) == ["a", "a", "b", "b"]


def test_a_mutants_tests_cache_shader_kernels_in_its_copy_of_the_tree(tmp_path, monkeypatch):
    """A mutant of the shader compiler changes every kernel's key: its kernels go to the copy, not the user's cache."""
    monkeypatch.setenv("PIPELINE_KERNEL_CACHE", str(tmp_path.parent / "users-cache"))
    (tmp_path / "test_where.py").write_text(
        "import os\nfrom pathlib import Path\n\n\ndef test_where():\n"
        "    assert Path(os.environ['PIPELINE_KERNEL_CACHE']).is_relative_to(Path.cwd())\n")
    code, _ = _tool().pytest_run(tmp_path, ["test_where.py"], 120)
    assert code == 0


def test_an_area_with_bounds_checks_runs_its_tests_with_numbas(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_BOUNDSCHECK", raising=False)
    (tmp_path / "test_checks.py").write_text("import os\n\n\ndef test_checks():\n"
                                              "    assert os.environ.get('NUMBA_BOUNDSCHECK') == '1'\n")
    assert _tool().pytest_run(tmp_path, ["test_checks.py"], 120, boundscheck=True)[0] == 0
    assert _tool().pytest_run(tmp_path, ["test_checks.py"], 120)[0] == 1
