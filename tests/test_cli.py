"""The command line: scene files, the reproduction driver and its report."""

import json

import numpy as np
import pytest
from activevertex import cli, figures
from activevertex.report import write_report
from activevertex.scene import SceneError, load_scene, run_scene

SCENE = """
[tissue]
builder = "voronoi"
n_cells = 40
seed = 2

[model]
boundary_tension = 0.2

[motility]
type = "Hotspots"
centers = [[0.0, 0.0]]
amplitudes = [0.02]
sigmas = [2.0]
background = 0.002

[forcing]
f0 = 0.02
wavelength = 4.0
tau_on = 1.0
tau_off = 1.0

[simulation]
duration = 2.0
seed = 3

[recording]
every = 0.5
checkpoint_every = 1.0

[output]
vtk = true
"""


def write(tmp_path, text, name="scene.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert "activevertex 0.1" in capsys.readouterr().out


def test_scene_runs_and_resumes_to_the_same_state(tmp_path):
    p = write(tmp_path, SCENE)
    a = run_scene(p, tmp_path / "a", progress=False)
    files = {f.name for f in (tmp_path / "a").iterdir()}
    assert {"result.json", "checkpoint.h5", "trajectory.h5", "final.vtu"} <= files
    assert a["time"] == pytest.approx(2.0) and a["counters"]["t1"] > 0
    # a second run finds the finished checkpoint and returns the same state
    b = run_scene(p, tmp_path / "a", progress=False)
    assert b["counters"] == a["counters"] and b["energy"] == a["energy"]
    # an uninterrupted run elsewhere agrees bitwise with the checkpointed one
    c = run_scene(p, tmp_path / "c", progress=False)
    assert c["energy"] == a["energy"]
    from activevertex.io import read_trajectory

    tr = read_trajectory(tmp_path / "a" / "trajectory.h5")
    assert len(tr.frames) == 5 and np.allclose(tr.times, [0, 0.5, 1.0, 1.5, 2.0])


def test_protocol_scene(tmp_path):
    p = write(tmp_path, """
[protocol]
name = "pulsed_forcing"
[protocol.params]
motility = [0.0]
n_cells = 64
aspect = 0.25
modes = [1, 2]
long_mode = 1
short_mode = 2
cycles = 1
recovery_time = 0.0
age_time = 1.0
""")
    r = run_scene(p, tmp_path / "out", progress=False)
    assert r["protocol"] == "pulsed_forcing" and len(r["result"]["amplitude"]) == 1
    assert (tmp_path / "out" / "result.png").exists()


@pytest.mark.parametrize("text, match", [
    ("[tissue]\nn_cells = 10\n[simulaton]\nduration = 1.0\n", r"unknown table \[simulaton\]"),
    ("[tissue]\nn_cels = 10\n[simulation]\nduration = 1.0\n", r"unknown key tissue.n_cels"),
    ("[tissue]\nn_cells = 'ten'\n[simulation]\nduration = 1.0\n", r"tissue.n_cells must be a int"),
    ("[tissue]\nn_cells = 10\n", r"simulation.duration is required"),
    ("[simulation]\nduration = 1.0\n", r"needs a \[tissue\] table"),
    ("[tissue]\nn_cells = 10\n[simulation]\nduration = 1.0\nmotility = 0.1\n[motility]\nm = 0.1\n", "not both"),
    ("[protocol]\nname = 'nope'\n", "protocol.name must be one of"),
    ("[protocol]\nname = 'bulging'\n[tissue]\nn_cells = 3\n", "only \\[protocol\\] and \\[output\\]"),
    ("this is not toml", "not valid TOML"),
])
def test_bad_scene_files_name_the_problem(tmp_path, text, match):
    p = write(tmp_path, text)
    with pytest.raises(SceneError, match=match) as e:
        load_scene(p)
    assert str(p) in str(e.value)


@pytest.mark.parametrize("text, match", [
    ("[tissue]\nbuilder = 'square'\nn_cells = 10\n[simulation]\nduration = 1.0\n", "tissue.builder"),
    ("[tissue]\nbuilder = 'hexagonal'\nnx = 4\n[simulation]\nduration = 1.0\n", "tissue.nx and tissue.ny"),
    ("[tissue]\nn_cells = 20\n[simulation]\nduration = 1.0\ndt = -1.0\n", r"\[simulation\]: .*dt"),
    ("[tissue]\nn_cells = 20\n[simulation]\nduration = 1.0001\n", "whole number of steps"),
    ("[tissue]\nn_cells = 20\n[forcing]\nf0 = 1.0\n[simulation]\nduration = 1.0\n", "exactly one of k0"),
    ("[tissue]\nn_cells = 20\n[motility]\ntype = 'Uniform'\nm = -1.0\n[simulation]\nduration = 1.0\n",
     r"\[motility\]"),
])
def test_bad_scene_values_name_the_table(tmp_path, text, match):
    with pytest.raises(SceneError, match=match):
        run_scene(write(tmp_path, text), tmp_path / "out", progress=False)


def test_cli_run_reports_scene_errors(tmp_path, capsys):
    p = write(tmp_path, "[tissue]\nn_cels = 3\n")
    assert cli.main(["run", str(p), "--quiet"]) == 2
    assert "unknown key tissue.n_cels" in capsys.readouterr().err


def test_reproduce_runs_figures_writes_report_and_skips_finished(tmp_path, monkeypatch):
    calls = []

    def fake(name, out, quick=True, *, seed=0, workers=None):
        calls.append(name)
        res = {"findings": {"claim": figures.finding(name != "fig2", f"{name} claim", "1a", value=[1.0, 2.0])}}
        figures.write_json(tmp_path / f"{name}.json", res)
        return res

    monkeypatch.setattr(figures, "run", fake)
    out = tmp_path
    assert cli.main(["reproduce", "fig1", "fig2", "fig3", "--quick", "--out", str(out), "--workers", "1",
                     "--quiet"]) == 0
    assert calls == ["fig1", "fig2", "fig3"]  # fig3 after fig2
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"fig1", "fig2", "fig3", "meta"} and summary["meta"]["quick"] is True
    report = (out / "report.md").read_text()
    assert "**2 of 3 findings reproduced**" in report and "| `claim` | fig2 claim (1a) | no |" in report
    assert cli.main(["reproduce", "fig1", "fig2", "fig3", "--quick", "--out", str(out), "--workers", "1",
                     "--quiet"]) == 0
    assert calls == ["fig1", "fig2", "fig3"]  # nothing ran again
    assert cli.main(["reproduce", "fig1", "--quick", "--out", str(out), "--workers", "1", "--quiet",
                     "--rerun"]) == 0
    assert calls[-1] == "fig1"
    # Other code (here: another digest of the package) never reuses a recorded figure.
    monkeypatch.setattr(cli, "code_digest", lambda: "0123456789abcdef")
    assert cli.main(["reproduce", "fig2", "--quick", "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert calls[-1] == "fig2" and len(calls) == 5


def test_code_digest_follows_the_package_sources(tmp_path, monkeypatch):
    d = cli.code_digest()
    assert d == cli.code_digest() and len(d) == 16
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "cli.py").write_text("x = 1\n")
    monkeypatch.setattr(cli, "__file__", str(pkg / "cli.py"))
    a = cli.code_digest()
    (pkg / "cli.py").write_text("x = 2\n")
    assert cli.code_digest() != a


def test_reproduce_reports_a_failed_figure_and_keeps_the_others(tmp_path, monkeypatch):
    def fake(name, out, quick=True, *, seed=0, workers=None):
        if name == "fig2":
            raise RuntimeError("boom")
        return {"findings": {}}

    monkeypatch.setattr(figures, "run", fake)
    assert cli.main(["reproduce", "fig1", "fig2", "--quick", "--out", str(tmp_path), "--workers", "1",
                     "--quiet"]) == 1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert "fig1" in summary and "fig2" not in summary and "boom" in summary["meta"]["failed"]["fig2"]


def test_unknown_figure_is_an_error():
    with pytest.raises(SystemExit, match="unknown figure"):
        cli.main(["reproduce", "fig9"])


def test_report_formats_numbers(tmp_path):
    res = {"fig1": {"findings": {"a": figures.finding(True, "A", "1b", x=0.123456, y=[1, None], z=float("nan"))}}}
    text = write_report(tmp_path, res, {"quick": False, "wall_seconds": 12.0})
    assert "x = 0.123; y = [1, –]; z = –" in text and "**1 of 1 findings reproduced**" in text


def test_trend_rule_of_fig1_treats_unreached_times_as_longest():
    from activevertex.figures.fig1 import _decreasing

    assert _decreasing([None, 303.0, 154.0, 26.0], unreached_is_longest=True)
    assert not _decreasing([None, 303.0, 154.0, 26.0])
    assert not _decreasing([674.0, 537.0, 600.0], unreached_is_longest=True)
    assert not _decreasing([3.0, None], unreached_is_longest=True)
