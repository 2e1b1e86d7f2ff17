"""Engine behaviour: determinism, topology at the boundary, motility, errors, API contract."""

import contextlib
import pickle

import activevertex as av
import numpy as np
import pytest
from activevertex.exceptions import StepSizeWarning


def run(threads, seed=7, steps=400):
    t = av.Tissue.voronoi(1200, aspect=2.0, seed=1)
    sim = av.Simulation(t, av.Model(), motility=0.02, seed=seed, threads=threads)
    sim.run_steps(steps)
    return sim


def test_same_seed_same_trajectory_for_1_and_2_threads():
    a, b = run(1), run(2)
    np.testing.assert_array_equal(a.tissue.vertices, b.tissue.vertices)
    assert [list(c) for c in a.tissue.cells] == [list(c) for c in b.tissue.cells]
    assert a.counters == b.counters and a.t1_count > 0
    c = run(1, seed=8)
    assert not np.array_equal(a.tissue.vertices, c.tissue.vertices)


def test_restart_from_a_snapshot_is_bitwise_identical():
    t = av.Tissue.voronoi(100, seed=2)
    full = av.Simulation(t, av.Model(), motility=0.02, seed=3)
    full.run(1.0)
    half = av.Simulation(t, av.Model(), motility=0.02, seed=3)
    half.run(0.5)
    snap, step, counters = half.tissue, half.step, half.counters
    resumed = av.Simulation(t, av.Model(), motility=0.02, seed=3)
    resumed._sim.restore(pickle.loads(pickle.dumps(snap))._mesh, step, counters)
    resumed.run(0.5)
    np.testing.assert_array_equal(full.tissue.vertices, resumed.tissue.vertices)


def explant_run(chunks):
    sim = av.Simulation(av.Tissue.voronoi(150, aspect=2.0, seed=4), av.Model(), motility=0.02, seed=5,
                        t1_length=0.08)
    boundary = 0
    for _ in range(chunks):
        sim.run_steps(1000)
        sim.tissue.validate()
        ev = sim.take_events()
        boundary += int(((ev[:, 0] == 1) & (ev[:, 4] == 1)).sum())
    return sim, boundary


def test_free_explant_with_many_boundary_t1s_stays_valid():
    sim, boundary = explant_run(8)
    assert sim.t1_count > 300
    assert boundary > 50 and boundary == sim.counters["t1_boundary"]


@pytest.mark.parametrize("motility", [0.02, 0.04])
def test_free_explant_survives_1e5_steps(motility):
    sim = av.Simulation(av.Tissue.voronoi(150, aspect=2.0, seed=4), av.Model(), motility=motility, seed=5,
                        t1_length=0.08)
    # At M = 0.04 the default dt is too large for some 10⁴-step stretches (2 % of the steps
    # retaken or rejected): the run says so, once.
    with contextlib.nullcontext() if motility < 0.03 else pytest.warns(StepSizeWarning, match="dt = 0.0025"):
        for _ in range(10):
            sim.run_steps(10_000)
            sim.tissue.validate()
    c = sim.counters
    assert sim.step == 100_000
    assert c["t1"] > 5_000 and c["t1_boundary"] > 500
    # The hard-core guard stays rare: under 2 % of moves rejected (about 1.4 % at M = 0.04; it was
    # 0.65 % before the self-crossing and whole-boundary guards, which now also refuse moves that
    # used to leave a self-crossing cell or boundary undetected).
    assert c["moves_rejected"] < 2e-2 * sim.step


def test_debug_validation_mode_checks_without_changing_the_run():
    # Validation only checks: the run with it is bitwise the run without it, T1s included.
    t = av.Tissue.voronoi(40, periodic=True, seed=1)
    runs = []
    for validate in (False, True):
        sim = av.Simulation(t, av.Model(), motility=0.02, validate=validate)
        sim.run(2.0)
        runs.append(sim)
    assert runs[1].t1_count == runs[0].t1_count > 0
    np.testing.assert_array_equal(runs[1].tissue.vertices, runs[0].tissue.vertices)
    # and a broken mesh (a vertex pushed into another cell, so its own cell crosses itself) is
    # refused, naming the cell, before any step is taken from it
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), motility=0.0, validate=True, dt=0.01)
    v = sim.tissue.vertices
    v[sim.tissue.cells[0][0]] = sim.tissue.centroids()[5]
    with pytest.raises(ValueError, match=r"cell \d+ crosses itself"):
        sim.set_positions(v)
    assert sim.step == 0


