"""The explicit step's stability limit 2η/λ_max, and the error an unstable explicit run stops with."""

import activevertex as av
import numpy as np
import pytest


def _stiff_tissue():
    """A jittered periodic 4 × 4 honeycomb under a stiff model (β = 0.5, γ = −3.5)."""
    t = av.Tissue.hexagonal(4, 4, periodic=True)
    v = t.vertices + np.random.default_rng(0).uniform(-0.08, 0.08, t.vertices.shape)
    return av.Tissue.from_arrays(v, t.cells, box=t.box), av.Model(lam=1, A0=1, beta=0.5, gamma=-3.5)


def test_an_unstable_explicit_step_stops_with_a_stable_dt_named():
    # Euler at dt = 0.5 for 60 time units once sub-stepped its way to a state of higher energy
    # without a word; implicit Euler at the same dt relaxes it.
    t, m = _stiff_tissue()
    sim = av.Simulation(t, m, dt=0.5, motility=0.0, t1_length=0.0, seed=0)
    with pytest.raises(av.SimulationDivergedError, match=r"explicit step is unstable: dt = 0\.5 exceeds the "
                       r"stability limit .* Use dt ≤ 0\.\d+, or integrator=\"implicit\"") as info:
        sim.run(60.0)
    assert info.value.step == sim.step > 0 and info.value.cell is None
    implicit = av.Simulation(t, m, dt=0.5, motility=0.0, t1_length=0.0, integrator="implicit")
    implicit.run(60.0)
    assert np.abs(m.forces(implicit.tissue)).max() < 1e-6
    # The step it names is stable: the energy only falls.
    limit = av.Simulation(t, m, dt=0.5, motility=0.0, t1_length=0.0).explicit_step_limit()
    safe = av.Simulation(t, m, dt=0.8 * limit, motility=0.0, t1_length=0.0)
    energies = [m.energy(t)]
    for _ in range(50):
        safe.run_steps(4)
        energies.append(m.energy(safe.tissue))
    assert np.all(np.diff(energies) <= 1e-12)


def test_the_limit_separates_stable_from_unstable_steps():
    # From the relaxed state: below the limit Euler keeps relaxing; 30 % above it, the stiffest
    # mode grows until the run stops.
    t, m = _stiff_tissue()
    relaxed = av.Simulation(t, m, dt=0.05, motility=0.0, t1_length=0.0, integrator="implicit")
    relaxed.run(20.0)
    t = relaxed.tissue
    limit = av.Simulation(t, m, dt=0.01, motility=0.0, t1_length=0.0).explicit_step_limit()
    assert 0.1 < limit < 0.2
    below = av.Simulation(t, m, dt=0.9 * limit, motility=0.0, t1_length=0.0)
    below.run_steps(100)
    assert m.energy(below.tissue) <= m.energy(t) and below.counters["substeps"] == 0
    above = av.Simulation(t, m, dt=1.3 * limit, motility=0.0, t1_length=0.0)
    with pytest.raises(av.SimulationDivergedError, match="explicit step is unstable"):
        above.run_steps(200)


def test_the_study_step_is_far_below_the_limit():
    sim = av.Simulation(av.Tissue.hexagonal(8, 8, periodic=True), av.Model(beta=0.1, gamma=-0.74), dt=2.5e-3)
    assert sim.explicit_step_limit() > 50 * sim.dt
    assert sim.stiffness() > 0
