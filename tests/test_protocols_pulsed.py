"""Pulsed patterned forcing (study Fig. 3c,d) and bulk rotation, on tiny tissues."""

import json
import math

import numpy as np
import pytest
from activevertex.protocols import pulsed

TINY = dict(n_cells=64, aspect=0.25, modes=(1, 2, 4), long_mode=1, short_mode=4, cycles=3, recovery_time=10.0,
            members=1, age_time=2.0)


@pytest.fixture(scope="module")
def tiny():
    return pulsed.pulsed_forcing("quick", motility=(0.0, 0.005), **TINY)


def test_shapes_and_json(tiny):
    r = tiny
    assert r.amplitude.shape == (2, 3) and r.amplitude_cycles.shape == (2, 3, 3 + 1 + 1)
    assert np.all(np.diff(r.k0) > 0) and np.allclose(r.k0, 2 * np.pi * np.array([1, 2, 4]) / r.box[1])
    d = r.to_dict(snapshots=True)
    json.dumps(d, allow_nan=False)
    assert len(d["amplitude_vs_motility"]) == 2 and len(d["amplitude_vs_k0"]) == 3
    assert set(r.snapshots) == {"0_0", "0_1", "1_0", "1_1"}


def test_plots_follow_the_rule(tiny):
    # Single panels return their Axes, the row of final tissues its Figure (one panel each).
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    for kind in ("motility", "k0", "cycles"):
        assert isinstance(tiny.plot(kind=kind), Axes)
    fig = tiny.plot_snapshots()
    assert isinstance(fig, Figure) and len(fig.axes) == len(tiny.snapshots) > 0
    with pytest.raises(ValueError, match="plot_snapshots"):
        tiny.plot(kind="snapshots")
    import matplotlib.pyplot as plt

    plt.close("all")


def test_forced_mode_dominates_control_and_accumulates(tiny):
    r = tiny
    # without noise the control only relaxes mechanically; the forced mode grows cycle by cycle
    assert r.amplitude_end[0, 0] > 3 * r.control[0, 0]
    grow = r.amplitude_cycles[0, 0, : r.n_forced + 1]
    assert np.all(np.diff(grow) > 0)
    # a free vertex would drift f0 τ_on per pulse; friction theory bounds the drift from above
    assert grow[-1] < r.n_forced * pulsed.F0 * pulsed.TAU_ON
    # longer wavelengths deform more
    assert np.all(np.diff(r.amplitude_end[0]) < 0)
    assert r.amplitude[1, 0] > 2 * r.control[1, 0]


def test_friction_theory_fit_reproduces_the_k_dependence(tiny):
    r = tiny
    assert np.all(np.isfinite(r.viscosity_fit)) and np.all(r.viscosity_fit > 0)
    rel = np.abs(np.log(r.fit_end[1] / r.amplitude_end[1]))
    assert np.all(rel < 0.7)  # one parameter for three wavelengths, within a factor 2
    assert r.theory_exponent == pytest.approx(2.0, abs=1e-9)
    assert np.all(r.theory_exponent_friction < 2.0)


def test_deterministic_and_independent_of_workers():
    kw = dict(TINY, cycles=1, recovery_time=0.0)
    a = pulsed.pulsed_forcing("quick", motility=(0.01,), **kw)
    b = pulsed.pulsed_forcing("quick", motility=(0.01,), workers=2, **kw)
    np.testing.assert_array_equal(a.amplitude_cycles, b.amplitude_cycles)
    np.testing.assert_array_equal(a.control, b.control)


def test_tracker_unwraps_across_the_periodic_box():
    t = pulsed.pulsed_tissue(36, 1.0, seed=2)
    lx, ly, _ = t.box
    tr = pulsed._Tracker(t)
    step = np.array([0.3 * lx, -0.2 * ly])
    v = t.vertices
    for k in range(1, 5):  # four moves of less than half a box each: 1.2 Lx, -0.8 Ly in all
        moved = v + k * step
        moved[:, 0] %= lx
        moved[:, 1] %= ly
        pos = tr.update(t.with_positions(moved))
    np.testing.assert_allclose(pos - tr.ref, np.broadcast_to(4 * step, pos.shape), atol=1e-9)


def test_bulk_rotation_runs_and_reports():
    r = pulsed.bulk_rotation((0.0,), n_cells=40, cycles=2, age_time=1.0)
    assert r.angle.shape == (1, 3) and r.angle[0, 0] == 0
    # without noise the control only relaxes; the torque of the force adds a rotation in its own
    # sense, and no more than a rigid body with the same vertices would turn in those cycles
    extra = (r.angle[0, -1] - r.angle_control[0, -1]) * np.sign(r.rigid_angle_per_cycle)
    assert 1e-3 < extra <= 2 * abs(r.rigid_angle_per_cycle)
    assert r.final[0] == pytest.approx(abs(r.angle[0, 2]) - abs(r.angle_control[0, 2]))
    json.dumps(r.to_dict(), allow_nan=False)


@pytest.mark.parametrize("kw, match", [
    (dict(motility=(-0.1,)), "motility"),
    (dict(modes=(4,)), "modes"),
    (dict(modes=(2, 8)), "long_mode"),
    (dict(cycles=0), "cycles"),
    (dict(tau_on=0.0), "tau_on"),
    (dict(interval=3.0), "interval"),
    (dict(recovery_time=5.0), "recovery_time"),
    (dict(f0=math.nan), "f0"),
    (dict(viscosity=[1.0, 2.0]), "viscosity"),
])
def test_bad_arguments(kw, match):
    args = dict(motility=(0.0,), n_cells=64, aspect=0.25, cycles=1, recovery_time=0.0, age_time=0.1)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        pulsed.pulsed_forcing("quick", **args)


def test_unknown_scale():
    with pytest.raises(ValueError, match="scale"):
        pulsed.pulsed_forcing("huge")
