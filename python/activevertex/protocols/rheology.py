r"""Shear rheology of active vertex tissues: step-strain stress relaxation and oscillatory shear.

The protocols live in :mod:`activevertex.protocols.relaxation` (:func:`stress_relaxation`) and
:mod:`activevertex.protocols.oscillatory` (:func:`oscillatory_shear`), the shear apparatus and
the tissue preparation in :mod:`activevertex.protocols.shear`, the fits and the crossover in
:mod:`activevertex.analysis`; this module is their common documentation and import path.

These are the protocols of the study's "Cell motility controls tissue viscoelasticity"
(its Fig. 2): a step shear followed by the relaxation of the bulk shear stress
:math:`\sigma_{xy}(t)` (panels a–c), and a small-amplitude oscillatory shear sweep giving
the storage and loss moduli :math:`G'(\omega)`, :math:`G''(\omega)`, the loss tangent and
the crossover time :math:`\tau_V` (panels d–f).

Geometries
----------
``"lees_edwards"`` (default)
    A periodic tissue in a sheared box (Lees–Edwards): the strain :math:`\varepsilon` is the
    box tilt divided by :math:`L_y`. There are no walls, every cell is "bulk", and the stress
    is the tissue virial stress.
``"clamped"``
    The study's method: a free rectangular explant whose outermost cell layers at the top
    and bottom are clamped, and held at the imposed strain,
    :math:`x = x_\mathrm{ref} + \varepsilon\,(y_\mathrm{ref} - y_\mathrm{mid})`. The stress is
    the area-weighted mean of the cell stresses of the bulk cells (those whose centroid lies
    in the central ``bulk_fraction`` of the unclamped height and of the width at the time of
    the step).

Imposed strain (evaluated every step, in Rust)
----------------------------------------------
Both protocols hand the strain history to :meth:`Simulation.set_shear`, which evaluates
:math:`\varepsilon(t) = \varepsilon_\mathrm{base} + \varepsilon_0 \sin(\omega (t - t_0))` at the
end of every step, so the strain is exact at every step (no staircase) and Python only
samples the stress between chunks of steps (:attr:`Simulation.imposed_strain` is the strain
applied so far, and is tested against :math:`\varepsilon(t)`).

* ``"lees_edwards"`` → ``mode="box"``: each step the box tilt is set to
  :math:`\varepsilon(t + dt) L_y` and every vertex streams affinely,
  :math:`\Delta x = [\varepsilon(t + dt) - \varepsilon(t)]\, y` (SLLOD-like: the substrate frame
  follows the imposed shear, so the bulk is sheared at any frequency).
* ``"clamped"`` → ``mode="clamped"``: the clamped vertices follow
  :math:`x_\mathrm{ref} + \varepsilon(t)(y_\mathrm{ref} - y_\mathrm{mid})`; the other vertices
  are *not* streamed, they follow through the tissue's forces. For the step strain the
  protocol first deforms the whole tissue affinely (:meth:`Simulation.set_positions`), as the
  study did, so the bulk starts at the imposed strain. For the oscillatory shear the bulk is
  driven from the clamped layers only: with vertex friction η against a substrate a
  deformation imposed at the boundary penetrates only
  :math:`\ell \sim \sqrt{G / (\eta n_v \omega)}` (:math:`n_v \approx 2` vertices per unit area;
  with the disordered tissue's :math:`G \approx 0.05`, ℓ ≈ 1.6 at ω = 0.01 and 0.5 at ω = 0.1,
  in units of a cell's size), so in a tissue several cells tall the bulk strain is well below
  ε0 and the clamped oscillatory moduli are *not* the material's (use ``"lees_edwards"``; the
  moduli are still computed with the imposed ε0). Streaming the free vertices in clamped mode would
  need an option of the Rust ``set_shear``.

*Step strain: a jump, not a ramp.* ``set_shear(base=ε)`` applies the whole of ``base`` in the
first move after it is set (``ShearProtocol`` is relative to the state when set, and the first
move goes from 0 to ε(t + dt) = ε). In box mode that first move streams every vertex by
:math:`\varepsilon y` and tilts the box by :math:`\varepsilon L_y` in one step: an affine jump
(the forces of that one step are those of the unstrained state, an O(dt/τ) effect), so the
record's :math:`t = 0` is the end of that step. In clamped mode the affine jump is the
``set_positions`` call before the first step, which is :math:`t = 0`; from the first move on,
the clamped layers are held at ε.

Sign convention: :math:`\sigma` is the virial stress :math:`(1/A)\,\partial U/\partial\varepsilon`
(tensile positive), so a positive shear strain gives a positive elastic shear stress.

Noise reduction
---------------
*Antisymmetric pairs* (``antisymmetric=True``, default). Each ensemble member is a pair of
runs from the same prepared tissue with the same noise seed, one strained by
:math:`+\varepsilon`, one by :math:`-\varepsilon`, and the member's response is
:math:`[\sigma(+\varepsilon) - \sigma(-\varepsilon)]/2`. This removes the tissue's own
(frozen-in and slowly ageing) shear stress and every even order of the response, and, as
long as the two runs stay correlated (before rearrangements decorrelate them), most of the
active noise; once they have decorrelated it is as good as two independent runs. It is a
common-random-numbers estimator and costs two runs per member.

*Ensembles.* ``members`` can grow with motility (a sequence, one entry per motility), as in
the study ("higher motility required a higher ensemble average").

*Low-pass filtering* (oscillatory shear, ``lowpass``). The study low-pass filtered the stress
before the projection at high motility. Over whole periods the 3×3 least-squares projection
is itself a narrow-band filter at ω, so any zero-phase low-pass filter with unit gain at ω
cannot change it except through end effects; the filtered estimate is therefore reported as
a cross-check (``storage_filtered``, ``loss_filtered``) next to the unfiltered projection and
the lock-in estimate.

The honeycomb's analytic moduli (the reference the protocols are tested against) are in
:mod:`activevertex.theory.honeycomb`.
"""

from activevertex.protocols.oscillatory import OscillatoryShear, OscillatoryShearConfig, oscillatory_shear
from activevertex.protocols.relaxation import FIT_MODELS, StressRelaxation, stress_relaxation
from activevertex.protocols.shear import GEOMETRIES, ShearApparatus, prepare_tissue
from activevertex.theory.honeycomb import HoneycombModuli, honeycomb_moduli

__all__ = [
    "FIT_MODELS",
    "GEOMETRIES",
    "HoneycombModuli",
    "OscillatoryShear",
    "OscillatoryShearConfig",
    "ShearApparatus",
    "StressRelaxation",
    "honeycomb_moduli",
    "oscillatory_shear",
    "prepare_tissue",
    "stress_relaxation",
]
