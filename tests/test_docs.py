"""Every code block of the README and the docs runs as written, and every example script runs.

Python blocks (```python) are executed, each on its own in a fresh namespace and an empty working
folder, as a reader pasting one into a file would. Command blocks (```console, ```bash, and the
README's indented set-up lines) are checked without running them, since several take minutes to
hours: every ``camcoord`` line must parse with the real argument parser, every file or folder a
command names must exist, and every extra ``pip install`` names must be declared. ``text``
blocks (formulas, trees) are not code; a block without a language is an error.
"""

from __future__ import annotations

import re
import runpy
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
COMMAND_LANGUAGES = {"console", "bash", "sh", "shell"}


def blocks(path: Path) -> list[tuple[str, str, int]]:
    """(language, code, line) of every code block: fenced ones with their language, indented
    ones (outside lists) as console commands."""
    out, lines = [], path.read_text().splitlines()
    i = 0
    while i < len(lines):
        fence = re.match(r"^(\s*)```(\S*)\s*$", lines[i])
        if fence:
            lang, start, body = fence.group(2), i + 1, []
            i += 1
            while i < len(lines) and not lines[i].strip().startswith("```"):
                body.append(lines[i][len(fence.group(1)) :])
                i += 1
            out.append((lang, "\n".join(body), start))
        elif lines[i].startswith("    ") and lines[i].strip() and (i == 0 or not lines[i - 1].strip()):
            start, body = i + 1, []
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                body.append(lines[i][4:])
                i += 1
            out.append(("console", "\n".join(body).strip("\n"), start))
            continue
        i += 1
    return out


ALL = [(page, lang, code, line) for page in PAGES for lang, code, line in blocks(page)]


def _id(item) -> str:
    page, lang, _, line = item
    return f"{page.name}:{line}:{lang}"


@pytest.mark.parametrize("item", [b for b in ALL if b[1] == "python"], ids=_id)
def test_python_block_runs_as_written(item, tmp_path, monkeypatch):
    page, _, code, line = item
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"{page.name}:{line}", "exec"), {"__name__": "__docs__"})


def _extras() -> set[str]:
    return set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"])


def _check_command(words: list[str]) -> None:
    from camcoord_rs.cli import build_parser

    if words[0] == "camcoord":
        args = build_parser().parse_args(words[1:])  # exits on an unknown option
        scenario = getattr(args, "scenario", None)
        if scenario and "/" in scenario:  # a file of the project's (a bare name is the reader's own)
            assert (ROOT / scenario).exists(), f"--scenario {scenario} does not exist"
    elif words[0] == "pip":
        for word in words[2:]:
            extras = re.match(r"^\.?\[([\w,]+)\]$", word.strip("\"'")) or re.match(r'^"?\.\[([\w,]+)\]"?$', word)
            if extras:
                missing = set(extras.group(1).split(",")) - _extras()
                assert not missing, f"pip install names undeclared extras {missing}"
    elif words[0] in ("python", "pytest", "mkdocs", "cargo", "maturin", ".ci/run"):
        for word in words[1:]:
            if "/" in word and not word.startswith("-"):
                path = word.split("::")[0]
                assert (ROOT / path).exists() or path.startswith(("results", "runs", "study-", "capacity")), (
                    f"{word} does not exist"
                )
        if words[0] == "mkdocs":
            assert (ROOT / "mkdocs.yml").exists()
    elif words[0] == "dask":  # Dask's own command line, installed by the sweep extra
        assert words[1] in ("scheduler", "worker"), f"dask {words[1]}: not a command the docs explain"
    else:
        raise AssertionError(f"unexpected command {words[0]!r}: add it to tests/test_docs.py or fence it as text")


def _read_by_the_project(variable: str) -> bool:
    sources = [*(ROOT / "tests").glob("*.py"), *(ROOT / "rust" / "src").rglob("*.rs")]
    return any(f'"{variable}"' in path.read_text() for path in sources)


@pytest.mark.parametrize("item", [b for b in ALL if b[1] in COMMAND_LANGUAGES], ids=_id)
def test_command_block_is_well_formed(item):
    _, _, code, _ = item
    for raw in code.splitlines():
        line = raw.split(" #", 1)[0].strip()
        if not line:
            continue
        for command in re.split(r"\s*&&\s*", line):
            words = shlex.split(command)
            if words[:1] == ["cd"]:
                continue
            while words and re.match(r"^[A-Z][A-Z0-9_]*=", words[0]):  # an environment variable
                name = words.pop(0).split("=")[0]
                assert _read_by_the_project(name), f"{name} is read nowhere in tests/ or rust/src/"
            if words[:2] == ["python", "-m"]:
                words = words[2:]
            _check_command(words)


def test_every_block_has_a_known_language():
    unknown = [_id(b) for b in ALL if b[1] not in COMMAND_LANGUAGES | {"python", "text", "toml"}]
    assert not unknown, f"code blocks without a known language: {unknown}"


def test_the_readme_starts_with_the_two_set_up_commands_ci_runs():
    lines = (ROOT / "README.md").read_text().splitlines()
    first, second = lines[0].strip(), lines[1].strip()
    assert first.startswith("pip install . && camcoord experiment")
    assert second.startswith('pip install ".[test]"')
    ci = (ROOT / ".ci" / "run").read_text()
    assert second in ci, ".ci/run must run the README's test command as written"


@pytest.mark.parametrize("script", ["plan_your_rig.py", "closed_loop.py"])
def test_example_runs(script, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(ROOT / "examples" / script), run_name="__main__")


def test_the_paper_experiment_example_runs_shortened(tmp_path):
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "paper_experiment.py"), str(tmp_path / "out"), "30"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    assert "improved mode" in out.stdout and (tmp_path / "out" / "summary.md").exists()
