"""Ensembles: determinism across executors, resuming, retries, failures, corrupt files, Dask."""

import json
import logging
import os
import pickle
import uuid
from pathlib import Path

import activevertex as av
import numpy as np
import pytest
from activevertex.ensemble import EnsembleError, EnsembleResult, Member, grid, run_ensemble

# ------------------------------------------------------------------------------------------
# member functions (module level, so that worker processes can import them)
# ------------------------------------------------------------------------------------------


def _touch(calls, name):
    Path(calls, f"{name}.{uuid.uuid4().hex}").touch()


def n_calls(calls, name=None):
    files = [p.name for p in Path(calls).iterdir()]
    return len(files) if name is None else sum(f.rsplit(".", 1)[0] == name for f in files)


def noisy_square(x, seed, calls):
    """A cheap member with NumPy output; records each call as a file in ``calls``."""
    _touch(calls, f"s{seed}x{x}")
    rng = np.random.default_rng(seed)
    return {"x2": np.float64(x) ** 2, "draws": rng.normal(size=3), "seed": seed, "nan": float("nan")}


def fails_on(seed, calls, bad):
    _touch(calls, f"s{seed}")
    if seed == bad:
        raise ValueError(f"seed {seed} is bad")
    return {"seed": seed}


def fails_once(seed, calls, marker):
    """Fails on the first call (no marker yet), succeeds afterwards."""
    _touch(calls, f"s{seed}")
    m = Path(marker)
    if not m.exists():
        m.touch()
        raise RuntimeError("transient failure")
    return {"seed": seed}


def crashes_worker(seed, bad):
    if seed == bad:
        os._exit(3)  # a worker dying (segfault, OOM kill), not an exception
    return {"seed": seed}


def tiny_rounding(seed, motility):
    """A protocol (frozen result with .to_dict()) as an ensemble member."""
    from activevertex.protocols import explant

    return explant.rounding(motilities=(motility,), n_cells=20, duration=10.0, interval=5.0, members=[seed])


def returns_list(seed):
    return [seed]


class _Result:
    def __init__(self, value):
        self.value = value

    def to_dict(self):
        return {"value": np.arange(self.value)}


def with_model(seed, model):
    return {"seed": seed, "beta": model.beta}


def has_to_dict(seed):
    return _Result(seed + 1)


def tiny_sim(seed, motility=0.01):
    """A real activevertex run: 16 honeycomb cells, 200 steps."""
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), motility=motility, seed=seed, threads=1)
    sim.run(0.5)
    return {"t1": sim.t1_count, "x_mean": float(sim.tissue.vertices[:, 0].mean()), "time": sim.time}


# ------------------------------------------------------------------------------------------
# members and keys
# ------------------------------------------------------------------------------------------


def test_grid_order_params_and_stable_keys(tmp_path):
    ms = grid(noisy_square, seeds=[3, 1], x=[1, 2, 3], calls=str(tmp_path))
    assert [(m.params["x"], m.params["seed"]) for m in ms] == [(1, 3), (1, 1), (2, 3), (2, 1), (3, 3), (3, 1)]
    assert all(m.params["calls"] == str(tmp_path) for m in ms)
    assert len({m.key for m in ms}) == 6
    again = grid(noisy_square, seeds=[3, 1], x=[1, 2, 3], calls=str(tmp_path))
    assert [m.key for m in again] == [m.key for m in ms]
    assert all(m.key.startswith("noisy_square-") for m in ms)
    # canonical: parameter order and NumPy scalars do not matter; int vs float does
    a = Member(noisy_square, {"x": 2, "seed": 0, "calls": "c"})
    assert a.key == Member(noisy_square, {"calls": "c", "seed": np.int64(0), "x": 2}).key
    assert a.key != Member(noisy_square, {"calls": "c", "seed": 0, "x": 2.0}).key
    assert len(grid(tiny_sim, seeds=2)) == 2 and grid(tiny_sim, None, seed=[5])[0].params == {"seed": 5}
    assert pickle.loads(pickle.dumps(a)) == a
    assert Member(noisy_square, {"x": 1}, key="my-run_1").key == "my-run_1"


