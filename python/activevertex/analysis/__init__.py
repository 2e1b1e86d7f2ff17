r"""Observables computed from recorded data (never from a live simulation).

Every function here takes plain arrays -- cell centres, tracked positions, stress time
series -- so it works on trajectories written by :mod:`activevertex`, on data from other
codes, and on synthetic test signals alike (the freud rule: analysis is kept apart from
the engine). Only NumPy and SciPy are used.

Units are the dimensionless vertex-model units of the package: length in
:math:`\sqrt{A_0}`, energy in :math:`\lambda A_0^2`, time in :math:`\eta/(\lambda A_0)`,
so a 2-D stress is in :math:`\lambda A_0` and a 2-D viscosity in :math:`\eta`. Motility
:math:`\mathcal{M}` is an effective temperature (an energy).

Conventions shared by all functions
-----------------------------------
* Point arrays have a trailing axis of length 2 (x, y).
* Tracked positions have shape ``(n_frames, n_cells, 2)`` with the same cell order in
  every frame; a row of NaN marks a cell that does not exist in that frame (removed by a
  T2, not yet born); such cells are left out of averages. ``inf`` is never accepted.
* Bad input raises :class:`ValueError` whose message starts with the argument's name and
  says how to fix it.

Groups
------
Geometry
    :func:`hull_circularity`, :func:`tissue_extent`
Dynamics
    :func:`overlap_function`, :func:`tau_alpha`, :func:`mean_square_displacement`,
    :func:`cumulative_count`
Rheology
    :func:`autocorrelation`, :func:`green_kubo_viscosity`, :func:`storage_loss_moduli`,
    :func:`lockin_moduli`, :func:`crossover_frequency`, :func:`crossover_time`,
    :func:`fit_stress_relaxation`
Displacement fields
    :func:`fourier_amplitude`, :func:`rigid_rotation`
Height profiles
    :func:`smooth_profile`, :func:`roughness`, :func:`detect_protrusions`
Statistics
    :func:`mean_err`, :func:`stderr`, :func:`jackknife`, :func:`first_crossing`,
    :func:`fit_line`, :func:`power_law_fit`

One module per group (``activevertex.analysis.geometry``, ``.dynamics``, ``.green_kubo``,
``.moduli``, ``.relaxation``, ``.displacement``, ``.profile``, ``.stats``); every name is importable from
``activevertex.analysis``.
"""


from activevertex.analysis.displacement import (
    FourierAmplitude,
    RigidRotation,
    fourier_amplitude,
    rigid_rotation,
)
from activevertex.analysis.dynamics import (
    cumulative_count,
    mean_square_displacement,
    overlap_function,
    tau_alpha,
)
from activevertex.analysis.geometry import TissueExtent, hull_circularity, tissue_extent
from activevertex.analysis.green_kubo import GreenKuboResult, autocorrelation, green_kubo_viscosity
from activevertex.analysis.moduli import (
    Moduli,
    crossover_bootstrap,
    crossover_frequency,
    crossover_time,
    lockin_moduli,
    lowpass_moduli,
    storage_loss_moduli,
    sweep_crossover,
)
from activevertex.analysis.profile import detect_protrusions, roughness, smooth_profile
from activevertex.analysis.relaxation import (
    RelaxationFit,
    StressRelaxationFit,
    fit_stress_relaxation,
    single_exponential,
    single_exponential_rms,
)
from activevertex.analysis.stats import (
    first_crossing,
    fit_line,
    jackknife,
    log_binned,
    mean_err,
    power_law_fit,
    stderr,
)

__all__ = [
    "FourierAmplitude",
    "GreenKuboResult",
    "Moduli",
    "RelaxationFit",
    "RigidRotation",
    "TissueExtent",
    "StressRelaxationFit",
    "autocorrelation",
    "crossover_bootstrap",
    "crossover_frequency",
    "crossover_time",
    "cumulative_count",
    "detect_protrusions",
    "first_crossing",
    "fit_line",
    "fit_stress_relaxation",
    "fourier_amplitude",
    "green_kubo_viscosity",
    "hull_circularity",
    "jackknife",
    "lockin_moduli",
    "log_binned",
    "lowpass_moduli",
    "mean_err",
    "mean_square_displacement",
    "overlap_function",
    "power_law_fit",
    "rigid_rotation",
    "roughness",
    "single_exponential",
    "single_exponential_rms",
    "smooth_profile",
    "stderr",
    "storage_loss_moduli",
    "sweep_crossover",
    "tau_alpha",
    "tissue_extent",
]
