"""Tests of the continuum theory of pulsed sinusoidal forcing (activevertex.theory)."""

import math

import numpy as np
import pytest
from activevertex import theory as th
from scipy.integrate import solve_ivp

# (E, eta1, eta2, tau_on, tau_off, k0, f0): generic; tau_on << tau_2; tau_on >> tau_2;
# fast flow (tau_1 < tau_on); no off-phase; negative force.
CASES = [
    (1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0),
    (2.5, 40.0, 12.5, 0.05, 0.5, 0.3, 0.2),
    (0.7, 3.0, 0.014, 3.0, 1.5, 2.0, 1.0),
    (1.0, 0.5, 2.0, 0.2, 0.7, 1.0, 0.05),
    (1.3, 5.0, 1.0, 0.4, 0.0, 0.8, 1.0),
    (1.0, 10.0, 1.0, 0.5, 2.0, 1.5, -1.0),
]


def unpack(case):
    E, eta1, eta2, tau_on, tau_off, k0, f0 = case
    return th.TwoTimescaleModel(E=E, eta1=eta1, eta2=eta2), dict(
        k0=k0, tau_on=tau_on, tau_off=tau_off, f0=f0
    )


def times(tau_on, tau_off, n_cycles, n=3001):
    """A grid over n_cycles cycles that contains every switch time."""
    period = tau_on + tau_off
    switches = np.r_[np.arange(n_cycles + 1) * period, np.arange(n_cycles) * period + tau_on]
    return np.unique(np.r_[np.linspace(0.0, n_cycles * period, n), switches])


