"""Tests of activevertex.analysis against cases with known answers."""

import math

import numpy as np
import pytest
from activevertex import analysis
from scipy import integrate, optimize, signal

# ----------------------------------------------------------------------------- helpers


def brownian_tracks(rng, n_frames, n_cells, dt, D):
    """2-D Brownian walks with diffusion coefficient D, shape (n_frames, n_cells, 2)."""
    steps = rng.normal(0.0, math.sqrt(2 * D * dt), size=(n_frames - 1, n_cells, 2))
    start = rng.uniform(0, 30, size=(1, n_cells, 2))
    return np.concatenate([start, start + np.cumsum(steps, axis=0)])


def ornstein_uhlenbeck(rng, n, dt, var, tau, shape=()):
    """Exact OU samples with stationary variance `var` and correlation time `tau`."""
    a = math.exp(-dt / tau)
    noise = rng.normal(0.0, math.sqrt(var * (1 - a * a)), size=(*shape, n))
    x0 = rng.normal(0.0, math.sqrt(var), size=shape)
    zi = (a * np.asarray(x0))[..., None]
    return signal.lfilter([1.0], [1.0, -a], noise, axis=-1, zi=zi)[0]


def maxwell_arm(t, eps0, omega, G, tau):
    """Stress of a Maxwell element driven by eps0 sin(omega t) from rest (ODE solution)."""
    sol = integrate.solve_ivp(lambda s, y: G * eps0 * omega * math.cos(omega * s) - y / tau,
                              (0.0, t[-1]), [0.0], t_eval=t, rtol=1e-10, atol=1e-13, method="DOP853")
    return sol.y[0]


# ----------------------------------------------------------------------------- geometry


@pytest.mark.parametrize("n", [3, 4, 6, 17, 100])
def test_circularity_regular_polygon_exact(n):
    phi = 2 * np.pi * np.arange(n) / n + 0.3
    pts = 2.5 * np.column_stack([np.cos(phi), np.sin(phi)]) + [4.0, -1.0]
    assert analysis.hull_circularity(pts) == pytest.approx((np.pi / n) / np.tan(np.pi / n), rel=1e-12)


def test_circularity_tends_to_one_and_square_is_pi_over_4():
    values = []
    for n in (8, 32, 256):
        phi = 2 * np.pi * np.arange(n) / n
        values.append(analysis.hull_circularity(np.column_stack([np.cos(phi), np.sin(phi)])))
    assert values[0] < values[1] < values[2] < 1 and 1 - values[2] < 1e-4
    rng = np.random.default_rng(1)
    square = np.vstack([[[0, 0], [3, 0], [3, 3], [0, 3]], rng.uniform(0, 3, (50, 2))])
    assert analysis.hull_circularity(square) == pytest.approx(np.pi / 4, rel=1e-12)


def test_circularity_stack_and_missing_cells():
    phi = 2 * np.pi * np.arange(6) / 6
    hexagon = np.column_stack([np.cos(phi), np.sin(phi)])
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [np.nan, np.nan], [np.nan, np.nan]])
    out = analysis.hull_circularity(np.stack([hexagon, square]))
    assert out.shape == (2,)
    np.testing.assert_allclose(out, [(np.pi / 6) / np.tan(np.pi / 6), np.pi / 4], rtol=1e-12)


def test_tissue_extent_of_a_trapezoid():
    pts = []
    for x in np.linspace(0, 10, 21):
        w = 2 + 0.4 * x
        pts += [(x, y) for y in np.linspace(-w / 2, w / 2, 9)]
    pts = np.array(pts)
    e = analysis.tissue_extent(pts, axis=0, end_fraction=0.2)
    assert (e.length, e.width_low, e.width_high) == pytest.approx((10.0, 2.8, 6.0), rel=1e-12)
    e_y = analysis.tissue_extent(pts[:, ::-1], axis=1, end_fraction=0.2)
    assert (e_y.length, e_y.width_low, e_y.width_high) == pytest.approx((10.0, 2.8, 6.0), rel=1e-12)


# ----------------------------------------------------------------------------- dynamics


@pytest.fixture(scope="module")
def walks():
    D, dt = 0.1, 0.05
    pos = brownian_tracks(np.random.default_rng(7), n_frames=200, n_cells=1000, dt=dt, D=D)
    return pos, dt, D


