"""The README's examples run as written, and its reproduction table is the generated one
(executable documentation)."""

import importlib.util
import json
import pathlib
import re

import matplotlib

matplotlib.use("Agg")

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def test_readme_examples_run(capsys):
    text = README.read_text()
    start = text.index("## Ten lines")
    section = text[start:text.index("\n## ", start + 1)]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) >= 2
    # Every Python block of the README is in this section (shell commands are fenced as bash).
    assert len(re.findall(r"```python\n", text)) == len(blocks)
    namespace: dict = {}
    for code in blocks:  # in order, in one namespace: the later blocks use the first's tissue
        exec(compile(code, "README.md", "exec"), namespace)
    out = capsys.readouterr().out.split()
    assert int(out[0]) > 0  # T1s happened
    assert len(namespace["table"]) == namespace["t"].n_cells
    assert namespace["back"].n_cells == namespace["t"].n_cells
    assert namespace["ax"].collections  # the cells were drawn


def _readme_table():
    spec = importlib.util.spec_from_file_location("readme_table", ROOT / "benchmarks" / "readme_table.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_table_is_generated_from_the_record():
    """The table between the markers is ``benchmarks/readme_table.py``'s output for the
    committed record of a run (``benchmarks/results/reproduce_quick.json``), not typed."""
    mod = _readme_table()
    rec = json.loads((ROOT / "benchmarks" / "results" / "reproduce_quick.json").read_text())
    text = README.read_text()
    inside = text[text.index(mod.START) + len(mod.START):text.index(mod.END)].strip()
    assert inside == mod.table(rec).strip()
    n = sum(len(f) for f in rec["findings"].values())
    assert inside.count("\n| ") == n + 1  # the header and one row per finding of the study
    assert n == 23


def test_readme_is_short():
    assert len(README.read_text().splitlines()) <= 250
