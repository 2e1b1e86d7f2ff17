"""Shear rheology protocols: analytic honeycomb moduli, relaxation, oscillatory shear, tiny tissues.

The reference is the regular honeycomb in a periodic box (a solid for p0 < 3.7224), for which
``U = λ(A − A0)² + βP² + γP`` gives, with the cell tension T = 2βP0 + γ (derivation in
``activevertex.protocols.rheology``):

* affine shear modulus   G_aff = (3/8) T P0 / A   (second derivative of the perimeter of a sheared
  regular hexagon: Σ sin⁴θ over its six edges = 9/4);
* relaxed shear modulus  G_rel = (1/4) T P0 / A = (2/3) G_aff   (one vertex sublattice moves to the
  Fermat point of its sheared neighbour triangle: P(ε) = P0 sqrt(1 + ε²/4));
* non-affine relaxation time τ0 = η a / (6T), a = P0/6, so that after a step strain
  σ(t) = ε [G_rel + (G_aff − G_rel) e^{−t/τ0}] and G* is that of a standard linear solid.
"""

import json
import math

import activevertex as av
import numpy as np
import pytest
from activevertex import analysis
from activevertex.protocols import rheology as rh

DEFAULT = av.Model()                          # p0 = 3.7: T = 0.0045, tau0 = 23.1
STIFF = av.Model(beta=0.1, gamma=-0.6445)     # p0 = 3.22: T = 0.1, tau0 = 1.03
OTHER = av.Model(lam=2.0, A0=1.3, beta=0.3, gamma=-1.5)   # λ, A0 must not matter


def honeycomb(nx=4, ny=4):
    return av.Tissue.hexagonal(nx, ny, periodic=True)


def reflected_honeycomb(nx=4, ny=4):
    """The same honeycomb reflected across the diagonal: edges at 90° − θ (other orientation)."""
    t = honeycomb(nx, ny)
    lx, ly, _ = t.box
    v = t.vertices[:, ::-1].copy()
    return av.Tissue.from_arrays(v, [c[::-1] for c in t.cells], box=(ly, lx))


# ---------------------------------------------------------------------------------------------
# analytic moduli of the honeycomb
# ---------------------------------------------------------------------------------------------


def test_honeycomb_moduli_values():
    h = rh.honeycomb_moduli(DEFAULT)
    p0 = math.sqrt(8 * math.sqrt(3))
    t = 2 * 0.1 * p0 - 0.74
    assert h.tension == pytest.approx(t, rel=1e-12)
    assert h.affine == pytest.approx(3 / 8 * t * p0, rel=1e-12)
    assert h.relaxed == pytest.approx(2 / 3 * h.affine, rel=1e-12)
    assert h.tau == pytest.approx(p0 / 6 / (6 * t), rel=1e-12)
    with pytest.raises(ValueError, match="tension"):
        rh.honeycomb_moduli(av.Model(beta=0.1, gamma=-0.76))     # p0 = 3.8 > 3.7224: no tension


@pytest.mark.parametrize("model", [DEFAULT, STIFF, OTHER])
@pytest.mark.parametrize("build", [honeycomb, reflected_honeycomb])
def test_affine_shear_modulus_matches_analytic(model, build):
    t = build()
    lx, ly, tilt = t.box
    h = rh.honeycomb_moduli(model)
    eps = 1e-4
    up = model.stress(t.with_box((lx, ly, tilt + eps * ly)))[0, 1]
    dn = model.stress(t.with_box((lx, ly, tilt - eps * ly)))[0, 1]
    assert model.stress(t)[0, 1] == pytest.approx(0.0, abs=1e-14)
    assert (up - dn) / (2 * eps) == pytest.approx(h.affine, rel=1e-6)