def test_motility_fields_in_both_frames():
    t = av.Tissue.voronoi(100, aspect=3.0, seed=0)
    x0 = t.vertices[:, 0].min()
    field = av.motility.ExponentialGradient(m0=0.04, length=3.0, origin=(x0, 0.0))
    sim = av.Simulation(t, av.Model(), motility=field, seed=1)
    np.testing.assert_allclose(sim.cell_motilities(), av.motility.evaluate(field, t.centroids()))
    assert sim.cell_motilities().max() > 10 * sim.cell_motilities().min()
    lab = av.Simulation(t, av.Model(), motility=field, frame="lab", seed=1)
    lab.run(0.5)
    per_cell = av.motility.PerCell({int(i): 0.01 for i in t.cell_ids})
    av.Simulation(t, av.Model(), motility=per_cell).run(0.1)
    with pytest.raises(ValueError, match="no motility given for cell"):
        av.Simulation(t, av.Model(), motility=av.motility.PerCell({0: 0.01}))
    with pytest.raises(ValueError, match="material frame"):
        av.Simulation(t, av.Model(), motility=per_cell, frame="lab")
    spots = av.motility.Hotspots(centers=[(0, 0), (3, 0)], amplitudes=[0.05, 0.05], sigmas=[1, 1], background=0.001)
    assert av.motility.evaluate(spots, [[0, 0]])[0] == pytest.approx(0.051 + 0.05 * np.exp(-4.5))


def test_clamped_vertices_stay_and_body_force_pushes():
    t = av.Tissue.hexagonal(8, 8, periodic=True)
    sim = av.Simulation(t, av.Model(), motility=0.01, seed=2)
    ids = t.vertex_ids[:10]
    sim.clamp(ids)
    sim.run(0.5)
    np.testing.assert_array_equal(sim.tissue.vertices[:10], t.vertices[:10])
    push = av.Simulation(t, av.Model(), motility=0.0, seed=2)
    push.set_body_force(0.05, 2 * np.pi / t.box[1], tau_on=0.1, tau_off=0.1)
    push.run(0.5)
    d = push.tissue.vertices - t.vertices
    assert np.abs(d[:, 0]).max() > 1e-4 and np.abs(d[:, 1]).max() < np.abs(d[:, 0]).max()


def test_t2_removes_small_triangles():
    t = av.Tissue.voronoi(100, periodic=True, seed=9, relax=0)  # two triangles of area 0.149 and 0.526
    small = [int(t.cell_ids[i]) for i, c in enumerate(t.cells) if len(c) == 3 and t.areas()[i] < 0.3]
    assert len(small) == 1
    sim = av.Simulation(t, av.Model(), motility=0.0, seed=1, t2_area=0.3)
    sim.run_steps(1)
    assert sim.t2_count == 1
    assert small[0] not in set(sim.tissue.cell_ids.tolist())
    assert sim.tissue.n_cells == 99 and sim.tissue.n_vertices == t.n_vertices - 2
    ev = sim.take_events()
    assert ev[ev[:, 0] == 2][0, 2] == small[0]
    sim.tissue.validate()
    np.testing.assert_allclose(sim.tissue.areas().sum(), t.box[0] * t.box[1])


def test_api_contract_shapes_and_copies():
    t = av.Tissue.voronoi(30, seed=0)
    v = t.vertices
    assert v.shape == (t.n_vertices, 2) and v.dtype == np.float64
    v[:] = 0
    assert not np.all(t.vertices == 0)
    assert all(c.dtype == np.int64 and len(c) >= 3 for c in t.cells)
    assert t.box is None
    p = av.Tissue.voronoi(30, periodic=True, seed=0)
    assert len(p.box) == 3 and p.areas().sum() == pytest.approx(p.box[0] * p.box[1])
    assert av.Tissue.voronoi(50, shape="disc", seed=1).n_cells >= 50
    again = av.Tissue.from_arrays(t.vertices, t.cells)
    np.testing.assert_array_equal(again.areas(), t.areas())
    assert pickle.loads(pickle.dumps(t)).n_cells == t.n_cells
    sim = av.Simulation(t, av.Model())
    sim.run(0.1)
    sim.run(0.1)
    assert sim.time == pytest.approx(0.2) and isinstance(sim.t1_count, int) and isinstance(sim.t2_count, int)


SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]


