"""Physics of the core: forces, stress, noise, dissipation."""

import activevertex as av
import numpy as np
import pytest
from activevertex import testing


@pytest.mark.parametrize("model", [av.Model(), av.Model(lam=2.0, A0=1.2, beta=0.3, gamma=-0.5)])
def test_forces_are_minus_energy_gradient(disordered_free, disordered_periodic, model):
    for t in (disordered_free, disordered_periodic):
        err = testing.check_forces(t, model, atol=1e-6)
        assert err < 1e-6
        # Independent NumPy energy agrees with the engine's.
        assert testing.energy(t, model) == pytest.approx(model.energy(t), rel=1e-12)


def test_boundary_tension_forces_and_stress(disordered_free):
    m = av.Model(boundary_tension=0.3)
    testing.check_forces(disordered_free, m, atol=1e-6)
    testing.check_stress(disordered_free, m, atol=1e-7)
    assert m.energy(disordered_free) > av.Model().energy(disordered_free)
    a = disordered_free.areas()
    np.testing.assert_allclose((m.cell_stresses(disordered_free) * a[:, None, None]).sum(0) / a.sum(),
                               m.stress(disordered_free), atol=1e-12)
    # The engine's step uses the same forces: one deterministic Euler step moves by dt F / η.
    sim = av.Simulation(disordered_free, m, dt=1e-3, motility=0.0, t1_length=0.0, t2_area=0.0)
    sim.run_steps(1)
    np.testing.assert_allclose(sim.tissue.vertices - disordered_free.vertices, 1e-3 * m.forces(disordered_free),
                               atol=1e-12)


def test_forces_in_a_sheared_box(disordered_periodic):
    lx, ly, _ = disordered_periodic.box
    t = disordered_periodic.with_box((lx, ly, 0.3 * lx), affine=True)
    testing.check_forces(t, av.Model())
    testing.check_stress(t, av.Model())
    assert np.isclose(t.areas().sum(), lx * ly)


def test_stress_is_affine_strain_derivative(disordered_free, disordered_periodic):
    for t in (disordered_free, disordered_periodic):
        m = av.Model()
        testing.check_stress(t, m, atol=1e-7)
        # Area-weighted cell stresses sum to the tissue stress.
        a = t.areas()
        area = t.box[0] * t.box[1] if t.periodic else a.sum()
        np.testing.assert_allclose((m.cell_stresses(t) * a[:, None, None]).sum(0) / area, m.stress(t), atol=1e-12)
        np.testing.assert_allclose(m.stress(t), m.stress(t).T, atol=1e-12)


def test_net_force_vanishes(disordered_free):
    f = av.Model().forces(disordered_free)
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-10)


@pytest.mark.parametrize("eta", [1.0, 2.0])
def test_free_vertex_diffusion_msd_is_4_m_over_eta_t(eta):
    """With negligible forces every vertex is a free Brownian particle: MSD = 4 (M/η) t."""
    t0 = av.Tissue.hexagonal(32, 32, periodic=True)
    model = av.Model(lam=1e-9, beta=0.0, gamma=0.0, eta=eta)
    m = 2e-4
    sim = av.Simulation(t0, model, motility=m, t1_length=0.0, t2_area=0.0, seed=11)
    box = np.array(t0.box[:2])
    start = t0.vertices
    for duration in [0.5, 0.5]:
        sim.run(duration)
        d = sim.tissue.vertices - start
        d -= np.round(d / box) * box
        msd = np.mean(np.sum(d**2, axis=1))
        expected = 4 * m / eta * sim.time
        # 2048 vertices: relative standard error of the mean sqrt(1/2048) ≈ 2.2 %.
        assert msd == pytest.approx(expected, rel=0.08)


def test_energy_never_increases_without_noise(disordered_free):
    sim = av.Simulation(disordered_free, av.Model(), motility=0.0, t1_length=0.0, seed=0)
    energies = [sim.energy()]
    for _ in range(60):
        sim.run(0.05)
        energies.append(sim.energy())
    e = np.array(energies)
    assert np.all(np.diff(e) <= 1e-12 * np.abs(e[:-1]))
    assert e[-1] < e[0]


def test_heun_is_second_order_and_euler_first_order(disordered_free):
    """Deterministic relaxation: error against a fine reference halves (Euler) or quarters (Heun)."""
    t0 = disordered_free
    model = av.Model()

    def final(dt, integrator):
        s = av.Simulation(t0, model, dt=dt, motility=0.0, integrator=integrator, t1_length=0.0, t2_area=0.0)
        s.run(0.2)
        return s.tissue.vertices

    ref = final(1.25e-4 / 4, "heun")
    for integrator, order in (("euler", 1), ("heun", 2)):
        e1 = np.abs(final(5e-3, integrator) - ref).max()
        e2 = np.abs(final(2.5e-3, integrator) - ref).max()
        assert np.log2(e1 / e2) == pytest.approx(order, abs=0.25)