def test_key_is_stable_across_sessions():
    # a fixed expectation: keys must not change between Python sessions or machines
    assert Member(tiny_sim, {"seed": 1, "motility": 0.01}).key == Member(tiny_sim, {"motility": 0.01, "seed": 1}).key
    import hashlib

    blob = json.dumps({"fn": "tiny_sim", "params": {"motility": 0.01, "seed": 1}}, sort_keys=True,
                      separators=(",", ":"))
    expected = "tiny_sim-" + hashlib.sha256(blob.encode()).hexdigest()[:16]
    assert Member(tiny_sim, {"seed": 1, "motility": 0.01}).key == expected


def test_member_and_grid_errors():
    with pytest.raises(TypeError, match="fn must be callable"):
        Member(42, {})
    with pytest.raises(TypeError, match="fn must be callable"):
        grid("tiny_sim", seeds=2)
    with pytest.raises(TypeError, match="motility.*not a JSON value.*key="):
        Member(tiny_sim, {"seed": 0, "motility": av.Model()})
    Member(tiny_sim, {"seed": 0, "model": av.Model()}, key="explicit")  # fine with a key
    with pytest.raises(ValueError, match="key must be"):
        Member(tiny_sim, {"seed": 0}, key="../escape")
    with pytest.raises(ValueError, match="params must have identifier names"):
        Member(tiny_sim, {"not a name": 1})
    with pytest.raises(ValueError, match="seeds must be >= 1"):
        grid(tiny_sim, seeds=0)
    with pytest.raises(ValueError, match="parameter list motility is empty"):
        grid(tiny_sim, seeds=1, motility=[])
    with pytest.raises(ValueError, match="both as seeds and as a parameter"):
        grid(tiny_sim, seeds=1, seed=[1, 2])
    with pytest.raises(TypeError, match="seeds must contain ints"):
        grid(tiny_sim, seeds=[1.5])


def test_run_ensemble_argument_errors(tmp_path):
    ms = grid(tiny_sim, seeds=1)
    with pytest.raises(ValueError, match="executor must be one of"):
        run_ensemble(ms, tmp_path, "multiprocessing")
    with pytest.raises(TypeError, match="executor must have a submit"):
        run_ensemble(ms, tmp_path, object())
    with pytest.raises(ValueError, match="retries must be >= 0"):
        run_ensemble(ms, tmp_path, retries=-1)
    with pytest.raises(TypeError, match="retries must be an int"):
        run_ensemble(ms, tmp_path, retries=True)
    with pytest.raises(ValueError, match="workers must be >= 1"):
        run_ensemble(ms, tmp_path, workers=0)
    with pytest.raises(ValueError, match="either executor or scheduler"):
        run_ensemble(ms, tmp_path, "serial", scheduler="tcp://127.0.0.1:1")
    with pytest.raises(TypeError, match=r"members\[0\] must be a Member"):
        run_ensemble([tiny_sim], tmp_path)
    with pytest.raises(ValueError, match="same key"):
        run_ensemble(ms + ms, tmp_path)

    def local():
        return {}

    with pytest.raises(TypeError, match="cannot be pickled.*module level"):
        run_ensemble([Member(local, key="local")], tmp_path, "process", workers=1)
    assert not any(tmp_path.iterdir())  # nothing ran


# ------------------------------------------------------------------------------------------
# running
# ------------------------------------------------------------------------------------------


def test_serial_and_process_pool_agree(tmp_path):
    calls = tmp_path / "calls"
    calls.mkdir()
    ms = grid(noisy_square, seeds=3, x=[0.5, 2], calls=str(calls)) + grid(tiny_sim, seeds=[0, 1])
    serial = run_ensemble(ms, tmp_path / "serial", "serial", progress=False)
    pooled = run_ensemble(ms, tmp_path / "pool", workers=2, progress=False)
    assert isinstance(serial, EnsembleResult) and serial.ok and pooled.ok
    assert serial.results == pooled.results
    assert (serial.n_run, serial.n_skipped, pooled.n_run, pooled.n_skipped) == (8, 0, 8, 0)
    assert n_calls(calls) == 12
    r = serial.results[0]
    assert r["seed"] == 0 and r["x2"] == 0.25 and r["nan"] is None and len(r["draws"]) == 3
    assert serial.get(ms[-1].key) == serial.results[-1]
    with pytest.raises(KeyError, match="has no 'seed'"):
        serial.column("seed")
    sq = run_ensemble(ms[:6], tmp_path / "serial", "serial", progress=False)
    assert sq.n_skipped == 6 and sq.column("seed") == [0, 1, 2, 0, 1, 2]
    for m, res in zip(ms, serial.results):
        doc = json.loads((tmp_path / "pool" / f"{m.key}.json").read_text())
        assert doc["result"] == res and doc["key"] == m.key and doc["attempts"] == 1
    assert not [p for p in (tmp_path / "pool").iterdir() if p.suffix != ".json"]  # no temp files left
    json.dumps(serial.to_dict(), allow_nan=False)