def test_msd_of_brownian_walks(walks):
    pos, dt, D = walks
    msd = analysis.mean_square_displacement(pos, max_lag=40)
    t = dt * np.arange(41)
    assert msd[0] == 0
    np.testing.assert_allclose(msd[1:], 4 * D * t[1:], rtol=0.04)


def test_msd_drift_removal_and_missing_cells(walks):
    pos, dt, D = walks
    drifted = pos + np.arange(len(pos))[:, None, None] * np.array([0.3, -0.2])   # ballistic drift
    drifted[120:, :50] = np.nan                                                  # 50 cells vanish
    t = dt * np.arange(41)
    raw = analysis.mean_square_displacement(drifted, max_lag=40)
    fixed = analysis.mean_square_displacement(drifted, max_lag=40, remove_drift=True)
    assert raw[40] > 2 * 4 * D * t[40]
    np.testing.assert_allclose(fixed[1:], 4 * D * t[1:] * (1 - 1 / 1000), rtol=0.04)


def test_overlap_function_of_brownian_walks(walks):
    pos, dt, D = walks
    a = 0.5
    q = analysis.overlap_function(pos, a=a, max_lag=150, origins=2)
    t = dt * np.arange(151)
    exact = np.ones_like(t)
    exact[1:] = 1 - np.exp(-a * a / (4 * D * t[1:]))
    np.testing.assert_allclose(q, exact, atol=0.02)
    tau = analysis.tau_alpha(t, q)
    assert tau == pytest.approx(a * a / (4 * D * -math.log(1 - 1 / math.e)), rel=0.04)


def test_overlap_origins_forms_agree(walks):
    pos, _, _ = walks
    by_stride = analysis.overlap_function(pos[:40], origins=3)
    by_index = analysis.overlap_function(pos[:40], origins=np.arange(0, 40, 3))
    np.testing.assert_array_equal(by_stride, by_index)
    assert analysis.overlap_function(pos[:40], origins=np.array([30])).size == 40
    assert np.isnan(analysis.overlap_function(pos[:40], origins=np.array([30]))[-1])


def test_tau_alpha_interpolation_and_no_crossing():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert analysis.tau_alpha(t, [1.0, 0.6, 0.2, 0.1], threshold=0.4) == pytest.approx(1.5)
    assert math.isnan(analysis.tau_alpha(t, [1.0, 0.9, 0.8, 0.7]))
    assert math.isnan(analysis.tau_alpha(t, [0.3, 0.2, 0.1, 0.0]))


def test_cumulative_count():
    events = [3.0, 0.5, 1.0, 1.0]
    np.testing.assert_array_equal(analysis.cumulative_count(events, [0, 0.5, 1.0, 2.9, 10]), [0, 1, 3, 3, 4])
    np.testing.assert_array_equal(analysis.cumulative_count([], [0.0, 1.0]), [0, 0])


# ----------------------------------------------------------------------------- Green-Kubo


def test_autocorrelation_matches_direct_sum():
    x = np.random.default_rng(3).normal(size=(2, 57)).cumsum(axis=1)
    acf = analysis.autocorrelation(x)
    d = x - x.mean(axis=1, keepdims=True)
    direct = np.array([[np.mean(r[: r.size - k] * r[k:]) for k in range(r.size)] for r in d])
    np.testing.assert_allclose(acf, direct, rtol=1e-10, atol=1e-12)


def test_green_kubo_on_ornstein_uhlenbeck():
    var, tau, dt, area, motility = 0.5, 0.2, 0.01, 100.0, 0.5
    exact = area / motility * var * tau
    x = ornstein_uhlenbeck(np.random.default_rng(11), 400_000, dt, var, tau) + 3.0   # mean stress removed
    res = analysis.green_kubo_viscosity(x, dt, area, motility)
    assert res.method == "blocks" and res.n_estimates == 10
    assert abs(res.value - exact) < 3 * res.error and res.error < 0.05 * exact
    assert 4 * tau < res.cutoff_time < 7 * tau
    assert res.acf[0] == pytest.approx(var, rel=0.03) and res.lag_times[1] == dt
    explicit = analysis.green_kubo_viscosity(x, dt, area, motility, cutoff=10 * tau)
    zero = analysis.green_kubo_viscosity(x, dt, area, motility, cutoff="first_zero")
    for r in (explicit, zero):
        assert abs(r.value - exact) < 4 * r.error


