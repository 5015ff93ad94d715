"""The habits of the package, checked like any behaviour: lint and format (ruff), types (mypy),
the extension's stub against the compiled module (stubtest), and the documentation site, whose
strict build fails on a broken link, anchor or API reference (mkdocs)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ["python", "tests", "benches", "examples"]


def run(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=900, env=env)


def test_ruff_lint_is_clean():
    out = run("ruff", "check", *SOURCES)
    assert out.returncode == 0, out.stdout + out.stderr


def test_ruff_format_is_applied():
    out = run("ruff", "format", "--check", *SOURCES)
    assert out.returncode == 0, out.stdout + out.stderr


def test_mypy_finds_nothing():
    out = run("mypy")  # files and settings in pyproject.toml
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_extension_stub_matches_the_compiled_module():
    out = run("mypy.stubtest", "camcoord_rs._core")
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_documentation_site_builds_strictly(tmp_path):
    out = run("mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site"))
    assert out.returncode == 0, out.stdout + out.stderr
    assert (tmp_path / "site" / "reference" / "planning" / "index.html").exists()