@pytest.mark.parametrize("kwargs, match", [
    (dict(vertices=[[0, 0], [1, np.nan], [1, 1]], cells=[[0, 1, 2]]), "NaN"),
    (dict(vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0]], cells=[[0, 1, 2]]), "shape"),
    (dict(vertices=SQUARE, cells=[[0, 3, 2, 1]]), "clockwise"),
    (dict(vertices=SQUARE, cells=[[0, 2, 1, 3]]), "cells"),
    (dict(vertices=SQUARE, cells=[[0, 1, 9]]), "vertex 9"),
    (dict(vertices=SQUARE + [[2, 0]], cells=[[0, 1, 2, 3]]), "no cell"),
    (dict(vertices=SQUARE, cells=[[0, 1, 2, 3]], box=(0.0, 1.0)), "Lx"),
    # A 65-gon: more corners than a cell may have.
    (dict(vertices=[[np.cos(t), np.sin(t)] for t in np.linspace(0, 2 * np.pi, 65, endpoint=False)],
          cells=[list(range(65))]), "at most 64"),
    # Two squares meeting at one corner only: a non-manifold vertex.
    (dict(vertices=SQUARE + [[2, 1], [2, 2], [1, 2]], cells=[[0, 1, 2, 3], [2, 4, 5, 6]]), "manifold"),
])
def test_bad_meshes_get_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        av.Tissue.from_arrays(**kwargs)


@pytest.mark.parametrize("n_cells, aspect, seed, need", [(10, 8.0, 0, 98), (72, 8.0, 1, 98), (20, 20.0, 0, 245)])
def test_too_narrow_periodic_voronoi_box_says_how_many_cells(n_cells, aspect, seed, need):
    with pytest.raises(ValueError, match=rf"n_cells: .*too narrow.*n_cells >= {need}"):
        av.Tissue.voronoi(n_cells, aspect=aspect, periodic=True, seed=seed)
    assert av.Tissue.voronoi(need, aspect=aspect, periodic=True, seed=seed).n_cells == need


