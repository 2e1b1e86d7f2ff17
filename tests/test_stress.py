"""Reduced randomised stress test (the full one is benchmarks/stress_test.py).

Twenty seeded random scenes (free and periodic Voronoi tissues, p0 3.3–4.3, motility up to 0.1,
uniform / gradient / hotspot fields, dt up to 4× the default, body forcing, clamps, euler / heun /
implicit, some with validate=True), 3000 steps each, with the mesh checked every 300 steps. Every
scene must end valid or stop with a SimulationDivergedError that names the step, time and a
vertex/cell/edge and leaves the last valid state. Rules and checks: the module docstring of
benchmarks/stress_test.py.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import activevertex as av
import numpy as np
import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "stress_test.py"
_spec = importlib.util.spec_from_file_location("_stress_test", _PATH)
st = importlib.util.module_from_spec(_spec)
sys.modules["_stress_test"] = st
_spec.loader.exec_module(st)

SEED = 1
N_SCENES = 20
STEPS = 3000
CHECK_EVERY = 300
# The scenes push dt and motility on purpose, so many of them sub-step on more than 1 % of their
# steps and warn (StepSizeWarning, tested in test_rough_edges.py).
pytestmark = pytest.mark.filterwarnings("ignore::activevertex.exceptions.StepSizeWarning")


@pytest.mark.parametrize("index", range(N_SCENES))
def test_random_scene_ends_valid_or_diverges_clearly(index):
    scene = st.make_scene(SEED, index)
    rec = st.run_scene(scene, STEPS, CHECK_EVERY)
    assert rec["outcome"] in ("valid", "diverged"), (
        f"{st.describe(scene)}\n{rec.get('message', '')}\n{rec.get('problems', '')}\n"
        f"reproduce: {rec['reproducer']}")


def test_a_move_whose_t1s_leave_a_fold_is_undone_in_place():
    """Scene 25 of seed 0 (free, 109 cells, p0 = 3.64, M = 0.064, dt = 2× default, Heun): at
    step 4260 a move without a fold makes T1s that leave a fold no T1 can resolve. Every move
    keeps an undo log, so the fold guard puts the crossing's vertices back where they were
    before the move (with the previous noise stream, scene 259 did this at step 17285; before
    the guard could undo such a move its fold stayed and the mesh was invalid; until the undo
    log, the step was replayed from the call's start and retaken with a copy of the mesh).
    Checked after each step. (The trajectory is the end-of-step T1 test's: the crossing
    detector, on by default, makes another one.)"""
    sim = st.build(st.make_scene(0, 25), validate=False, t1_crossing=False)
    sim.run_steps(4255)
    reverted = sim.counters["folds_reverted"]
    for _ in range(10):
        sim.run_steps(1)
        sim.tissue.validate()
    assert sim.counters["folds_reverted"] > reverted


def test_scene_generator_is_reproducible_and_spans_the_ranges():
    scenes = [st.make_scene(0, i) for i in range(300)]
    assert st.make_scene(0, 7) == scenes[7]
    assert st.make_scene(1, 7) != scenes[7]
    p0 = [s["p0"] for s in scenes]
    assert 3.3 <= min(p0) < 3.4 and 4.2 < max(p0) <= 4.3
    assert all(np.isclose(s["gamma"], -2 * s["beta"] * s["p0"]) for s in scenes)
    assert max(s["motility"]["m"] for s in scenes) > 0.08
    assert max(s["dt"] for s in scenes) == pytest.approx(4 * 2.5e-3)
    assert {s["integrator"] for s in scenes} == {"euler", "heun", "leimkuhler_matthews", "implicit"}
    assert {s["motility"]["kind"] for s in scenes} == {"uniform", "exponential", "hotspots"}
    assert {s["periodic"] for s in scenes} == {True, False}
    assert any(s["body_force"] for s in scenes) and any(s["validate_every_step"] for s in scenes)
    n = [s["n_cells"] for s in scenes]
    assert 30 <= min(n) and max(n) <= 300


def test_checker_rejects_unclear_divergence_messages():
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), seed=0, threads=1)
    sim.run_steps(5)
    good = f"simulation diverged at step 5 (time {5 * sim.dt}): cell 3 is inverted or degenerate"
    assert st.divergence_problems(good, sim, validate=False) == []
    assert any("names no vertex" in p for p in st.divergence_problems(
        f"simulation diverged at step 5 (time {5 * sim.dt}): a fold could not be resolved", sim, False))
    assert any("step 4" in p for p in st.divergence_problems(
        f"simulation diverged at step 4 (time {4 * sim.dt}): vertex 2 moved", sim, False))
    assert any("time" in p for p in st.divergence_problems(
        "simulation diverged at step 5 (time 7.0): vertex 2 moved", sim, False))
    assert any("validate=True" in p for p in st.divergence_problems(
        f"simulation diverged at step 5 (time {5 * sim.dt}): invalid mesh: cell 3 crosses itself", sim, True))
    assert st.divergence_problems("boom", sim, False)


class _FakeTissue:
    def __init__(self, vertices, areas):
        self.vertices, self._areas = np.asarray(vertices, float), np.asarray(areas, float)
        self.vertex_ids, self.cell_ids = np.arange(len(self.vertices)), np.arange(len(self._areas))

    def areas(self):
        return self._areas

    def validate(self):
        pass


class _FakeSim:
    def __init__(self, tissue, step=10, dt=0.01):
        self.tissue, self.step, self.dt, self.time = tissue, step, dt, step * dt


def test_checker_finds_nan_and_inverted_cells():
    sim = av.Simulation(av.Tissue.voronoi(30, seed=2), av.Model(), seed=0, threads=1)
    assert st.mesh_problem(sim) is None
    assert "non-finite position (vertex 1)" in st.mesh_problem(_FakeSim(_FakeTissue([[0, 0], [np.nan, 0]], [1.0])))
    assert "inverted cell 1" in st.mesh_problem(_FakeSim(_FakeTissue([[0, 0], [1, 0]], [1.0, -0.1])))
    bad_time = _FakeSim(_FakeTissue([[0, 0]], [1.0]))
    bad_time.time = 0.5
    assert "time" in st.mesh_problem(bad_time)


def test_t1_disabled_free_tissue_stays_valid_or_diverges():
    sim = av.Simulation(av.Tissue.voronoi(50, seed=3), av.Model(), dt=0.005, motility=0.07, seed=3,
                        threads=1, t1_length=0.0, t2_area=0.0)
    try:
        for _ in range(10):
            sim.run_steps(100)
            problem = st.mesh_problem(sim)
            assert problem is None, f"after step {sim.step}: {problem}"
    except av.exceptions.SimulationDivergedError as e:
        assert st.divergence_problems(str(e), sim, validate=False) == []


def _free_high_motility(validate: bool) -> av.Simulation:
    return av.Simulation(av.Tissue.voronoi(100, seed=3), av.Model(), dt=0.005, motility=0.05, seed=3, threads=1,
                         t1_length=0.08, validate=validate)


def test_free_tissue_at_high_motility_never_has_a_self_crossing_cell():
    sim = _free_high_motility(validate=False)
    for _ in range(300):
        sim.run_steps(1)
        problem = st.mesh_problem(sim)
        assert problem is None, f"after step {sim.step}: {problem}"


def test_validate_mode_keeps_the_last_valid_state():
    sim = _free_high_motility(validate=True)
    try:
        sim.run_steps(300)
    except av.exceptions.SimulationDivergedError as e:
        assert st.mesh_problem(sim) is None, f"state after '{e}' at step {sim.step}: {st.mesh_problem(sim)}"
        assert st.divergence_problems(str(e), sim, validate=False) == []


@pytest.mark.parametrize("index, steps", [(47, 8400), (231, 3400 * 4)])
def test_found_scenes_of_the_full_stress_run(index, steps):
    rec = st.run_scene(st.make_scene(0, index), steps, 100)
    assert rec["outcome"] != "failure", f"{rec.get('message', '')} {rec.get('problems', '')}"