def test_green_kubo_ensemble_input():
    var, tau, dt = 2.0, 0.1, 0.01
    x = ornstein_uhlenbeck(np.random.default_rng(5), 20_000, dt, var, tau, shape=(16,))
    res = analysis.green_kubo_viscosity(x, dt, area=1.0, motility=2.0)
    assert res.method == "ensemble" and res.n_estimates == 16
    assert abs(res.value - var * tau / 2.0) < 3 * res.error and res.error < 0.05 * res.value


def test_green_kubo_error_bar_is_calibrated():
    var, tau, dt = 1.0, 0.2, 0.01
    rng = np.random.default_rng(2024)
    results = [analysis.green_kubo_viscosity(ornstein_uhlenbeck(rng, 60_000, dt, var, tau), dt, 1.0, 1.0)
               for _ in range(24)]
    values = np.array([r.value for r in results])
    errors = np.array([r.error for r in results])
    assert np.mean(np.abs(values - var * tau) < 2 * errors) > 0.75
    assert 0.6 < np.std(values, ddof=1) / np.mean(errors) < 1.6


# ----------------------------------------------------------------------------- oscillatory shear


def maxwell_moduli(omega, G, tau):
    x = omega * tau
    return G * x * x / (1 + x * x), G * x / (1 + x * x)


@pytest.mark.parametrize("omega", [0.25, 1.0, 4.0])
@pytest.mark.parametrize("estimator", [analysis.storage_loss_moduli, analysis.lockin_moduli])
def test_moduli_of_maxwell_and_standard_linear_solid(omega, estimator):
    G, tau, G_inf, eps0 = 1.0, 1.0, 0.5, 0.05
    period = 2 * np.pi / omega
    n_periods = int(np.ceil(15 * tau / period)) + 4          # transient e^{-15} forgotten
    t = np.arange(0, n_periods * period, period / 200)
    arm = maxwell_arm(t, eps0, omega, G, tau)
    rng = np.random.default_rng(int(omega * 100))
    noise = 0.02 * eps0 * G
    g1, g2 = maxwell_moduli(omega, G, tau)
    maxwell = estimator(t, arm + rng.normal(0, noise, t.size), eps0, omega, periods=4)
    sls = estimator(t, G_inf * eps0 * np.sin(omega * t) + arm + rng.normal(0, noise, t.size),
                    eps0, omega, periods=4)
    assert maxwell.periods == 4
    assert (maxwell.storage, maxwell.loss) == pytest.approx((g1, g2), abs=5e-3)
    assert (sls.storage, sls.loss) == pytest.approx((G_inf + g1, g2), abs=5e-3)


def test_moduli_with_offset_and_nonuniform_sampling():
    rng = np.random.default_rng(9)
    omega, eps0 = 2.0, 0.1
    t = np.sort(rng.uniform(0, 6 * 2 * np.pi / omega + 0.37, 3000))
    stress = 7.0 + eps0 * (0.8 * np.sin(omega * t) + 0.3 * np.cos(omega * t)) + rng.normal(0, 1e-3, t.size)
    for estimator in (analysis.storage_loss_moduli, analysis.lockin_moduli):
        m = estimator(t, stress, eps0, omega)
        assert m.periods == 6
        assert (m.storage, m.loss) == pytest.approx((0.8, 0.3), abs=3e-3)
        assert m.tan_delta == pytest.approx(0.3 / 0.8, rel=0.02)
    assert analysis.storage_loss_moduli(t, stress, eps0, omega).offset == pytest.approx(7.0, abs=1e-3)


def test_crossover_of_maxwell_model():
    tau = 2.0
    omega = np.logspace(-2, 1, 13)
    g1, g2 = maxwell_moduli(omega, 3.0, tau)
    assert analysis.crossover_frequency(omega, g1, g2) == pytest.approx(1 / tau, rel=1e-10)
    assert analysis.crossover_time(omega[::-1], g1[::-1], g2[::-1]) == pytest.approx(tau, rel=1e-10)
    assert math.isnan(analysis.crossover_frequency(omega[:3], g1[:3], g2[:3]))
    noisy = analysis.crossover_frequency(omega, g1 - 0.2, g2)       # negative G' at low omega
    assert 1 / tau < noisy < 10 / tau


