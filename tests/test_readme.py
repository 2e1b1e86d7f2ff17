"""The README's example runs as written (executable documentation)."""

import pathlib

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_readme_example_runs(capsys):
    text = README.read_text()
    block = text[text.index("## Ten lines"):]
    code = block[block.index("```python") + len("```python"): block.index("```", block.index("```python") + 9)]
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out.split()
    assert int(out[0]) > 0  # T1s happened
