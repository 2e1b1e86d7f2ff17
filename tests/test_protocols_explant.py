"""Explant protocols (Fig. 1) on tiny tissues: structure, robust trends, JSON, plots, failures."""

import json

import matplotlib

matplotlib.use("Agg")
import activevertex as av
import matplotlib.pyplot as plt
import numpy as np
import pytest
from activevertex.protocols import explant
from activevertex.protocols._runner import RecordedRun
from activevertex.protocols._stats import mean_err
from scipy import stats


def roundtrip(result):
    d = result.to_dict()
    again = json.loads(json.dumps(d, allow_nan=False))
    assert again == d
    return again


def plotted(ax):
    # single-panel plots return the Axes they drew on (activevertex.protocols._base.Result)
    assert isinstance(ax, matplotlib.axes.Axes) and ax.has_data()
    plt.close(ax.figure)


def test_ensemble_mean_err_is_the_mean_and_sem_of_the_finite_members():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(7, 4))
    mean, err = mean_err(x)
    np.testing.assert_allclose(mean, x.mean(axis=0), rtol=1e-14)
    np.testing.assert_allclose(err, stats.sem(x, axis=0), rtol=1e-12)
    # A failed member (NaN or inf) is left out of its column only.
    y = x.copy()
    y[2, 1], y[5, 3] = np.nan, np.inf
    mean, err = mean_err(y)
    np.testing.assert_allclose(mean[1], np.delete(x[:, 1], 2).mean(), rtol=1e-14)
    np.testing.assert_allclose(err[3], stats.sem(np.delete(x[:, 3], 5)), rtol=1e-12)
    np.testing.assert_allclose(mean[[0, 2]], x.mean(axis=0)[[0, 2]], rtol=1e-14)
    # Along another axis; one member gives no error, none gives no mean.
    mean, err = mean_err(x.T, axis=1)
    np.testing.assert_allclose(err, stats.sem(x, axis=0), rtol=1e-12)
    mean, err = mean_err(np.array([[1.0, np.nan], [np.nan, np.nan]]))
    assert mean[0] == 1.0 and np.isnan(err[0]) and np.isnan(mean[1]) and np.isnan(err[1])


@pytest.fixture(scope="module")
def rounding():
    return explant.rounding(motilities=(0.02, 0.002), n_cells=20, duration=20.0, interval=5.0, members=2)


@pytest.fixture(scope="module")
def bulk():
    return explant.record_bulk(motilities=(0.03, 0.004), n_cells=16, duration=30.0, age_time=2.0, members=2)


def test_bulging_structure_contraction_and_gradient():
    r = explant.bulging(n_cells=24, aspect=3.0, duration=20.0, interval=5.0, members=2, stretch=1.2)
    assert r.time.tolist() == [0.0, 5.0, 10.0, 15.0, 20.0]
    for name in ("length", "width_posterior", "width_anterior"):
        assert getattr(r, name).shape == r.time.shape and getattr(r, name + "_err").shape == r.time.shape
    assert np.isfinite([r.length_ratio, r.length_ratio_err, r.width_ratio, r.width_ratio_err]).all()
    assert r.rotation.shape == r.time.shape and r.rotation[0] == 0.0
    # posterior (low x) is the motile end, decaying e^2-fold with the default decay length L0/2
    assert r.motility_posterior > 5 * r.motility_anterior
    first, last = r.snapshots
    assert first.time == 0.0 and last.time == pytest.approx(20.0)
    x = np.array([first.vertices[c, 0].mean() for c in first.cells])
    assert np.corrcoef(x, np.log(first.motility))[0, 1] < -0.95  # decays along +x

    def area(s):
        def shoelace(p):
            return 0.5 * abs(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))

        return sum(shoelace(s.vertices[c]) for c in s.cells)

    assert area(last) < 0.95 * area(first)  # started stretched: it contracts
    d = roundtrip(r)
    assert {"length_ratio", "width_ratio", "length_ratio_err", "width_ratio_err", "runs"} <= d.keys()
    assert "snapshots" in r.to_dict(snapshots=True)
    plotted(r.plot())


def test_rounding_structure_and_more_t1_at_higher_motility(rounding):
    r = rounding
    assert r.motility.tolist() == [0.002, 0.02]  # sorted ascending
    assert r.circularity.shape == r.circularity_err.shape == (2, 5) == r.t1.shape
    assert np.all((r.circularity > 0) & (r.circularity <= 1))
    np.testing.assert_allclose(r.circularity[:, 0], r.circularity[0, 0])  # same initial explant
    assert len(r.time_to_0_9) == len(r.time_to_0_9_err) == 2
    assert np.all(np.diff(r.t1, axis=1) >= 0) and np.all(r.t1[:, 0] == 0)
    assert r.t1[1, -1] > 3 * r.t1[0, -1]  # T1s grow steeply with motility
    t1 = explant.t1_counts(rounding_result=r)
    np.testing.assert_array_equal(t1.count_final, r.t1[:, -1])
    assert [run["t1"] for run in r.runs if run["motility"] == 0.02] and all(
        run["stopped_at"] is None for run in r.runs
    )
    d = roundtrip(r)
    assert len(d["circularity"]) == 2 and len(d["circularity"][0]) == 5 and "time_to_0.9" in d
    roundtrip(t1)
    plotted(r.plot())
    plotted(r.plot_snapshots())
    plotted(t1.plot())


