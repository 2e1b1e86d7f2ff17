"""Protocols: the study's numerical experiments, each returning a frozen result with the
data, ``.plot()`` and ``.to_dict()``.

>>> from activevertex.protocols import explant
>>> r = explant.rounding(n_cells=20, duration=20.0, interval=10.0, members=1)   # doctest: +SKIP
>>> r.circularity.shape                                                         # doctest: +SKIP
(3, 3)

Modules: :mod:`~activevertex.protocols.explant` (bulging, rounding, T1 counts),
:mod:`~activevertex.protocols.bulk` (periodic-box overlap and Green–Kubo),
:mod:`~activevertex.protocols.rheology` (its :mod:`~activevertex.protocols.relaxation`,
:mod:`~activevertex.protocols.oscillatory` and :mod:`~activevertex.protocols.shear`),
:mod:`~activevertex.protocols.pulsed`, :mod:`~activevertex.protocols.limb`. Every protocol is
registered once (:mod:`activevertex.protocols._registry`); what they share (seeds, the result
base, the parameter vocabulary, configs) is in :mod:`activevertex.protocols._base`, their
divergence policies in :mod:`activevertex.protocols._runner`. Each protocol's default time
step is :data:`STEP` of its family (chosen by the time-step study; see the integrators guide).
"""

from activevertex.protocols import bulk, explant, limb, oscillatory, pulsed, relaxation, rheology, shear
from activevertex.protocols._base import STEP
from activevertex.protocols._registry import REGISTRY, ProtocolSpec
from activevertex.protocols.bulk import green_kubo, overlap, record_bulk
from activevertex.protocols.explant import bulging, rounding, t1_counts
from activevertex.protocols.limb import LimbBudConfig, limb_bud
from activevertex.protocols.oscillatory import OscillatoryShearConfig, oscillatory_shear
from activevertex.protocols.pulsed import bulk_rotation, pulsed_forcing
from activevertex.protocols.relaxation import stress_relaxation
from activevertex.theory.honeycomb import honeycomb_moduli

__all__ = [
    "REGISTRY",
    "STEP",
    "LimbBudConfig",
    "OscillatoryShearConfig",
    "ProtocolSpec",
    "bulging",
    "bulk",
    "bulk_rotation",
    "explant",
    "green_kubo",
    "honeycomb_moduli",
    "limb",
    "limb_bud",
    "oscillatory",
    "oscillatory_shear",
    "overlap",
    "pulsed",
    "pulsed_forcing",
    "record_bulk",
    "relaxation",
    "rheology",
    "rounding",
    "shear",
    "stress_relaxation",
    "t1_counts",
]