@pytest.mark.parametrize("model", [DEFAULT, STIFF, OTHER])
def test_relaxed_shear_modulus_matches_analytic(model):
    """Relax a sheared honeycomb deterministically; the stress is the exact Fermat-point value."""
    h = rh.honeycomb_moduli(model)
    t = honeycomb()
    lx, ly, _ = t.box
    for eps in (1e-3, 0.1):
        sim = av.Simulation(t.with_box((lx, ly, eps * ly)), model, motility=0.0, t1_length=0.0, t2_area=0.0,
                            threads=1)
        sim.run(round(12 * h.tau / 2.5e-3) * 2.5e-3)
        s = sim.stress()[0, 1]
        assert s == pytest.approx(float(h.relaxed_stress(eps)), rel=2e-5)
        if eps < 0.01:     # ... and its small-strain slope is G_rel = (2/3) G_aff
            assert s / eps == pytest.approx(h.relaxed, rel=1e-4)
        # every vertex is at 120°: the three edges at each vertex sum to zero (unit vectors)
        v, box = sim.tissue.vertices, sim.tissue.box
        cells = sim.tissue.cells
        nb: dict[int, set] = {}
        for c in cells:
            for a, b in zip(c, np.roll(c, -1)):
                nb.setdefault(int(a), set()).add(int(b))
                nb.setdefault(int(b), set()).add(int(a))
        worst = 0.0
        for a, ns in nb.items():
            u = np.zeros(2)
            for b in ns:
                d = v[b] - v[a]
                n2 = np.round(d[1] / box[1])
                d -= (n2 * box[2], n2 * box[1])
                d[0] -= np.round(d[0] / box[0]) * box[0]
                u += d / np.hypot(*d)
            worst = max(worst, float(np.hypot(*u)))
        assert worst < 1e-4


def test_step_relaxation_at_zero_motility_is_the_exact_exponential():
    """Protocol on the honeycomb, M = 0: σ(t) = ε[G_rel + (G_aff − G_rel) e^{−t/τ0}]."""
    h = rh.honeycomb_moduli(STIFF)
    eps = 1e-3
    r = rh.stress_relaxation([0.0], strain=eps, duration=10 * h.tau, members=1, model=STIFF,
                             tissues=[honeycomb()], n_samples=60, interval=0.1, split_time=0.5)
    t, s = r.time, r.stress[0]
    assert s[0] == pytest.approx(h.affine * eps, rel=1e-3)
    np.testing.assert_allclose(s, h.step_response(t, eps), rtol=0, atol=2e-3 * (h.affine - h.relaxed) * eps)
    fit = analysis.fit_stress_relaxation(t, s, model="stretched")
    assert fit.params["beta"] == pytest.approx(1.0, abs=0.01)            # exponential
    assert fit.tau_s == pytest.approx(h.tau, rel=0.01)
    assert fit.residual_stress == pytest.approx(h.relaxed * eps, rel=1e-3)   # plateau = G_rel ε
    assert r.residual_stress[0] == pytest.approx(h.relaxed * eps, rel=1e-3)
    assert r.late_stress[0] == pytest.approx(h.relaxed * eps, rel=1e-3)
    assert math.isnan(r.tau_s[0])        # a solid: σ never falls to σ(0)/e (G_rel/G_aff = 2/3)
    assert r.t1_rate[0] == 0


def test_step_relaxation_default_model_is_slow_and_exponential():
    h = rh.honeycomb_moduli(DEFAULT)
    eps = 1e-3
    r = rh.stress_relaxation(0.0, strain=eps, duration=8 * h.tau, members=1, tissues=[honeycomb()],
                             n_samples=40, interval=1.0)
    np.testing.assert_allclose(r.stress[0], h.step_response(r.time, eps), rtol=0,
                               atol=3e-3 * (h.affine - h.relaxed) * eps)


def test_oscillatory_shear_of_honeycomb_is_a_standard_linear_solid():
    h = rh.honeycomb_moduli(STIFF)
    w = np.array([0.3, 1.0, 3.0]) / h.tau
    r = rh.oscillatory_shear([0.0], w, strain_amplitude=1e-3, members=1, model=STIFF, tissues=[honeycomb()],
                             transient=8 * h.tau, periods=2, linear_check=True, linear_factor=4.0, lowpass=4.0)
    g = h.complex_modulus(r.omega)
    np.testing.assert_allclose(r.storage[0], g.real, rtol=5e-3)
    np.testing.assert_allclose(r.loss[0], g.imag, rtol=1e-2, atol=5e-3 * abs(g).max())
    np.testing.assert_allclose(r.storage_lockin[0], g.real, rtol=1e-2)
    np.testing.assert_allclose(r.loss_lockin[0], g.imag, rtol=2e-2)
    np.testing.assert_allclose(r.storage_filtered[0], g.real, rtol=2e-2)
    assert np.all(r.tan_delta[0] < 1)
    assert math.isnan(r.tau_V[0])          # a solid: no crossover
    assert r.linear["rows"][0]["rel_change"] < 1e-3
    assert np.all(r.noise[0] < 1e-6 * abs(g).max())      # M = 0: the symmetric half is noise-free