def test_crossover_from_estimated_sweep():
    tau, eps0 = 0.5, 0.05
    omegas = np.logspace(-0.5, 1.0, 7)
    rng = np.random.default_rng(4)
    storage, loss = [], []
    for w in omegas:
        t = np.arange(0, 8 * 2 * np.pi / w, 2 * np.pi / w / 100)
        g1, g2 = maxwell_moduli(w, 1.0, tau)
        stress = eps0 * (g1 * np.sin(w * t) + g2 * np.cos(w * t)) + rng.normal(0, 1e-3, t.size)
        m = analysis.storage_loss_moduli(t, stress, eps0, w)
        storage.append(m.storage)
        loss.append(m.loss)
    assert analysis.crossover_time(omegas, storage, loss) == pytest.approx(tau, rel=0.03)


# ----------------------------------------------------------------------------- stress relaxation


def test_relaxation_fit_stretched():
    rng = np.random.default_rng(21)
    t = np.linspace(0, 40, 800)
    sigma = 0.2 + 1.0 * np.exp(-((t / 3.0) ** 0.6)) + rng.normal(0, 0.003, t.size)
    fit = analysis.fit_stress_relaxation(t, sigma)
    assert fit.model == "stretched"
    assert abs(fit.tau_s - 3.0) < max(4 * fit.tau_s_err, 0.02 * 3.0)
    assert abs(fit.residual_stress - 0.2) < max(4 * fit.residual_stress_err, 0.01)
    assert 0 < fit.tau_s_err < 0.1 and 0 < fit.residual_stress_err < 0.02
    assert fit.params["beta"] == pytest.approx(0.6, abs=0.03)
    assert fit.rms_residual == pytest.approx(0.003, rel=0.2)
    np.testing.assert_allclose(fit(t), sigma, atol=0.015)


def test_relaxation_fit_biexponential():
    rng = np.random.default_rng(22)
    t = np.linspace(0, 60, 1200)
    truth = (0.3, 0.6, 0.5, 0.4, 8.0)
    sigma = truth[0] + truth[1] * np.exp(-t / truth[2]) + truth[3] * np.exp(-t / truth[4])
    sigma = sigma + rng.normal(0, 0.002, t.size)
    fit = analysis.fit_stress_relaxation(t, sigma, model="biexponential")
    p = fit.params
    assert (p["tau_fast"], p["tau_slow"]) == pytest.approx((0.5, 8.0), rel=0.05)
    assert fit.residual_stress == pytest.approx(0.3, abs=0.01)
    # tau_s: where A_f e^{-t/tf} + A_s e^{-t/ts} = (A_f + A_s)/e for the true curve
    true_tau = optimize.brentq(lambda s: 0.6 * np.exp(-s / 0.5) + 0.4 * np.exp(-s / 8.0) - 1 / math.e,
                               0, 100)
    assert abs(fit.tau_s - true_tau) < max(4 * fit.tau_s_err, 0.02 * true_tau)
    assert 0 < fit.tau_s_err < 0.1 * true_tau


def test_relaxation_fit_warns_when_plateau_is_extrapolated():
    t = np.linspace(0, 30, 300)
    noise = np.random.default_rng(1).normal(0, 0.002, t.size)
    with pytest.warns(RuntimeWarning, match="extrapolation"):
        analysis.fit_stress_relaxation(t, 1 + np.exp(-t / 100) + noise)     # far from the plateau
    fit = analysis.fit_stress_relaxation(t, 1 + np.exp(-t / 3) + noise)     # single exponential
    assert fit.tau_s == pytest.approx(3.0, rel=0.03) and fit.residual_stress == pytest.approx(1.0, abs=0.01)
    assert fit.params["beta"] == pytest.approx(1.0, abs=0.05)


# ----------------------------------------------------------------------------- displacement fields


def test_rigid_rotation_recovers_angle_exactly():
    rng = np.random.default_rng(0)
    ref = rng.uniform(-5, 5, (60, 2))
    theta = -0.4
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    cur = (ref - ref.mean(0)) @ R.T + [3.0, 1.0]
    rot = analysis.rigid_rotation(ref, cur)
    assert rot.angle == pytest.approx(theta, abs=1e-12)
    np.testing.assert_allclose(rot.remove(cur), ref, atol=1e-12)
    np.testing.assert_allclose(rot.apply(ref), cur, atol=1e-12)


