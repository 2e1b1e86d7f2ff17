"""Integrators: the implicit (backward Euler) step against Euler and Heun; Leimkuhler–Matthews."""

import activevertex as av
import numpy as np
import pytest
from activevertex.exceptions import SimulationDivergedError


def final_vertices(t0, model, dt, integrator, duration, **kw):
    s = av.Simulation(t0, model, dt=dt, motility=0.0, integrator=integrator, t1_length=0.0, t2_area=0.0, **kw)
    s.run(duration)
    return s.tissue.vertices


def jittered_honeycomb(n=6, amount=0.1, seed=3):
    t = av.Tissue.hexagonal(n, n, periodic=True)
    rng = np.random.default_rng(seed)
    return t.with_positions(t.vertices + rng.uniform(-amount, amount, t.vertices.shape))


def test_implicit_matches_euler_to_first_order(disordered_free):
    """Deterministic relaxation: implicit and Euler errors against a fine Heun reference halve
    with dt, and implicit − Euler is O(dt) (the two first-order errors have opposite signs)."""
    t0, model, duration = disordered_free, av.Model(), 0.2
    ref = final_vertices(t0, model, 1.25e-4 / 4, "heun", duration)
    err, diff = {}, {}
    for dt in (5e-3, 2.5e-3):
        imp = final_vertices(t0, model, dt, "implicit", duration)
        eul = final_vertices(t0, model, dt, "euler", duration)
        err[dt] = np.abs(imp - ref).max()
        diff[dt] = np.abs(imp - eul).max()
        assert 0.5 < err[dt] / np.abs(eul - ref).max() < 2.0
    assert np.log2(err[5e-3] / err[2.5e-3]) == pytest.approx(1.0, abs=0.2)
    assert np.log2(diff[5e-3] / diff[2.5e-3]) == pytest.approx(1.0, abs=0.2)
    assert diff[2.5e-3] > 1e-8  # they are different schemes


def test_implicit_same_seed_bitwise_identical_for_1_and_2_threads():
    t0 = av.Tissue.voronoi(400, periodic=True, seed=2)  # more cells and vertices than one chunk
    runs = []
    for threads in (1, 2):
        s = av.Simulation(t0, av.Model(), motility=0.01, seed=7, integrator="implicit", threads=threads)
        s.run_steps(80)
        runs.append((s.tissue.vertices, s.tissue.vertex_ids, s.counters))
    (v1, i1, c1), (v2, i2, c2) = runs
    assert np.array_equal(i1, i2) and c1 == c2
    assert v1.tobytes() == v2.tobytes()
    assert c1["newton_iterations"] > 0 and c1["linear_iterations"] > 0


def test_implicit_uses_the_euler_noise():
    """With negligible forces backward and forward Euler coincide: the same seed gives the
    same noisy trajectory to rounding; another seed a different one."""
    t0 = av.Tissue.hexagonal(8, 8, periodic=True)
    model = av.Model(lam=1e-9, beta=0.0, gamma=0.0)
    out = {}
    for integrator, seed in (("euler", 3), ("implicit", 3), ("implicit", 4)):
        s = av.Simulation(t0, model, motility=1e-4, seed=seed, integrator=integrator, t1_length=0.0, t2_area=0.0)
        s.run_steps(100)
        out[integrator, seed] = s.tissue.vertices
    assert np.abs(out["euler", 3] - out["implicit", 3]).max() < 1e-12
    assert np.abs(out["implicit", 4] - out["implicit", 3]).max() > 1e-3


def test_implicit_energy_non_increasing_without_noise_at_large_dt(disordered_free):
    # 40 × the default step; 12 steps, before an edge shrinks below 0.01 (T1 is off here;
    # near a vanishing edge the energy is not smooth and Newton needs sub-steps).
    dt = 0.1
    sim = av.Simulation(disordered_free, av.Model(), dt=dt, motility=0.0, integrator="implicit", t1_length=0.0)
    energies = [sim.energy()]
    for _ in range(12):
        sim.run_steps(1)
        energies.append(sim.energy())
    e = np.array(energies)
    assert np.all(np.diff(e) <= 1e-12 * np.abs(e[:-1]))
    assert e[-1] < e[0] - 0.1
    assert sim.counters["substeps"] == 0


def test_implicit_stable_where_euler_diverges():
    """A stiff area term (λ = 50): explicit Euler diverges at dt = 0.04 (16 × default), even
    with sub-steps; the implicit step relaxes the tissue to Euler's small-dt state."""
    t0, model, dt = jittered_honeycomb(), av.Model(lam=50.0), 0.04
    euler = av.Simulation(t0, model, dt=dt, integrator="euler", t1_length=0.0, t2_area=0.0)
    with pytest.raises(SimulationDivergedError):
        euler.run(20.0)
    imp = av.Simulation(t0, model, dt=dt, integrator="implicit", t1_length=0.0, t2_area=0.0)
    imp.run(20.0)
    assert imp.counters["substeps"] == 0 and imp.counters["moves_rejected"] == 0
    fine = av.Simulation(t0, model, dt=2.5e-3, integrator="euler", t1_length=0.0, t2_area=0.0)
    fine.run(20.0)
    assert imp.energy() == pytest.approx(fine.energy(), abs=1e-5)