@pytest.mark.parametrize("geometry", ["lees_edwards", "clamped"])
def test_imposed_strain_is_exact_every_step(geometry):
    """The engine imposes ε(t) itself: the step is one affine jump held exactly, and the
    oscillation is ε0 sin(ω t) at every step (no staircase)."""
    if geometry == "lees_edwards":
        t = honeycomb()
    else:
        t = rh.prepare_tissue("clamped", 60, seed=3, relax_time=0.0)
    cell = rh.ShearApparatus(t, geometry, STIFF, 1.0, 0.5)
    sim = cell.simulation(t, 0.0, 1, 2.5e-3, 0.0, 1)
    start = cell.impose_step(sim, 0.02)
    sim.run_steps(start)              # box: the first move applies the whole strain
    v = sim.tissue.vertices
    if geometry == "lees_edwards":
        assert sim.tissue.box[2] == pytest.approx(t.box[2] + 0.02 * t.box[1], abs=1e-12)
        lx, ly, tilt = sim.tissue.box     # affine: Δx = ε y, Δy = 0 (up to box images)
        d = v - t.vertices
        d[:, 0] -= 0.02 * t.vertices[:, 1]
        n = np.round(d[:, 1] / ly)
        d -= np.stack([n * tilt, n * ly], axis=1)
        d[:, 0] -= np.round(d[:, 0] / lx) * lx
        np.testing.assert_allclose(d, 0.0, atol=1e-12)   # (M = 0 and no forces at the honeycomb)
    else:
        np.testing.assert_allclose(v[:, 0], t.vertices[:, 0] + 0.02 * (t.vertices[:, 1] - cell.y_mid), atol=1e-12)
    sim.run_steps(7)
    assert sim.imposed_strain == pytest.approx(0.02, abs=1e-15)
    sim = cell.simulation(t, 0.0, 1, 2.5e-3, 0.0, 1)
    w, eps0 = 0.7, 0.01
    cell.impose_oscillation(sim, eps0, w)
    for _ in range(5):
        sim.run_steps(13)
        assert sim.imposed_strain == pytest.approx(eps0 * math.sin(w * sim.time), abs=1e-14)


# ---------------------------------------------------------------------------------------------
# protocols on tiny tissues
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_periodic():
    return [rh.prepare_tissue("lees_edwards", 16, seed=s, relax_time=10.0) for s in (1, 2)]


def test_stress_relaxation_tiny_periodic(tiny_periodic):
    r = rh.stress_relaxation([0.01, 0.002], strain=0.1, duration=20.0, members=2, n_samples=20, age_time=2.0,
                             tissues=tiny_periodic, split_time=3.0)
    assert r.motility.tolist() == [0.002, 0.01]            # ascending
    assert r.stress.shape == (2, r.time.size) == r.stress_err.shape
    assert r.time[0] == 0 and np.all(np.diff(r.time) > 0)
    assert np.all(np.isfinite(r.stress))
    assert np.all(r.stress[:, 0] > 0)                        # positive strain → positive stress
    assert r.members == (2, 2)
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert set(d) >= {"motility", "tau_s", "tau_s_err", "residual_stress", "residual_stress_err"}
    import matplotlib

    matplotlib.use("Agg")
    for kind in ("curves", "tau_s", "residual"):
        r.plot(kind=kind)
    with pytest.raises(ValueError, match="kind"):
        r.plot(kind="nope")


def test_stress_relaxation_clamped_free_rectangle():
    t = rh.prepare_tissue("clamped", 60, seed=3, relax_time=10.0)
    r = rh.stress_relaxation(0.003, strain=0.1, duration=10.0, members=1, n_samples=12, age_time=2.0,
                             geometry="clamped", tissues=[t], split_time=2.0)
    assert r.geometry == "clamped" and np.isfinite(r.stress).all()
    assert r.stress[0, 0] > 0
    # clamped vertices did not move relative to the imposed affine map: rerun and check directly
    cell = rh.ShearApparatus(t, "clamped", av.Model(), 1.0, 0.5)
    assert cell.clamped.size > 0 and cell.n_bulk >= 3
    sim = cell.simulation(t, 0.003, 5, 2.5e-3, 0.04, 1)
    ids = t.vertex_ids
    before = t.vertices[np.isin(ids, cell.clamped)]
    assert cell.impose_step(sim, 0.1) == 0          # the affine jump is applied now
    sim.run(2.0)
    now = sim.tissue
    after = now.vertices[np.isin(now.vertex_ids, cell.clamped)]
    expect = before.copy()
    expect[:, 0] += 0.1 * (before[:, 1] - cell.y_mid)
    np.testing.assert_allclose(after, expect, atol=1e-12)