def test_fourier_amplitude_with_noise_and_rigid_rotation():
    rng = np.random.default_rng(13)
    L, k, theta = 20.0, 2 * np.pi / 20.0, 0.05
    ref = rng.uniform(0, L, (1500, 2))
    ref[:, 1] = L * rng.uniform(0, 1, 1500) ** 1.5                 # non-uniform in y
    u_hat = 0.3 + 0.1j
    deformed = ref.copy()
    deformed[:, 0] += u_hat.real * np.sin(k * ref[:, 1]) + u_hat.imag * np.cos(k * ref[:, 1])
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    cur = (deformed - deformed.mean(0)) @ R.T + deformed.mean(0) + [0.7, -0.2]
    cur = cur + rng.normal(0, 0.02, cur.shape)
    disp = cur - ref

    plain = analysis.fourier_amplitude(ref, disp, k)
    assert abs(plain.complex_amplitude - u_hat) > 0.1               # rotation biases a naive fit
    fit = analysis.fourier_amplitude(ref, disp, k, remove_rotation=True)
    assert abs(fit.complex_amplitude - u_hat) < 0.01
    assert fit.modulus == pytest.approx(abs(u_hat), abs=0.01)
    assert fit.rotation == pytest.approx(theta, abs=2e-3)
    assert fit.rms_residual == pytest.approx(0.02, rel=0.15)

    no_rotation = (deformed + rng.normal(0, 0.02, cur.shape)) - ref
    clean = analysis.fourier_amplitude(ref, no_rotation, k)
    assert abs(clean.complex_amplitude - u_hat) < 0.01 and clean.rotation == 0.0
    swapped = analysis.fourier_amplitude(ref[:, ::-1], no_rotation[:, ::-1], k, axis=0, component=1)
    assert swapped.complex_amplitude == pytest.approx(clean.complex_amplitude, abs=1e-12)


# ----------------------------------------------------------------------------- bad input


T = np.linspace(0, 20, 400)
S = np.sin(T)
P2 = np.random.default_rng(0).uniform(size=(10, 2))
TRACKS = np.zeros((5, 3, 2))

