"""Tracked, unwrapped centroids by cell id (activevertex.tracking)."""

import activevertex as av
import activevertex.io as avio
import numpy as np
import pytest
from activevertex import analysis, tracking
from activevertex.protocols import pulsed


def translated(t, steps):
    """``t`` moved rigidly by each cumulative step (the engine wraps the positions)."""
    v = t.vertices
    return [t.with_positions(v + s) for s in np.cumsum(steps, axis=0)]


@pytest.mark.parametrize("tilt", [0.0, 1.1])
def test_a_translation_past_the_box_edge_is_a_straight_line(disordered_periodic, tilt):
    lx, ly, _ = disordered_periodic.box
    t = disordered_periodic.with_box((lx, ly, tilt))
    step = np.array([0.3 * lx, -0.35 * ly])
    frames = [t, *translated(t, [step] * 6)]  # 1.8 Lx and -2.1 Ly in all: wraps several times
    wrapped = np.array([f.centroids() for f in frames])
    assert np.abs(np.diff(wrapped, axis=0)).max() > 0.5 * min(lx, ly)  # the raw centroids jump
    tr = tracking.track_centroids(frames, times=np.arange(7) * 0.5)
    np.testing.assert_array_equal(tr.ids, t.cell_ids)
    np.testing.assert_array_equal(tr.positions[0], t.centroids())
    want = np.arange(7)[:, None, None] * step
    np.testing.assert_allclose(tr.displacements(), np.broadcast_to(want, tr.positions.shape), atol=1e-9)
    msd = analysis.mean_square_displacement(tr.positions)  # ballistic: |k step|^2 at lag k
    np.testing.assert_allclose(msd, np.arange(7) ** 2 * np.sum(step**2), rtol=1e-9)


def test_read_tracks_from_a_trajectory_file(tmp_path, disordered_periodic):
    t = disordered_periodic
    lx, ly, _ = t.box
    step = np.array([0.27 * lx, 0.31 * ly])
    path = tmp_path / "run.h5"
    with avio.TrajectoryWriter(path) as w:
        for k, f in enumerate([t, *translated(t, [step] * 5)]):
            w.append(f, time=2.0 * k)
    tr = tracking.read_tracks(path)
    assert avio.read_tracks is tracking.read_tracks  # also beside read_trajectory
    np.testing.assert_array_equal(tr.times, 2.0 * np.arange(6))
    assert tr.positions.shape == (6, t.n_cells, 2)
    np.testing.assert_allclose(tr.displacements()[-1], np.broadcast_to(5 * step, (t.n_cells, 2)), atol=1e-9)
    # a chosen subset, and an id the tissue does not have, which stays NaN
    some = tracking.read_tracks(path, ids=[int(t.cell_ids[3]), 10**6])
    np.testing.assert_array_equal(some.positions[:, 0], tr.positions[:, 3])
    assert np.isnan(some.positions[:, 1]).all()
    with pytest.raises(FileNotFoundError):
        tracking.read_tracks(tmp_path / "missing.h5")


def test_tracks_follow_a_run_and_match_the_protocol_tracker(tmp_path):
    sim = av.Simulation(pulsed.pulsed_tissue(36, 1.0, seed=2), av.Model(), motility=0.02, seed=3)
    path = tmp_path / "run.h5"
    tr = pulsed._Tracker(sim.tissue)
    by_hand = [tr.pos.copy()]
    with avio.TrajectoryWriter(path, sim) as w:
        w.append(sim)
        for _ in range(4):
            sim.run(0.5)
            w.append(sim)
            by_hand.append(tr.update(sim.tissue).copy())
    tracks = tracking.read_tracks(path)
    np.testing.assert_array_equal(tracks.positions, np.array(by_hand))  # one tracker, bitwise
    assert isinstance(tr, tracking.CentroidTracker)


def test_tracks_dataframe_is_long():
    pytest.importorskip("pandas")
    t = av.Tissue.hexagonal(4, 4, periodic=True)
    tr = tracking.track_centroids([t, t])
    df = tr.to_dataframe()
    assert list(df.columns) == ["frame", "time", "id", "x", "y"] and len(df) == 2 * t.n_cells
    np.testing.assert_array_equal(df[["x", "y"]].to_numpy()[: t.n_cells], t.centroids())


def test_bad_input():
    with pytest.raises(ValueError, match="frames is empty"):
        tracking.track_centroids([])
    t = av.Tissue.hexagonal(3, 3)
    with pytest.raises(ValueError, match="one time per frame"):
        tracking.track_centroids([t, t], times=[0.0])
    with pytest.raises(TypeError, match="tissue must be a Tissue"):
        tracking.CentroidTracker(t.vertices)