def test_oscillatory_shear_tiny(tiny_periodic):
    r = rh.oscillatory_shear([0.005], [0.5, 2.0], strain_amplitude=0.05, members=2, transient=2.0, periods=1,
                             age_time=2.0, tissues=tiny_periodic, linear_check=True)
    assert r.storage.shape == (1, 2) == r.loss.shape == r.storage_err.shape
    assert np.all(np.isfinite(r.storage)) and np.all(np.isfinite(r.loss))
    assert np.all(np.diff(r.omega) > 0)
    assert r.params["samples_per_period"][0] >= 40
    assert r.linear is not None and len(r.linear["rows"]) == 1
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert len(d["storage"]) == 1 and len(d["storage"][0]) == 2
    import matplotlib

    matplotlib.use("Agg")
    for kind in ("moduli", "tan_delta", "tau_V"):
        r.plot(kind=kind)


def test_oscillatory_shear_is_the_same_on_worker_processes(tiny_periodic):
    """The motilities run as tasks seeded by their index: two worker processes give the
    bitwise-same sweep (and linear check) as one."""
    kw = dict(strain_amplitude=0.05, members=[1, 2], transient=2.0, periods=1, age_time=2.0,
              tissues=tiny_periodic, linear_motility=[0.01])
    one = rh.oscillatory_shear([0.005, 0.01], [0.5, 2.0], workers=1, **kw)
    two = rh.oscillatory_shear([0.005, 0.01], [0.5, 2.0], workers=2, **kw)
    assert json.dumps(one.to_dict()) == json.dumps(two.to_dict())
    assert np.array_equal(one.member_storage, two.member_storage, equal_nan=True)
    assert [row["motility"] for row in two.linear["rows"]] == [0.01]


def test_min_omega_skips_low_frequencies_of_one_motility(tiny_periodic):
    """Frequencies below a motility's min_omega are not run (NaN); the others are bitwise the
    runs of the full sweep (seeds depend on motility and member only)."""
    kw = dict(strain_amplitude=0.05, members=1, transient=2.0, periods=1, age_time=2.0, tissues=tiny_periodic,
              linear_check=False)
    full = rh.oscillatory_shear([0.005, 0.01], [0.5, 1.0, 2.0], **kw)
    part = rh.oscillatory_shear([0.005, 0.01], [0.5, 1.0, 2.0], min_omega=[0.5, 1.0], **kw)
    assert np.all(np.isnan(part.storage[1, :1])) and np.all(np.isfinite(part.storage[1, 1:]))
    np.testing.assert_array_equal(part.storage[:, 1:], full.storage[:, 1:])
    np.testing.assert_array_equal(part.loss[0], full.loss[0])
    with pytest.raises(ValueError, match="min_omega"):
        rh.oscillatory_shear([0.005, 0.01], [0.5, 1.0], min_omega=[0.5], **kw)
    with pytest.raises(ValueError, match="min_omega"):
        rh.oscillatory_shear([0.005], [0.5, 1.0], min_omega=3.0, **kw)


def test_crossover_uses_the_swept_frequencies_only():
    w = np.array([0.1, 0.2, 0.4, 0.8])
    g1, g2 = np.array([np.nan, 1.0, 2.0, 4.0]), np.array([np.nan, 2.0, 1.5, 1.0])
    wc = analysis.sweep_crossover(w, g1, g2)
    assert 0.2 < wc < 0.4
    assert np.isnan(analysis.sweep_crossover(w, np.array([1.0, np.nan, 2.0, 4.0]), np.array([2.0, 1.0, 1.5, 1.0])))


def test_bad_input_is_rejected(tiny_periodic):
    with pytest.raises(ValueError, match="geometry"):
        rh.stress_relaxation(0.0, geometry="box")
    with pytest.raises(ValueError, match="periodic"):
        rh.stress_relaxation(0.0, geometry="lees_edwards", members=1,
                             tissues=[rh.prepare_tissue("clamped", 40, relax_time=0)])
    with pytest.raises(ValueError, match="free"):
        rh.stress_relaxation(0.0, geometry="clamped", members=1, tissues=tiny_periodic, duration=1.0)
    with pytest.raises(ValueError, match="motility"):
        rh.stress_relaxation(-0.1, tissues=tiny_periodic)
    with pytest.raises(ValueError, match="strain"):
        rh.stress_relaxation(0.0, strain=0.0, tissues=tiny_periodic)
    with pytest.raises(ValueError, match="members"):
        rh.stress_relaxation([0.0, 0.001], members=[1], tissues=tiny_periodic)
    with pytest.raises(ValueError, match="omega"):
        rh.oscillatory_shear(0.0, [0.1, -1.0], tissues=tiny_periodic)
    with pytest.raises(ValueError, match="strain_amplitude"):
        rh.oscillatory_shear(0.0, 0.1, strain_amplitude=float("nan"), tissues=tiny_periodic)
    with pytest.raises(ValueError, match="lowpass"):
        rh.oscillatory_shear(0.0, 0.1, lowpass=0.5, tissues=tiny_periodic)
    with pytest.raises(ValueError, match="tissues"):
        rh.stress_relaxation(0.0, members=3, tissues=tiny_periodic)