def test_implicit_tolerance_controls_the_solve(disordered_free):
    loose = av.Simulation(disordered_free, av.Model(), integrator="implicit", implicit_tol=1e-4, t1_length=0.0)
    tight = av.Simulation(disordered_free, av.Model(), integrator="implicit", implicit_tol=1e-12, t1_length=0.0)
    for s in (loose, tight):
        s.run(0.25)
    assert loose.counters["linear_iterations"] < tight.counters["linear_iterations"]
    assert np.abs(loose.tissue.vertices - tight.tissue.vertices).max() < 1e-6


def test_implicit_settings_survive_a_checkpoint():
    s = av.Simulation(av.Tissue.hexagonal(4, 4, periodic=True), av.Model(), integrator="implicit", implicit_tol=1e-6,
                      motility=0.01, seed=2)
    s.run_steps(5)
    r = av.Simulation.from_state(s.state())
    assert r.integrator == "implicit" and r.implicit_tol == 1e-6
    assert r.counters["newton_iterations"] == s.counters["newton_iterations"] > 0
    s.run_steps(5)
    r.run_steps(5)
    assert s.tissue.vertices.tobytes() == r.tissue.vertices.tobytes()


def stationary_excess_energy(integrator, dt, motility=1e-3, samples=1500, seed=1):
    """⟨U − U_min⟩ / M of a 16-cell periodic honeycomb (a solid: harmonic at small M), sampled
    every 0.5 time units after 20 of warm-up; returns (mean, standard error of 15 block means)."""
    t0 = av.Tissue.hexagonal(4, 4, periodic=True)
    model = av.Model()
    u_min = av.Simulation(t0, model, motility=0.0, t1_length=0.0).energy()
    s = av.Simulation(t0, model, dt=dt, motility=motility, integrator=integrator, t1_length=0.0, seed=seed)
    s.run(round(20 / dt) * dt)
    every = dt * max(1, round(0.5 / dt))
    e = np.empty(samples)
    for k in range(samples):
        s.run(every)
        e[k] = (s.energy() - u_min) / motility
    blocks = e.reshape(15, -1).mean(axis=1)
    return e.mean(), blocks.std(ddof=1) / np.sqrt(15)


def test_leimkuhler_matthews_samples_the_stationary_energy_without_euler_bias():
    """In a harmonic well Euler's stationary variance is M/k / (1 − h/2) (h = dt k/η): first order
    in dt; Leimkuhler–Matthews' is exactly M/k. At dt = 0.2 (80× the default, near Euler's
    stability limit) Euler's mean excess energy of a solid honeycomb is far above the small-dt
    value, Leimkuhler–Matthews' agrees with it."""
    ref, ref_se = stationary_excess_energy("euler", 0.01)
    lm, lm_se = stationary_excess_energy("leimkuhler_matthews", 0.2)
    eu, eu_se = stationary_excess_energy("euler", 0.2)
    assert abs(lm - ref) < 4 * np.hypot(lm_se, ref_se) + 0.01 * ref, (lm, ref)
    assert eu - ref > 10 * np.hypot(eu_se, ref_se), (eu, ref)


def test_leimkuhler_matthews_msd_is_4_m_over_eta_t_minus_half_a_step():
    """The noise (ξ_n + ξ_{n+1})/2 sums over n steps to ξ_0/2 + ξ_1 + … + ξ_{n−1} + ξ_n/2, so a
    free vertex has MSD = 4 (M/η)(t − dt/2): after 2 steps 3/4 of Euler's 4 (M/η) t."""
    t0 = av.Tissue.hexagonal(32, 32, periodic=True)
    model = av.Model(lam=1e-9, beta=0.0, gamma=0.0)
    m, dt = 2e-4, 2.5e-3
    box = np.array(t0.box[:2])
    for steps in (1, 2, 8):
        msd = {}
        for integ in ("euler", "leimkuhler_matthews"):
            sim = av.Simulation(t0, model, dt=dt, motility=m, integrator=integ, t1_length=0.0, t2_area=0.0, seed=11)
            sim.run(steps * dt)
            d = sim.tissue.vertices - t0.vertices
            d -= np.round(d / box) * box
            msd[integ] = np.mean(np.sum(d**2, axis=1))
        # 2048 vertices: relative standard error of the mean ≈ 2.2 %.
        assert msd["euler"] == pytest.approx(4 * m * steps * dt, rel=0.08)
        assert msd["leimkuhler_matthews"] == pytest.approx(4 * m * (steps - 0.5) * dt, rel=0.08)


def test_leimkuhler_matthews_without_noise_is_euler(disordered_free):
    model = av.Model()
    eu = final_vertices(disordered_free, model, 0.01, "euler", 1.0)
    lm = final_vertices(disordered_free, model, 0.01, "leimkuhler_matthews", 1.0)
    assert np.array_equal(eu, lm)
