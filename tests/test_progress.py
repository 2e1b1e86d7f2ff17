"""Progress of long runs across processes (activevertex._progress, activevertex reproduce)."""

import concurrent.futures as cf

import pytest
from activevertex import _progress, _tasks, cli, figures


def _inner(k):
    with _progress.bar(4, f"inner {k}", unit="frame") as b:
        for _ in range(4):
            b.update()
    return k


def _square(x):
    return x * x


@pytest.fixture
def reporting(tmp_path, monkeypatch):
    d = tmp_path / "progress"
    d.mkdir()
    monkeypatch.setenv(_progress.DIR_ENV, str(d))
    monkeypatch.setenv(_progress.LABEL_ENV, "figX")
    return d


def test_bars_of_worker_processes_report_and_the_watcher_prints_a_line_per_task(reporting):
    with cf.ProcessPoolExecutor(2) as pool:
        assert sorted(pool.map(_inner, range(3))) == [0, 1, 2]
    assert _tasks.map_tasks(_square, [{"x": 2}, {"x": 3}], 1, "squares") == [4, 9]
    w = _progress.Watcher(reporting, enable=False)
    lines = w.poll()
    assert sorted(line.split(" done")[0] for line in lines) == [
        "figX · inner 0: 4/4 frame", "figX · inner 1: 4/4 frame", "figX · inner 2: 4/4 frame",
        "figX · squares: 2/2 run"]
    assert w.poll() == []  # each finished task once
    assert w.bar.n == w.bar.total == 4


def test_the_overall_bar_moves_with_a_running_task(reporting):
    w = _progress.Watcher(reporting, enable=False)
    b = _progress.bar(10, "long", unit="frame")
    w.poll()
    n0 = w.bar.n
    b._rep.last = 0.0  # past the once-a-second throttle
    b.update(5)
    w.poll()
    assert w.bar.n == pytest.approx(n0 + 0.5) and "figX 0/1" in w.bar.postfix
    b.close()
    assert w.poll() == ["figX · long: 5/10 frame done in 0 s"] and w.bar.n == 1


def test_disabled_bars_do_not_report(reporting):
    with _progress.bar(3, "quiet", enable=False) as b:
        b.update(3)
    assert not any(reporting.iterdir())


def test_reproduce_shows_a_line_per_finished_task(tmp_path, monkeypatch, capsys):
    def fake(name, out, quick=True, *, seed=0, workers=None):
        _tasks.map_tasks(_square, [{"x": 1}, {"x": 2}], 1, f"{name} protocol")
        res = {"findings": {"claim": figures.finding(True, f"{name} claim", "1a")}}
        figures.write_json(tmp_path / f"{name}.json", res)
        return res

    monkeypatch.setattr(figures, "run", fake)
    assert cli.main(["reproduce", "fig1", "fig4", "--quick", "--out", str(tmp_path), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "fig1 · fig1 protocol: 2/2 run done" in err and "fig4 · fig4 protocol: 2/2 run done" in err
    assert _progress.DIR_ENV not in __import__("os").environ  # the serial members restored it
