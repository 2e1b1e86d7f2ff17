"""The README's examples run as written (executable documentation)."""

import pathlib
import re

import matplotlib

matplotlib.use("Agg")

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_readme_examples_run(capsys):
    text = README.read_text()
    start = text.index("## Ten lines")
    section = text[start:text.index("\n## ", start + 1)]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) >= 2
    namespace: dict = {}
    for code in blocks:  # in order, in one namespace: the later blocks use the first's tissue
        exec(compile(code, "README.md", "exec"), namespace)
    out = capsys.readouterr().out.split()
    assert int(out[0]) > 0  # T1s happened
    assert len(namespace["table"]) == namespace["t"].n_cells
    assert namespace["back"].n_cells == namespace["t"].n_cells
    assert namespace["ax"].collections  # the cells were drawn
