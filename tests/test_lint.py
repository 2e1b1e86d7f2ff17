"""Lint as tests: ruff and mypy on the Python code (settings in pyproject.toml), rustfmt and clippy
on the Rust code (clippy's lints in Cargo.toml and clippy.toml)."""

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


def test_python_passes_mypy():
    pytest.importorskip("mypy")
    r = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-5000:] + r.stderr[-2000:]


@pytest.mark.skipif(shutil.which("cargo") is None, reason="no cargo")
def test_rust_is_formatted():
    r = subprocess.run(["cargo", "fmt", "--all", "--check"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, "run `cargo fmt --all`:\n" + r.stdout[-3000:] + r.stderr[-2000:]


def _has_clippy() -> bool:
    return shutil.which("cargo") is not None and subprocess.run(
        ["cargo", "clippy", "--version"], capture_output=True).returncode == 0


@pytest.mark.skipif(not _has_clippy(), reason="no cargo clippy")
def test_rust_passes_clippy():
    r = subprocess.run(["cargo", "clippy", "--workspace", "--all-targets", "--", "-D", "warnings"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-5000:]