BAD = [
    (analysis.hull_circularity, (np.zeros((5, 3)),), {}, "points"),
    (analysis.hull_circularity, ([[0, 0], [1, 1], [2, 2]],), {}, "points"),
    (analysis.hull_circularity, ([[0, 0], [1, np.inf], [2, 0]],), {}, "points"),
    (analysis.hull_circularity, ([["a", "b"]],), {}, "points"),
    (analysis.hull_circularity, (np.zeros((2, 2)),), {}, "points"),
    (analysis.tissue_extent, (P2,), {"axis": 2}, "axis"),
    (analysis.tissue_extent, (P2,), {"end_fraction": 0.7}, "end_fraction"),
    (analysis.tissue_extent, (P2,), {"end_fraction": 0.0}, "end_fraction"),
    (analysis.overlap_function, (np.zeros((5, 3)),), {}, "positions"),
    (analysis.overlap_function, (TRACKS,), {"a": -1.0}, "a"),
    (analysis.overlap_function, (TRACKS,), {"origins": 0}, "origins"),
    (analysis.overlap_function, (TRACKS,), {"origins": [0.5]}, "origins"),
    (analysis.overlap_function, (TRACKS,), {"origins": np.array([9])}, "origins"),
    (analysis.overlap_function, (TRACKS,), {"max_lag": 5}, "max_lag"),
    (analysis.mean_square_displacement, (np.full((5, 3, 2), np.inf),), {}, "positions"),
    (analysis.tau_alpha, ([0, 1, 1], [1, 0.5, 0.1]), {}, "times"),
    (analysis.tau_alpha, ([0, 1, 2], [1, 0.5]), {}, "Q"),
    (analysis.tau_alpha, ([0, 1, 2], [1, np.nan, 0.1]), {}, "Q"),
    (analysis.tau_alpha, ([0, 1, 2], [1, 0.5, 0.1]), {"threshold": 1.5}, "threshold"),
    (analysis.cumulative_count, ([[1.0]], [0.0]), {}, "event_times"),
    (analysis.cumulative_count, ([1.0], [np.nan]), {}, "times"),
    (analysis.autocorrelation, ([1.0],), {}, "signal"),
    (analysis.green_kubo_viscosity, (S, 0.0, 1.0, 1.0), {}, "dt"),
    (analysis.green_kubo_viscosity, (S, 0.01, -1.0, 1.0), {}, "area"),
    (analysis.green_kubo_viscosity, (S, 0.01, 1.0, 0.0), {}, "motility"),
    (analysis.green_kubo_viscosity, (np.ones(100), 0.01, 1.0, 1.0), {}, "sigma_xy"),
    (analysis.green_kubo_viscosity, (np.zeros((2, 2, 5)), 0.01, 1.0, 1.0), {}, "sigma_xy"),
    (analysis.green_kubo_viscosity, (S, 0.05, 1.0, 1.0), {"cutoff": "never"}, "cutoff"),
    (analysis.green_kubo_viscosity, (S, 0.05, 1.0, 1.0), {"cutoff": 1e3}, "cutoff"),
    (analysis.green_kubo_viscosity, (np.random.default_rng(0).normal(size=400), 0.05, 1.0, 1.0),
     {"n_blocks": 1}, "n_blocks"),
    (analysis.green_kubo_viscosity, (np.random.default_rng(0).normal(size=400), 0.05, 1.0, 1.0),
     {"n_blocks": 200}, "n_blocks"),
    (analysis.storage_loss_moduli, (T, S[:-1], 0.1, 1.0), {}, "stress"),
    (analysis.storage_loss_moduli, (T[::-1], S, 0.1, 1.0), {}, "t"),
    (analysis.storage_loss_moduli, (T, S, 0.0, 1.0), {}, "strain_amplitude"),
    (analysis.storage_loss_moduli, (T, S, 0.1, -1.0), {}, "omega"),
    (analysis.storage_loss_moduli, (T, S, 0.1, 0.1), {}, "t"),
    (analysis.storage_loss_moduli, (T, S, 0.1, 1.0), {"periods": 9}, "periods"),
    (analysis.storage_loss_moduli, (T[::100], S[::100], 0.1, 1.0), {}, "t"),
    (analysis.lockin_moduli, (T, S, 0.1, 1.0), {"window": "kaiser"}, "window"),
    (analysis.lockin_moduli, (T, S + 1j, 0.1, 1.0), {}, "stress"),
    (analysis.crossover_frequency, ([1.0, -2.0], [1, 2], [2, 1]), {}, "omega"),
    (analysis.crossover_frequency, ([1.0, 1.0], [1, 2], [2, 1]), {}, "omega"),
    (analysis.crossover_frequency, ([1.0, 2.0], [1, 2, 3], [2, 1]), {}, "G1"),
    (analysis.crossover_time, ([1.0, 2.0], [1, 2], [2, np.nan]), {}, "loss"),
    (analysis.fit_stress_relaxation, (T, S), {"model": "power"}, "model"),
    (analysis.fit_stress_relaxation, (T - 1.0, S), {}, "t"),
    (analysis.fit_stress_relaxation, (T, np.ones_like(T)), {}, "sigma"),
    (analysis.fit_stress_relaxation, (T[:4], S[:4]), {}, "t"),
    (analysis.rigid_rotation, (P2, P2[:5]), {}, "cur"),
    (analysis.rigid_rotation, (np.ones((4, 2)), np.ones((4, 2))), {}, "ref"),
    (analysis.fourier_amplitude, (P2, P2, 0.0), {}, "k"),
    (analysis.fourier_amplitude, (P2, P2[:4], 1.0), {}, "displacements"),
    (analysis.fourier_amplitude, (P2, P2, 1.0), {"component": 3}, "component"),
    (analysis.fourier_amplitude, (P2, P2, 1.0), {"max_iter": 0, "remove_rotation": True}, "max_iter"),
    (analysis.fourier_amplitude, (np.column_stack([np.arange(10.0), np.zeros(10)]), P2, 1.0), {},
     "positions"),
]


@pytest.mark.parametrize(("func", "args", "kwargs", "name"), BAD,
                         ids=[f"{b[0].__name__}-{b[3]}-{i}" for i, b in enumerate(BAD)])
def test_bad_input_raises_value_error_naming_argument(func, args, kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}: "):
        func(*args, **kwargs)