def network(t, model, *, k0, tau_on, tau_off, f0, u_spring0=0.0):
    """Integrate the mechanical network directly: dashpot and Kelvin-Voigt displacements.

    u1' = c Theta / eta1 and u2' = (c Theta - E u2) / eta2 with c = 2 f0 / k0^2, restarted at
    each switch. No jump conditions are imposed: they must come out of the closed form.
    """
    c, period = 2 * f0 / k0**2, tau_on + tau_off
    edges = np.unique(np.r_[np.arange(int(t[-1] // period) + 2)[:, None] * period + [0, tau_on]])
    y, out = np.array([0.0, u_spring0]), np.full(t.shape, np.nan)
    for t0, t1 in zip(edges[:-1], edges[1:]):
        force = c * th.pulse_train(0.5 * (t0 + t1), tau_on, tau_off)
        inside = (t >= t0) & (t <= t1)
        sol = solve_ivp(lambda _, u, force=force: [force / model.eta1, (force - model.E * u[1]) / model.eta2],
                        (t0, t1), y, method="DOP853", rtol=1e-12, atol=1e-16, dense_output=True)
        if inside.any():
            out[inside] = sol.sol(t[inside]).sum(axis=0)
        y = sol.y[:, -1]
    return out


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("u_spring0", [0.0, 0.3])
def test_closed_form_matches_ode(case, u_spring0):
    model, kw = unpack(case)
    t = times(kw["tau_on"], kw["tau_off"], n_cycles=60)[1:]
    closed = th.amplitude(t, model, u_spring0=u_spring0, **kw)
    ode = th.solve_ode(t, model, u_spring0=u_spring0, **kw)
    np.testing.assert_allclose(closed, ode, rtol=1e-8, atol=0)


@pytest.mark.parametrize("case", CASES[:4])
def test_closed_form_matches_mechanical_network(case):
    model, kw = unpack(case)
    t = times(kw["tau_on"], kw["tau_off"], n_cycles=20, n=501)[1:]
    np.testing.assert_allclose(th.amplitude(t, model, u_spring0=-0.2, **kw),
                               network(t, model, u_spring0=-0.2, **kw), rtol=1e-8)


def test_jump_conditions_at_switches():
    model, kw = unpack(CASES[0])
    c, h = 2 * kw["f0"] / kw["k0"] ** 2, 1e-6
    expected = c * (1 / model.eta1 + 1 / model.eta2)
    for ts, sign in [(1.0, -1), (2.0, +1), (7.0, -1)]:
        left, mid, right = th.amplitude([ts - h, ts, ts + h], model, **kw)
        assert abs(right - left) < 1e-5  # u is continuous
        slope_jump = (right - mid) / h - (mid - left) / h
        assert slope_jump == pytest.approx(sign * expected, rel=1e-4)


def test_single_cycle_is_corrected_formula():
    E, eta1, eta2, tau_on, tau_off, k0, f0 = 2.0, 7.0, 3.0, 0.6, 1.7, 0.9, 1.0
    model = th.TwoTimescaleModel(E, eta1, eta2)
    tau1, tau2 = eta1 / E, eta2 / E
    expected = 2 * f0 / (E * k0**2) * (
        tau_on / tau1 + (1 - math.exp(-tau_on / tau2)) * math.exp(-tau_off / tau2))
    got = th.accumulated_amplitude(1, model, k0=k0, tau_on=tau_on, tau_off=tau_off, f0=f0)
    assert got == pytest.approx(expected, rel=1e-14)
    ode = th.solve_ode(tau_on + tau_off, model, k0=k0, tau_on=tau_on, tau_off=tau_off, f0=f0)
    assert got == pytest.approx(ode, rel=1e-10)


@pytest.mark.parametrize("case", CASES)
def test_accumulated_amplitude_is_amplitude_at_cycle_ends(case):
    model, kw = unpack(case)
    n = np.arange(0, 200, 7)
    period = kw["tau_on"] + kw["tau_off"]
    np.testing.assert_allclose(th.accumulated_amplitude(n, model, **kw),
                               th.amplitude(n * period, model, **kw), rtol=1e-12, atol=1e-15)


def test_maxwell_limit():
    """eta2 -> 0: spring E in series with dashpot eta1; the spring unloads when the force is off."""
    model = th.TwoTimescaleModel(E=1.5, eta1=4.0, eta2=1e-9)
    kw = dict(k0=0.7, tau_on=0.8, tau_off=1.1, f0=1.0)
    c, period = 2 / 0.7**2, 1.9
    t = np.linspace(0.013, 30.0, 2000)
    n, s = np.divmod(t, period)
    on_time = n * 0.8 + np.minimum(s, 0.8)
    maxwell = c * (on_time / model.eta1 + th.pulse_train(t, 0.8, 1.1) / model.E)
    away = np.min(np.abs(s[:, None] - [0.0, 0.8, period]), axis=1) > 1e-6
    np.testing.assert_allclose(th.amplitude(t, model, **kw)[away], maxwell[away], rtol=1e-9)
    n_cycles = np.arange(1, 20)
    np.testing.assert_allclose(th.accumulated_amplitude(n_cycles, model, **kw),
                               c * n_cycles * 0.8 / model.eta1, rtol=1e-9)


def test_kelvin_voigt_limit_has_no_accumulation():
    """eta1 -> inf: Kelvin-Voigt solid, a bounded periodic response, no drift."""
    model = th.TwoTimescaleModel(E=2.0, eta1=1e14, eta2=3.0)
    kw = dict(k0=1.2, tau_on=0.5, tau_off=1.0, f0=1.0)
    c, tau2 = 2 / 1.2**2, 1.5
    t = np.linspace(0.0, 15.0, 301)
    switches = np.r_[np.arange(11) * 1.5, np.arange(11) * 1.5 + 0.5]
    signs = np.r_[np.ones(11), -np.ones(11)]
    lag = t[:, None] - switches
    step = np.where(lag >= 0, -np.expm1(-np.maximum(lag, 0) / tau2), 0)  # KV creep per switch
    kv = c / model.E * np.sum(signs * step, axis=1)
    np.testing.assert_allclose(th.amplitude(t, model, **kw), kv, rtol=1e-9, atol=1e-15)
    u = th.accumulated_amplitude(np.array([1000, 2000]), model, **kw)
    assert u[1] == pytest.approx(u[0], rel=1e-9)
    assert 0 < u[0] < c / model.E
    drift, offset = th.long_time_growth(model, **kw)
    assert drift < 1e-12 * offset


def test_long_time_growth_is_drift_plus_saturated_elastic_part():
    model, kw = unpack(CASES[2])
    E, tau2 = model.E, model.tau_2
    tau_on, tau_off, c = kw["tau_on"], kw["tau_off"], 2 * kw["f0"] / kw["k0"] ** 2
    drift, offset = th.long_time_growth(model, **kw)
    assert drift == pytest.approx(c * tau_on / model.eta1, rel=1e-14)
    assert offset == pytest.approx(
        c / E * (math.exp(tau_on / tau2) - 1) / (math.exp((tau_on + tau_off) / tau2) - 1),
        rel=1e-12)
    n = np.array([1, 2, 5, 50])
    gap = th.accumulated_amplitude(n, model, **kw) - (n * drift + offset)
    np.testing.assert_allclose(gap, -offset * np.exp(-n * (tau_on + tau_off) / tau2), atol=1e-14)


def test_long_time_growth_does_not_overflow_for_tau_on_much_longer_than_tau_2():
    model = th.TwoTimescaleModel(E=1.0, eta1=1.0, eta2=1e-3)
    drift, offset = th.long_time_growth(model, k0=1.0, tau_on=5.0, tau_off=2.0)
    assert math.isfinite(offset) and offset == pytest.approx(2 * math.exp(-2e3), abs=1e-300)
    assert math.isfinite(th.amplitude(1e6 + 0.1, model, k0=1.0, tau_on=5.0, tau_off=2.0))


@pytest.mark.parametrize("case", CASES[:3])
def test_amplitude_scales_exactly_as_inverse_k0_squared(case):
    model, kw = unpack(case)
    t = times(kw["tau_on"], kw["tau_off"], n_cycles=5, n=101)
    k0 = np.array([0.05, 0.3, 1.0, 4.0, 25.0])
    scaled = [th.amplitude(t, model, **{**kw, "k0": k}) * k**2 for k in k0]
    np.testing.assert_allclose(scaled, np.broadcast_to(scaled[0], (k0.size, t.size)), rtol=1e-13)
    alpha = th.scaling_exponent(k0, model, tau_on=kw["tau_on"], tau_off=kw["tau_off"], n_cycles=30)
    assert alpha == pytest.approx(2.0, abs=1e-12)


def test_power_law_exponent_recovers_a_known_exponent():
    x = np.geomspace(0.1, 10.0, 9)
    assert th.power_law_exponent(x, 3.0 * x**-1.34) == pytest.approx(1.34, abs=1e-12)
    assert th.power_law_exponent(x, 0.5 * x**0.7) == pytest.approx(-0.7, abs=1e-12)


def test_amplitude_is_linear_in_motility_when_eta1_scales_as_inverse_motility():
    """eta1 = 1/M: u_n = n * tau_on * c * M + (elastic part independent of M)."""
    E, eta2, tau_on, tau_off, k0 = 1.0, 0.5, 0.3, 2.0, 0.8
    c, n = 2 / k0**2, 200
    motility = np.array([0.005, 0.01, 0.02, 0.04, 0.08])
    u = np.array([th.accumulated_amplitude(n, th.TwoTimescaleModel(E, 1 / m, eta2), k0=k0,
                                           tau_on=tau_on, tau_off=tau_off) for m in motility])
    slope, intercept = np.polyfit(motility, u, 1)
    np.testing.assert_allclose(slope * motility + intercept, u, rtol=1e-12)
    assert slope == pytest.approx(n * tau_on * c, rel=1e-12)
    tau2 = eta2 / E
    elastic = c / E * math.expm1(tau_on / tau2) / math.expm1((tau_on + tau_off) / tau2)
    assert intercept == pytest.approx(elastic, rel=1e-9)
    # at long times the accumulated drift dominates: u_n / (n * drift) -> 1 like 1/n
    model = th.TwoTimescaleModel(E, 1 / 0.01, eta2)
    drift = th.long_time_growth(model, k0=k0, tau_on=tau_on, tau_off=tau_off).drift_per_cycle
    cycles = np.array([10, 100, 1000, 10000])
    u = th.accumulated_amplitude(cycles, model, k0=k0, tau_on=tau_on, tau_off=tau_off)
    excess = u / (cycles * drift) - 1
    assert np.all(np.diff(excess) < 0) and excess[-1] < 1e-3
    np.testing.assert_allclose(excess * cycles, elastic / drift, rtol=1e-9)


def test_pulse_train():
    t = np.array([-0.5, 0.0, 0.3, 0.99, 1.0, 2.0, 2.5, 2.6, 4.9, 5.0, 5.1])
    np.testing.assert_array_equal(th.pulse_train(t, 1.0, 1.5), [0, 1, 1, 1, 0, 0, 1, 1, 0, 1, 1])
    grid = np.linspace(0.0, 250.0, 1_000_001)[:-1]
    assert th.pulse_train(grid, 1.0, 1.5).mean() == pytest.approx(0.4, abs=1e-5)
    assert th.pulse_train(3.2, 0.5, 0.0) == 1.0


def test_model_properties_and_repr():
    m = th.TwoTimescaleModel(E=2.0, eta1=6.0, eta2=1.0)
    assert (m.tau_1, m.tau_2) == (3.0, 0.5)
    assert repr(m) == "TwoTimescaleModel(E=2.0, eta1=6.0, eta2=1.0)"
    with pytest.raises(AttributeError):
        m.E = 3.0


MODEL = th.TwoTimescaleModel(1.0, 1.0, 1.0)
FORCING = dict(k0=1.0, tau_on=1.0, tau_off=1.0)


@pytest.mark.parametrize("call, name", [
    (lambda: th.TwoTimescaleModel(E=-1.0, eta1=1.0, eta2=1.0), "E"),
    (lambda: th.TwoTimescaleModel(E=1.0, eta1=float("nan"), eta2=1.0), "eta1"),
    (lambda: th.TwoTimescaleModel(E=1.0, eta1=1.0, eta2=float("inf")), "eta2"),
    (lambda: th.TwoTimescaleModel(E=1.0, eta1=1.0, eta2=0.0), "eta2"),
    (lambda: th.TwoTimescaleModel(E="stiff", eta1=1.0, eta2=1.0), "E"),
    (lambda: th.amplitude(1.0, MODEL, **{**FORCING, "k0": 0.0}), "k0"),
    (lambda: th.amplitude(1.0, MODEL, **{**FORCING, "tau_on": 0.0}), "tau_on"),
    (lambda: th.amplitude(1.0, MODEL, **{**FORCING, "tau_off": -1.0}), "tau_off"),
    (lambda: th.amplitude(1.0, MODEL, **FORCING, f0=float("nan")), "f0"),
    (lambda: th.amplitude([1.0, -2.0], MODEL, **FORCING), "t"),
    (lambda: th.amplitude(1.0, MODEL, **FORCING, u_spring0=float("inf")), "u_spring0"),
    (lambda: th.accumulated_amplitude(-1, MODEL, **FORCING), "n"),
    (lambda: th.accumulated_amplitude(1.5, MODEL, **FORCING), "n"),
    (lambda: th.solve_ode(1.0, MODEL, **FORCING, rtol=0.0), "rtol"),
    (lambda: th.pulse_train(1.0, tau_on=-1.0, tau_off=1.0), "tau_on"),
    (lambda: th.scaling_exponent([1.0], MODEL, tau_on=1.0, tau_off=1.0), "k0_values"),
    (lambda: th.power_law_exponent([1.0, 2.0], [1.0, -1.0]), "y"),
])
def test_bad_inputs_raise_value_error_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"^{name} "):
        call()


# ---- substrate friction -------------------------------------------------------------------

@pytest.mark.parametrize("E, eta1, eta2, k0, zeta", [(0.5, 3.0, 1.5, 0.8, 2.0), (2.0, 0.5, 4.0, 3.0, 0.3)])
def test_drift_with_friction_matches_ode(E, eta1, eta2, k0, zeta):
    m = th.TwoTimescaleModel(E=E, eta1=eta1, eta2=eta2)
    tau_on, tau_off, f0 = 2.0, 8.0, 0.1
    period = tau_on + tau_off
    n = np.arange(60, 63)
    u = th.solve_ode_with_friction(n * period, m, k0=k0, tau_on=tau_on, tau_off=tau_off, friction=zeta, f0=f0)
    drift = th.drift_with_friction(m, k0=k0, tau_on=tau_on, friction=zeta, f0=f0)
    np.testing.assert_allclose(np.diff(u), drift, rtol=1e-8)


def test_vanishing_friction_recovers_the_frictionless_closed_form():
    m = th.TwoTimescaleModel(E=0.5, eta1=3.0, eta2=1.5)
    t = np.array([1.0, 3.0, 10.0, 25.0])
    kw = dict(k0=0.8, tau_on=2.0, tau_off=8.0, f0=0.1)
    np.testing.assert_allclose(th.solve_ode_with_friction(t, m, friction=1e-9, **kw), th.amplitude(t, m, **kw),
                               rtol=1e-6)


def test_friction_exponent_is_the_local_slope_and_below_two():
    m = th.TwoTimescaleModel(E=1.0, eta1=2.0, eta2=1.0)
    k = np.array([0.3, 1.0, 3.0])
    h = 1e-6
    def d(kk):
        return th.drift_with_friction(m, k0=kk, tau_on=1.0, friction=2.0)

    slope = [-(np.log(d(x * (1 + h))) - np.log(d(x * (1 - h)))) / (np.log(1 + h) - np.log(1 - h)) for x in k]
    np.testing.assert_allclose(th.friction_exponent(k, 2.0, 2.0), slope, rtol=1e-6)
    assert np.all(th.friction_exponent(k, 2.0, 2.0) < 2.0)
    with pytest.raises(ValueError, match="friction"):
        th.drift_with_friction(m, k0=1.0, tau_on=1.0, friction=-1.0)