@pytest.mark.parametrize("kwargs, match", [
    (dict(dt=0.0), "dt"), (dict(dt=-1.0), "dt"), (dict(dt=float("inf")), "dt"),
    (dict(motility=-0.1), "motility"), (dict(motility="high"), "motility"),
    (dict(t1_length=-1.0), "t1_length"), (dict(t1_length=0.5), "t1_length"),
    (dict(t2_area=2.0), "t2_area"), (dict(integrator="rk4"), "integrator"),
    (dict(implicit_tol=0.0), "implicit_tol"), (dict(implicit_tol=1.0), "implicit_tol"),
    (dict(threads=0), "threads"), (dict(seed=-1), "seed"),
    (dict(frame="body"), "frame"), (dict(t1_reset_factor=0.5), "t1_reset_factor"),
])
def test_bad_settings_get_clear_errors(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        av.Simulation(av.Tissue.hexagonal(4, 4), av.Model(), **kwargs)


def test_bad_model_and_durations():
    for kw, match in [(dict(lam=0), "lam"), (dict(A0=-1), "A0"), (dict(beta=-1), "beta"),
                      (dict(gamma=float("nan")), "gamma"), (dict(eta=0), "eta")]:
        with pytest.raises(ValueError, match=match):
            av.Model(**kw)
    sim = av.Simulation(av.Tissue.hexagonal(4, 4), av.Model())
    with pytest.raises(ValueError, match="whole number of steps"):
        sim.run(0.001)
    with pytest.raises(ValueError, match="duration"):
        sim.run(-1.0)


def test_divergence_stops_with_step_time_and_cell_and_keeps_the_last_state():
    t = av.Tissue.voronoi(40, seed=1)
    sim = av.Simulation(t, av.Model(lam=50.0), dt=0.2, motility=0.0, seed=0)
    with pytest.raises(av.SimulationDivergedError, match=r"step \d+ \(time .*\).*(cell \d+|vertex \d+|edge \(\d+, \d+\))"):
        sim.run(100.0)
    last = sim.tissue
    assert np.all(np.isfinite(last.vertices))
    assert np.all(last.areas() > 0)
    assert sim.time < 100.0


def test_box_shear_streams_affinely_and_tilts_the_box():
    t = av.Tissue.hexagonal(8, 8, periodic=True)  # regular: zero force on every vertex
    model = av.Model()
    sim = av.Simulation(t, model, motility=0.0, t1_length=0.0)
    sim.set_shear("box", base=0.0, amplitude=0.02, omega=2 * np.pi / 0.01, t0=0.0)
    sim.run_steps(1)  # ε(dt) = 0.02 sin(2π dt / 0.01) = 0.02 sin(π/2) = 0.02
    eps = 0.02
    assert sim.imposed_strain == pytest.approx(eps)
    lx, ly, tilt = sim.tissue.box
    assert tilt == pytest.approx(eps * ly)
    expected = t.with_box((lx, ly, eps * ly), affine=True)
    d = sim.tissue.vertices - expected.vertices
    d -= np.round(d[:, 1:2] / ly) * np.array([eps * ly, ly])
    d[:, 0] -= np.round(d[:, 0] / lx) * lx
    np.testing.assert_allclose(d, 0.0, atol=1e-9)
    np.testing.assert_allclose(sim.stress(), model.stress(expected), atol=1e-9)
    assert sim.stress()[0, 1] > 0


def test_clamped_shear_moves_clamped_layers_affinely():
    t = av.Tissue.hexagonal(10, 10)
    v = t.vertices
    y0 = 0.5 * (v[:, 1].min() + v[:, 1].max())
    layer = np.abs(v[:, 1] - y0) > 0.4 * np.ptp(v[:, 1])
    sim = av.Simulation(t, av.Model(), motility=0.01, seed=2)
    sim.clamp(t.vertex_ids[layer])
    sim.set_shear("clamped", base=0.05, y0=y0)
    sim.run(0.5)
    now = sim.tissue.vertices
    np.testing.assert_allclose(now[layer, 0], v[layer, 0] + 0.05 * (v[layer, 1] - y0), atol=1e-12)
    np.testing.assert_allclose(now[layer, 1], v[layer, 1], atol=1e-12)
    with pytest.raises(ValueError, match="periodic"):
        sim.set_shear("box", base=0.1)


def test_divergence_leaves_the_last_valid_step():
    # A free tissue without T1 folds an edge over within 30 steps at dt = 0.01 (no noise).
    t = av.Tissue.voronoi(97, aspect=1.5, seed=517288607)
    kw = dict(dt=0.01, motility=0.0, seed=351946634, t1_length=0.0, threads=1)
    model = av.Model(beta=0.07599546972299694, gamma=-0.6220750298069957)
    sim = av.Simulation(t, model, **kw)
    with pytest.raises(av.SimulationDivergedError, match=r"step \d+ \(time .*\): edge .* folded over") as info:
        sim.run_steps(100)
    assert 0 < sim.step < 100
    # The step, time and cell as values: the failed step is the one after the last valid one,
    # and a fold names an edge, not a cell.
    assert (info.value.step, info.value.time, info.value.cell) == (sim.step, sim.step * 0.01, None)
    sim.tissue.validate()
    fresh = av.Simulation(t, model, **kw)
    with pytest.warns(StepSizeWarning):  # the steps before the fold needed many sub-steps
        fresh.run_steps(sim.step)
    np.testing.assert_array_equal(sim.tissue.vertices, fresh.tissue.vertices)
    assert sim.counters == fresh.counters


def test_t1_crossing_finds_the_t1s_within_steps_and_resumes_bitwise():
    # The crossing detector (the T1s of edges that dip below the threshold within a step) finds
    # more T1s than the end-of-step test, and its state is a function of the mesh: a run
    # resumed from state() continues bitwise.
    t = av.Tissue.hexagonal(8, 8, periodic=True)
    model = av.Model(beta=0.04, gamma=-0.3)
    kw = dict(motility=0.02, seed=3, t1_length=0.04, threads=1)
    plain = av.Simulation(t, model, t1_crossing=False, **kw)
    plain.run(10.0)
    cross = av.Simulation(t, model, t1_crossing=True, **kw)
    cross.run(5.0)
    resumed = av.Simulation.from_state(cross.state())
    cross.run(5.0)
    resumed.run(5.0)
    assert resumed.t1_crossing
    np.testing.assert_array_equal(resumed.tissue.vertices, cross.tissue.vertices)
    assert resumed.counters == cross.counters
    assert cross.t1_count > plain.t1_count
    with pytest.raises(TypeError, match="t1_crossing"):
        av.Simulation(t, model, t1_crossing="yes")
    with pytest.raises(ValueError, match="t1_crossing"):
        av.Simulation(t, model, t1_crossing=True, frame="lab",
                      motility=av.motility.ExponentialGradient(m0=0.02, length=3.0))


def test_step_timers_split_the_step_and_leave_the_run_unchanged():
    def fluid(timed):
        t = av.Tissue.voronoi(300, periodic=True, seed=4)
        sim = av.Simulation(t, av.Model(beta=0.04, gamma=-0.30), motility=0.01, seed=4, t1_length=0.02, threads=2)
        assert sim.step_times is None
        if timed:
            sim.set_timers()
        sim.run_steps(400)
        return sim

    timed, plain = fluid(True), fluid(False)
    np.testing.assert_array_equal(timed.tissue.vertices, plain.tissue.vertices)
    st = timed.step_times
    assert st["steps"] == 400 and 0 < st["parallel"] <= st["step"]
    assert st["serial"] == pytest.approx(st["step"] - st["parallel"]) and 0 <= st["settle"] <= st["serial"]
    assert 0 <= st["serial_fraction"] <= 1
    assert st["t1_apart"] + st["t1_serial"] >= timed.t1_count > 0
    timed.set_timers(False)
    assert timed.step_times is None