def test_crossover_bootstrap_on_a_maxwell_fluid():
    """The τ_V machinery on synthetic Maxwell moduli: τ_V = τ, and the bootstrap error is sane."""
    tau, g = 20.0, 0.05
    w = np.geomspace(0.005, 0.5, 7)
    x = w * tau
    g1 = (g * x**2 / (1 + x**2))[None, :]
    g2 = (g * x / (1 + x**2))[None, :]
    err = np.full_like(g1, 1e-4)
    e, frac = analysis.crossover_bootstrap(w, g1, g2, err, err, seed=1)
    assert 1 / analysis.crossover_frequency(w, g1[0], g2[0]) == pytest.approx(tau, rel=0.02)
    assert frac[0] == 1.0 and 0 < e[0] < 0.05 * tau
    # noise at the lowest frequency adds a spurious crossing pair: "last" keeps the real one
    g1n, g2n = g1[0].copy(), g2[0].copy()
    g1n[0] = 1.5 * g2n[0]
    assert analysis.sweep_crossover(w, g1n, g2n, "last") == pytest.approx(1 / tau, rel=0.02)
    assert analysis.sweep_crossover(w, g1n, g2n, "first") < w[1]


def test_motility_relaxes_the_stress_that_zero_motility_keeps():
    """Same tissues, same step: at M = 0 the stress plateaus at the relaxed elastic value; at
    M = 0.01 rearrangements relax most of it within 100 time units."""
    tissues = [rh.prepare_tissue("lees_edwards", 64, seed=s, relax_time=20.0) for s in (4, 5, 6)]
    r = rh.stress_relaxation([0.0, 0.01], strain=0.1, duration=150.0, members=3, n_samples=30, age_time=10.0,
                             tissues=tissues, late_window=0.5)
    solid, fluid = r.late_stress
    assert solid > 0.3 * r.stress[0, 0]           # elastic plateau G_rel/G_aff ~ 0.5
    assert fluid < 0.5 * solid
    assert r.t1_rate[1] > 100 * r.t1_rate[0]      # (a few strain-induced T1s even at M = 0)


def test_oscillatory_shear_clamped_geometry_runs():
    t = rh.prepare_tissue("clamped", 60, seed=3, relax_time=5.0)
    r = rh.oscillatory_shear(0.0, 1.0, strain_amplitude=0.02, members=1, transient=2.0, periods=1, age_time=0.0,
                             geometry="clamped", tissues=[t], linear_check=False, lowpass=None)
    assert r.geometry == "clamped"
    assert r.storage[0, 0] > 0 and abs(r.loss[0, 0]) < r.storage[0, 0]
    assert math.isnan(r.storage_filtered[0, 0])


def test_fig2_trend_asks_for_a_resolved_slope():
    """fig2's "falls with" test: a log–log slope below zero by > 2 errors, no significant rise."""
    from activevertex.figures.fig2 import trend

    m = np.array([0.005, 0.0075, 0.01])
    t = trend(m, 2.0 / m, 0.05 * 2.0 / m)                  # τ ∝ 1/M with 5 % errors
    assert t["falls"] and t["slope"] == pytest.approx(-1.0, abs=1e-9) and t["strictly_decreasing"]
    t = trend(m, [69.0, 24.0, 47.0], [18.0, 15.0, 12.0])    # noisy, not resolved
    assert not t["falls"] and abs(t["slope"]) < 2 * t["slope_err"]
    t = trend(m, [30.0, 20.0, 28.0], [1.0, 1.0, 1.0])       # overall down, but a significant rise
    assert t["significant_rise"] and not t["falls"]
    t = trend(m, [2e-3, 1e-4, -5e-4], [4e-4, 6e-4, 7e-4], log_y=False)   # y may be <= 0
    assert t["n"] == 3 and t["slope"] < 0
