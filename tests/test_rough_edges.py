"""Rough edges a new user hit: each case has a test that failed before its fix."""

import json
import os
import stat
import warnings

import activevertex as av
import numpy as np
import pytest
from activevertex import io
from activevertex.exceptions import StepSizeWarning
from activevertex.motility import PerCell
from activevertex.scene import SceneError, load_scene, run_scene


def _scene(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


PLAIN = """
[tissue]
builder = "hexagonal"
nx = 4
ny = 4
[simulation]
duration = 0.05
"""


# ---- scene errors ------------------------------------------------------------------------------
@pytest.mark.parametrize("table, missing", [
    ('type = "ExponentialGradient"\nm = 0.01\nlength = 5.0', "m0"),
    ('type = "ExponentialGradient"\nm0 = 0.01', "length"),
    ('type = "Hotspots"\ncenters = [[0.0, 0.0]]\namplitudes = [0.01]', "sigmas"),
    ('type = "Uniform"', "m"),
])
def test_scene_motility_missing_key_is_a_scene_error(tmp_path, table, missing):
    p = _scene(tmp_path, PLAIN + "[motility]\n" + table + "\n")
    with pytest.raises(SceneError) as e:
        run_scene(p, tmp_path / "out", progress=False)
    msg = str(e.value)
    assert str(p) in msg and f"motility.{missing}" in msg and "\n" not in msg


def test_scene_motility_unknown_type_is_a_scene_error(tmp_path):
    p = _scene(tmp_path, PLAIN + '[motility]\ntype = "Gradient"\nm0 = 0.01\n')
    with pytest.raises(SceneError, match="motility.type"):
        run_scene(p, tmp_path / "out", progress=False)


def test_scene_movie_without_recording_fails_before_the_run(tmp_path, monkeypatch):
    p = _scene(tmp_path, PLAIN + "[output]\nmovie = true\n")
    ran = []
    monkeypatch.setattr(io, "run_with_checkpoints", lambda *a, **k: ran.append(1))
    with pytest.raises(SceneError, match="recording.every"):
        load_scene(p)
    with pytest.raises(SceneError, match="recording.every"):
        run_scene(p, tmp_path / "out", progress=False)
    assert not ran


# ---- outputs follow the umask and are atomic ----------------------------------------------------
@pytest.fixture
def umask027():
    old = os.umask(0o027)
    yield 0o640
    os.umask(old)


def _mode(p):
    return stat.S_IMODE(os.stat(p).st_mode)


def test_outputs_follow_umask(tmp_path, umask027):
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), motility=0.01, seed=1)
    io.save_checkpoint(sim, tmp_path / "c.h5")
    with io.TrajectoryWriter(tmp_path / "t.h5", sim) as w:
        w.append(sim)
        sim.run(0.05)
        w.append(sim)
    io.to_vtk(sim.tissue, tmp_path / "f.vtu")
    io.write_movie(tmp_path / "t.h5", tmp_path / "m.gif")
    from activevertex.figures import write_json

    write_json(tmp_path / "fig.json", {"a": 1})
    for name in ("c.h5", "t.h5", "f.vtu", "m.gif", "fig.json"):
        assert _mode(tmp_path / name) == umask027, name
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def _member(x):
    return {"x": x}


def test_ensemble_member_files_follow_umask(tmp_path, umask027):
    from activevertex.ensemble import Member, run_ensemble

    run_ensemble([Member(_member, {"x": 1}, key="one")], tmp_path, executor="serial", progress=False)
    assert _mode(tmp_path / "one.json") == umask027


def test_scene_result_json_atomic_and_umask(tmp_path, umask027, monkeypatch):
    from activevertex import _files

    written = []
    real = _files.commit
    monkeypatch.setattr(_files, "commit", lambda tmp, path: (written.append(os.path.basename(path)),
                                                             real(tmp, path)))
    p = _scene(tmp_path, PLAIN)
    run_scene(p, tmp_path / "out", progress=False)
    assert "result.json" in written and "checkpoint.h5" in written
    for f in ("result.json", "checkpoint.h5"):
        assert _mode(tmp_path / "out" / f) == umask027


# ---- durations, step size ----------------------------------------------------------------------
def test_duration_not_a_multiple_suggests_a_positive_multiple():
    sim = av.Simulation(av.Tissue.hexagonal(3, 3), av.Model())
    with pytest.raises(ValueError) as e:
        sim.run(0.001)
    msg = str(e.value)
    assert "e.g. 0.0 " not in msg + " " and "0.0025" in msg
    with pytest.raises(ValueError, match=r"e\.g\. 0\.0075"):
        sim.run(0.008)


