"""Lint as tests: ruff on the Python code (rules in pyproject.toml), rustfmt on the Rust code."""

import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_python_passes_ruff():
    pytest.importorskip("ruff")
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "python", "tests", "benchmarks", "examples"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.skipif(shutil.which("cargo") is None, reason="no cargo")
def test_rust_is_formatted():
    r = subprocess.run(["cargo", "fmt", "--all", "--check"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, "run `cargo fmt --all`:\n" + r.stdout[-3000:] + r.stderr[-2000:]