def test_rerun_skips_finished_members(tmp_path):
    calls = tmp_path / "calls"
    calls.mkdir()
    ms = grid(noisy_square, seeds=4, x=[1.0], calls=str(calls))
    first = run_ensemble(ms, tmp_path / "out", workers=2, progress=False)
    assert n_calls(calls) == 4 and first.n_run == 4
    again = run_ensemble(ms, tmp_path / "out", workers=2, progress=False)
    assert (again.n_run, again.n_skipped) == (0, 4) and n_calls(calls) == 4
    assert again.results == first.results
    (tmp_path / "out" / f"{ms[2].key}.json").unlink()
    third = run_ensemble(ms, tmp_path / "out", "serial", progress=False)
    assert (third.n_run, third.n_skipped) == (1, 3) and n_calls(calls) == 5 and n_calls(calls, "s2x1.0") == 2
    assert third.results == first.results


@pytest.mark.parametrize("executor", ["serial", "process"])
def test_failing_member_is_retried_reported_and_others_kept(tmp_path, executor, caplog):
    calls = tmp_path / "calls"
    calls.mkdir()
    ms = grid(fails_on, seeds=4, calls=str(calls), bad=2)
    with caplog.at_level(logging.WARNING, logger="activevertex.ensemble"):
        res = run_ensemble(ms, tmp_path / "out", executor, retries=2, progress=False)
    assert not res.ok and res.n_failed == 1 and res.n_run == 4
    f = res.failures[0]
    assert (f.index, f.key, f.attempts) == (2, ms[2].key, 3)
    assert f.error == "ValueError: seed 2 is bad" and "fails_on" in f.traceback and "Traceback" in f.traceback
    assert n_calls(calls, "s2") == 3 and n_calls(calls) == 6
    assert res.results == ({"seed": 0}, {"seed": 1}, None, {"seed": 3})
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(f"{ms[i].key}.json" for i in (0, 1, 3))
    assert "giving up" in caplog.text and "ValueError: seed 2 is bad" in caplog.text
    with pytest.raises(EnsembleError, match="1 of 4 ensemble members failed"):
        res.raise_on_failure()
    # a rerun runs only the failed member
    again = run_ensemble(ms, tmp_path / "out", executor, retries=0, progress=False)
    assert (again.n_run, again.n_skipped, again.n_failed) == (1, 3, 1) and n_calls(calls, "s2") == 4


def test_member_failing_once_succeeds_on_retry(tmp_path, caplog):
    calls = tmp_path / "calls"
    calls.mkdir()
    ms = grid(fails_once, seeds=[7], calls=str(calls), marker=str(tmp_path / "marker"))
    with caplog.at_level(logging.WARNING, logger="activevertex.ensemble"):
        res = run_ensemble(ms, tmp_path / "out", workers=2, retries=1, progress=False)
    assert res.ok and res.results == ({"seed": 7},) and n_calls(calls) == 2
    assert "retrying" in caplog.text and "transient failure" in caplog.text
    assert json.loads((tmp_path / "out" / f"{ms[0].key}.json").read_text())["attempts"] == 2
    # with no retries the same transient failure is final
    (tmp_path / "marker").unlink()
    res0 = run_ensemble(ms, tmp_path / "out0", "serial", retries=0, progress=False)
    assert res0.n_failed == 1 and res0.failures[0].attempts == 1


def test_corrupt_or_stale_file_is_rerun(tmp_path, caplog):
    calls = tmp_path / "calls"
    calls.mkdir()
    ms = grid(noisy_square, seeds=3, x=[2], calls=str(calls))
    out = tmp_path / "out"
    first = run_ensemble(ms, out, "serial", progress=False)
    (out / f"{ms[0].key}.json").write_text('{"format": "activevertex.ensemble/1", "key": ')  # truncated
    (out / f"{ms[1].key}.json").write_text(json.dumps({"unrelated": 1}))
    with caplog.at_level(logging.WARNING, logger="activevertex.ensemble"):
        again = run_ensemble(ms, out, "serial", progress=False)
    assert (again.n_run, again.n_skipped) == (2, 1) and again.results == first.results
    assert "corrupt result file" in caplog.text and "is not a result file" in caplog.text
    assert n_calls(calls, "s0x2") == 2 and n_calls(calls, "s2x2") == 1
    # an explicit key reused with other parameters is stale
    stale = [Member(noisy_square, {"x": 3, "seed": 0, "calls": str(calls)}, key=ms[2].key)]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="activevertex.ensemble"):
        r = run_ensemble(stale, out, "serial", progress=False)
    assert r.n_run == 1 and r.results[0]["x2"] == 9.0 and "other parameters" in caplog.text