def test_large_dt_warns_once_naming_dt():
    # Noise-driven folds at a dt below the explicit stability limit: sub-steps, not instability.
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), dt=0.01, motility=0.5, seed=1, t1_length=0.04)
    assert sim.dt < sim.explicit_step_limit()
    with pytest.warns(StepSizeWarning, match=r"dt = 0\.01") as rec:
        sim.run(2.0)
        sim.run(2.0)
    assert len([w for w in rec if issubclass(w.category, StepSizeWarning)]) == 1
    assert "integrator" in str(rec[0].message)


def test_an_unstable_large_dt_stops_with_an_error():
    # dt = 5 is far above the explicit limit (about 0.3 here): 10 steps needed 72 rejected moves
    # and 63 sub-steps, and the run went on without a word.
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), dt=5.0)
    with pytest.raises(av.SimulationDivergedError, match=r"explicit step is unstable.*dt = 5 exceeds"):
        sim.run(50.0)


def test_small_dt_does_not_warn():
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), motility=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sim.run(0.5)
        sim.run_steps(10)


def test_the_share_of_retaken_steps_is_judged_over_at_least_400_steps():
    # One sub-step in a 25-step call (a protocol sampling between calls) is 4 % of that call,
    # but not a rate: it is judged over the last 400 steps or more, across calls.
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), motility=0.01)
    counts = iter([(25, 1, 0), (50, 1, 0), (400, 4, 0), (425, 4, 0), (500, 9, 0)])
    sim._retakes = lambda: next(counts)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(4):
            sim._check_step_size()        # 1, then 4 of 400 (the window restarts), then 0 of 25
    with pytest.warns(StepSizeWarning, match=r"in 100 steps, 5 moves were retaken"):
        sim._check_step_size()            # 5 of the 100 since the restart: above 1 % of 400


def test_a_resumed_run_judges_only_its_own_retakes():
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), dt=0.01, motility=0.5, seed=1, t1_length=0.04)
    with pytest.warns(StepSizeWarning):
        sim.run_steps(300)
    resumed = av.Simulation.from_state(sim.state())
    assert resumed.counters["substeps"] > 10
    assert resumed._retake_window == resumed._retakes()   # the saved sub-steps are not in its window


def test_large_dt_warns_in_run_steps():
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), dt=0.01, motility=0.5, seed=1, t1_length=0.04)
    with pytest.warns(StepSizeWarning):
        sim.run_steps(200)


# ---- bad ids and indices -----------------------------------------------------------------------
def test_percell_extra_id_is_named():
    t = av.Tissue.hexagonal(3, 3)
    vals = {int(i): 0.01 for i in t.cell_ids}
    with pytest.raises(ValueError, match="999"):
        av.Simulation(t, av.Model(), motility=PerCell({**vals, 999: 0.02}))


def test_percell_missing_ids_are_named():
    t = av.Tissue.hexagonal(3, 3)
    with pytest.raises(ValueError, match="999") as e:
        av.Simulation(t, av.Model(), motility=PerCell({999: 0.01}))
    assert "no motility" in str(e.value) or "missing" in str(e.value)


def test_from_arrays_rejects_float_indices():
    t = av.Tissue.hexagonal(3, 3)
    with pytest.raises((TypeError, ValueError), match="integer"):
        av.Tissue.from_arrays(t.vertices, [c + 0.5 for c in t.cells])
    # whole floats are refused too: the indices must be integers
    with pytest.raises((TypeError, ValueError), match="integer"):
        av.Tissue.from_arrays(t.vertices, [c.astype(float) for c in t.cells])
    with pytest.raises((TypeError, ValueError), match="integer"):
        av.Tissue.from_arrays(t.vertices, [[True, False, True]])
    # integers of any width still work
    t2 = av.Tissue.from_arrays(t.vertices, [c.astype(np.int32) for c in t.cells])
    assert t2.n_cells == t.n_cells


@pytest.mark.parametrize("ids", [[-1], [2**64], [1.5], ["a"]])
def test_clamp_bad_ids(ids):
    sim = av.Simulation(av.Tissue.hexagonal(3, 3), av.Model())
    with pytest.raises((ValueError, TypeError), match="vertex_ids"):
        sim.clamp(ids)


@pytest.mark.parametrize("ids", [[-1], [1.5]])
def test_external_forces_bad_ids(ids):
    sim = av.Simulation(av.Tissue.hexagonal(3, 3), av.Model())
    with pytest.raises((ValueError, TypeError), match="vertex_ids"):
        sim.set_external_forces(ids, [[0.0, 0.0]])


def test_result_json_is_json(tmp_path):
    p = _scene(tmp_path, PLAIN)
    run_scene(p, tmp_path / "out", progress=False)
    assert json.loads((tmp_path / "out" / "result.json").read_text())["step"] == 20