def test_rounding_is_reproducible():
    kw = {"motilities": (0.01,), "n_cells": 12, "duration": 5.0, "interval": 2.5, "members": 1}
    a, b = explant.rounding(**kw), explant.rounding(**kw)
    np.testing.assert_array_equal(a.circularity, b.circularity)
    np.testing.assert_array_equal(a.t1, b.t1)


def test_rounding_is_the_same_on_worker_processes():
    """The members run as tasks seeded by their motility index and seed: two worker processes
    give the bitwise-same result (circularity, T1 counts, run logs, snapshots) as in process."""
    kw = {"motilities": (0.01, 0.02), "n_cells": 12, "duration": 5.0, "interval": 2.5, "members": 2}
    one, two = explant.rounding(**kw), explant.rounding(workers=2, **kw)
    assert json.dumps(one.to_dict()) == json.dumps(two.to_dict())
    np.testing.assert_array_equal(one.circularity, two.circularity)
    np.testing.assert_array_equal(one.t1, two.t1)
    assert [s.vertices.tobytes() for s in one.snapshots] == [s.vertices.tobytes() for s in two.snapshots]


def test_overlap_decays_faster_at_higher_motility(bulk):
    o = explant.overlap(recording=bulk)
    assert o.motility.tolist() == [0.004, 0.03]
    assert o.Q.shape == o.Q_err.shape == o.msd.shape == (2, 31) and o.lag[-1] == 30.0
    np.testing.assert_allclose(o.Q[:, 0], 1.0)
    assert np.all(o.Q <= 1.0 + 1e-12) and np.all(o.msd[:, 0] == 0)
    assert o.Q[1, -1] < o.Q[0, -1] and o.msd[1, -1] > 2 * o.msd[0, -1]
    assert o.tau_alpha.shape == (2,)
    assert np.isnan(o.tau_alpha[0]) or o.tau_alpha[0] > o.tau_alpha[1]  # NaN: longer than the record
    roundtrip(o)
    plotted(o.plot())
    plotted(o.plot_tau())


def test_green_kubo_structure(bulk):
    g = explant.green_kubo(recording=bulk)
    assert g.motility.tolist() == [0.004, 0.03]
    assert np.all(g.viscosity > 0) and np.all(np.isfinite(g.viscosity_err))
    assert set(g.cutoff_rule) <= {"auto", "quarter-record"} and np.all(g.cutoff_time > 0)
    assert g.acf.shape == (2, g.lag.size) and np.allclose(g.acf[:, 0], 1.0)
    roundtrip(g)
    plotted(g.plot())


def test_bulk_recording_tracks_cells_by_id(bulk):
    assert len(bulk.positions) == 2 and bulk.positions[0].shape == (2, 31, 16, 2)
    assert bulk.stress_xy[0].shape == (2, 150) and np.isfinite(bulk.stress_xy[0]).all()
    assert bulk.area == pytest.approx(16.0)
    step = np.linalg.norm(np.diff(bulk.positions[1], axis=1), axis=-1)
    assert np.nanmax(step) < 2.0  # unwrapped: no jumps by a box length
    assert bulk.t1[1].min() > bulk.t1[0].max()


def test_protocol_runs_its_own_recording():
    o = explant.overlap(motilities=(0.02,), n_cells=9, duration=4.0, age_time=0.0, members=1)
    assert o.Q.shape == (1, 5) and np.all(np.isnan(o.tau_alpha_err))  # one member: no error bar


def test_divergence_keeps_what_was_recorded_and_reports_it():
    t = av.Tissue.voronoi(40, seed=1)
    run = RecordedRun(t, av.Model(lam=50.0), motility=0.0, seed=0, retries=2, dt=0.2, threads=1)
    assert run.advance(500) is None
    assert run.log.rewinds == 2 and run.log.stopped_at == 0.0 and "diverged" in run.log.message
    assert run.stopped and run.advance(1) is None and run.time == 0.0
    r = explant.rounding(
        motilities=(0.01,),
        n_cells=20,
        duration=20.0,
        interval=10.0,
        members=1,
        model=av.Model(lam=50.0),
        dt=0.2,
        retries=1,
    )
    assert np.isfinite(r.circularity[0, 0]) and np.isnan(r.circularity[0, 1:]).all()
    assert r.runs[0]["stopped_at"] == 0.0 and r.runs[0]["rewinds"] == 1
    d = roundtrip(r)
    assert d["circularity"][0][1] is None and d["time_to_0.9"] == [None]


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: explant.rounding("huge"), "scale"),
        (lambda: explant.rounding(n_cells=10, duration=5.0, interval=2.5, members=0), "members"),
        (lambda: explant.rounding(n_cells=10, duration=5.0, interval=2.0, members=1), "whole number"),
        (lambda: explant.rounding(motilities=(-0.1,), n_cells=10, duration=5.0, interval=2.5), "motilities"),
        (lambda: explant.record_bulk(motilities=(0.0,), n_cells=9, duration=1.0), "positive"),
    ],
)
def test_bad_arguments_get_clear_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()