def test_results_to_dict_and_type_errors(tmp_path):
    res = run_ensemble(grid(has_to_dict, seeds=2), tmp_path, "serial", progress=False)
    assert res.results == ({"value": [0]}, {"value": [0, 1]})
    ms = [Member(with_model, {"seed": s, "model": av.Model(beta=0.2)}, key=f"model-s{s}") for s in (0, 1)]
    first = run_ensemble(ms, tmp_path / "m", "serial", progress=False)
    again = run_ensemble(ms, tmp_path / "m", "serial", progress=False)  # key identifies non-JSON params
    assert first.results == again.results == ({"seed": 0, "beta": 0.2}, {"seed": 1, "beta": 0.2})
    assert again.n_skipped == 2
    bad = run_ensemble(grid(returns_list, seeds=1), tmp_path, "serial", retries=0, progress=False)
    assert "must return a dict" in bad.failures[0].error


def test_protocol_members_match_direct_calls(tmp_path):
    ms = grid(tiny_rounding, seeds=[1, 2], motility=[0.02])
    res = run_ensemble(ms, tmp_path, workers=2, progress=False)
    assert res.ok
    for m, r in zip(ms, res.results):
        assert r == json.loads(json.dumps(tiny_rounding(**m.params).to_dict(), allow_nan=False))
    assert res.results[0]["motility"] == [0.02] and res.results[0] != res.results[1]


def test_thread_executor_and_external_executor(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    ms = grid(tiny_sim, seeds=3)
    a = run_ensemble(ms, tmp_path / "a", "thread", workers=2, progress=True)
    with ThreadPoolExecutor(2) as ex:
        b = run_ensemble(ms, tmp_path / "b", ex, progress=False)
        assert ex.submit(int, "3").result() == 3  # an executor passed in is not shut down
    assert a.results == b.results and a.ok


def test_dead_worker_is_isolated_and_the_pool_rebuilt(tmp_path, caplog):
    ms = grid(crashes_worker, seeds=5, bad=1)
    with caplog.at_level(logging.INFO, logger="activevertex.ensemble"):
        res = run_ensemble(ms, tmp_path, "process", workers=2, retries=1, progress=False)
    assert [f.index for f in res.failures] == [1] and res.failures[0].attempts == 2
    assert "BrokenProcessPool" in res.failures[0].error
    assert res.results[:1] + res.results[2:] == ({"seed": 0}, {"seed": 2}, {"seed": 3}, {"seed": 4})
    assert "pool broke" in caplog.text


# ------------------------------------------------------------------------------------------
# Dask
# ------------------------------------------------------------------------------------------


def test_dask_local_cluster_matches_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    ms = grid(tiny_sim, seeds=3, motility=[0.01, 0.03])
    local = run_ensemble(ms, tmp_path / "local", workers=2, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as cluster:
        via_address = run_ensemble(ms, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
        with distributed.Client(cluster) as client:
            via_client = run_ensemble(ms, tmp_path / "dask_client", client, progress=False)
            failing = run_ensemble(grid(fails_on, seeds=2, calls=str(tmp_path), bad=1), tmp_path / "f", client,
                                   retries=1, progress=False)
    assert local.ok and via_address.ok and via_client.ok
    assert via_address.results == local.results == via_client.results
    assert local.results[0]["time"] == 0.5
    assert failing.results == ({"seed": 0}, None) and failing.failures[0].attempts == 2


def test_scheduler_without_dask_is_a_clear_import_error(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # makes the import fail
    with pytest.raises(ImportError, match=r"needs dask.distributed: pip install 'dask\[distributed\]'"):
        run_ensemble(grid(tiny_sim, seeds=1), tmp_path, scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(TypeError, match="scheduler must be an address string"):
        run_ensemble(grid(tiny_sim, seeds=1), tmp_path, scheduler=8786)
