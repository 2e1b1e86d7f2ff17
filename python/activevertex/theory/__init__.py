"""Continuum and analytic theory: the reference the simulations are compared with.

- :mod:`activevertex.theory.pulsed`: the two-timescale continuum model of pulsed, spatially
  sinusoidal forcing (closed forms, the ODE it solves, substrate friction; the study's Fig. 3).
- :mod:`activevertex.theory.honeycomb`: affine and relaxed shear moduli and the relaxation
  time of a regular honeycomb (the shear protocols' reference).

Every name is importable from ``activevertex.theory``.
"""

from activevertex.theory.honeycomb import HoneycombModuli, honeycomb_moduli
from activevertex.theory.pulsed import (
    CycleGrowth,
    TwoTimescaleModel,
    accumulated_amplitude,
    amplitude,
    drift_with_friction,
    friction_exponent,
    long_time_growth,
    power_law_exponent,
    pulse_train,
    scaling_exponent,
    solve_ode,
    solve_ode_with_friction,
)

__all__ = [
    "CycleGrowth",
    "HoneycombModuli",
    "TwoTimescaleModel",
    "accumulated_amplitude",
    "amplitude",
    "drift_with_friction",
    "friction_exponent",
    "honeycomb_moduli",
    "long_time_growth",
    "power_law_exponent",
    "pulse_train",
    "scaling_exponent",
    "solve_ode",
    "solve_ode_with_friction",
]
