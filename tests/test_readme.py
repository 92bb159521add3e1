"""The README's commands are the ones CI runs, and its Python example runs."""

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _code_blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", text, flags=re.S)


def test_ci_runs_exactly_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert "pytest" in ci
    assert ci in README.splitlines()


def test_the_first_command_installs_and_runs_the_main_job():
    first = _code_blocks(README, "sh")[0].strip()
    assert first == "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/cpfkit run"


def test_the_figures_the_readme_shows_are_committed():
    shown = re.findall(r"!\[[^\]]*\]\((docs/[^)]+)\)", README)
    assert len(shown) == 6
    for rel in shown:
        assert (ROOT / rel).is_file(), rel
    report = (ROOT / "docs" / "run" / "report.md").read_text()
    for rel in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report):
        assert (ROOT / "docs" / "run" / rel).is_file(), rel


def test_the_from_python_example_runs(tmp_path, monkeypatch, build_cache, capsys):
    section = README.split("## From Python", 1)[1]
    (code,) = _code_blocks(section.split("\n## ", 1)[0], "python")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("CPFKIT_CACHE_DIR", str(build_cache))
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    printed = capsys.readouterr().out
    assert "<EigenReport n=3: coordinated" in printed and "settled at t = 32 s" in printed
    assert namespace["report"].coordinated and namespace["result"].settling_time() == 32.0
    assert list(namespace["table"].columns[:3]) == ["t", "x_1", "y_1"]
    assert all(r.passed for r in namespace["claims"])
    assert os.listdir(tmp_path) == []  # the example writes nothing


@pytest.mark.parametrize("name", ["triangle", "inline5", "violates17", "unreachable"])
def test_the_readme_lists_each_example(name):
    assert f"`{name}.toml`" in README and (ROOT / "examples" / f"{name}.toml").is_file()
