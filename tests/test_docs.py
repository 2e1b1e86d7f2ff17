"""The documentation: every Python block of its pages runs, and the site builds with warnings
as errors (executable documentation; the gallery examples run during the build)."""

import os
import pathlib
import re
import subprocess
import sys

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if not p.relative_to(DOCS).parts[0].startswith(("_", "generated", "gallery")))
FENCE = re.compile(r"^```python\n(.*?)^```", flags=re.S | re.M)


def python_blocks(path: pathlib.Path) -> list[str]:
    """The ```python blocks of a Markdown page (shell commands are fenced as bash or text)."""
    return FENCE.findall(path.read_text())


def test_pages_have_examples():
    with_code = [p.name for p in PAGES if python_blocks(p)]
    assert len(with_code) >= 8, with_code


@pytest.mark.parametrize("page", [p for p in PAGES if python_blocks(p)], ids=lambda p: str(p.relative_to(DOCS)))
def test_page_examples_run(page, tmp_path, monkeypatch):
    """A page's blocks run in order, in one namespace, in an empty working directory."""
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__docs__"}
    for k, code in enumerate(python_blocks(page)):
        exec(compile(code, f"{page.name}[{k}]", "exec"), namespace)
    plt.close("all")


def test_docs_build_without_warnings(tmp_path):
    """``sphinx-build -W --keep-going``: any warning (a broken reference, a malformed docstring,
    a gallery example that fails) fails the test."""
    pytest.importorskip("sphinx")
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="default")
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(DOCS), str(tmp_path / "html")]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-6000:]
    assert (tmp_path / "html" / "index.html").exists()
    assert (tmp_path / "html" / "gallery" / "plot_tissues.html").exists()
