"""Packaging metadata agrees with itself: one version everywhere, the licence file matches."""

import pathlib
import re
import sys

import activevertex as av

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_one_version_and_licence():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]
    cff = (ROOT / "CITATION.cff").read_text()
    cff_version = re.search(r'^version:\s*"?([^"\n]+)"?$', cff, re.M)
    assert cff_version is not None
    assert project["version"] == cargo["version"] == cff_version.group(1) == av.__version__
    assert project["license"] == {"text": "MIT"} and cargo["license"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert "## [Unreleased]" in (ROOT / "CHANGELOG.md").read_text()
    for key in ("authors", "keywords", "classifiers", "urls"):
        assert project[key], key
    assert "interop" in project["optional-dependencies"]
