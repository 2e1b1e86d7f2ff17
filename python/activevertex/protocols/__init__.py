"""Protocols: the study's numerical experiments, each returning a frozen result with the
data, ``.plot()`` and ``.to_dict()``.

>>> from activevertex.protocols import explant
>>> r = explant.rounding(n_cells=20, duration=20.0, interval=10.0, seeds=1)   # doctest: +SKIP
>>> r.circularity.shape                                                       # doctest: +SKIP
(3, 3)
"""

from activevertex.protocols import explant, limb, pulsed, rheology
from activevertex.protocols.explant import bulging, green_kubo, overlap, record_bulk, rounding, t1_counts
from activevertex.protocols.limb import limb_bud
from activevertex.protocols.pulsed import bulk_rotation, pulsed_forcing
from activevertex.protocols.rheology import honeycomb_moduli, oscillatory_shear, stress_relaxation

__all__ = [
    "bulging",
    "bulk_rotation",
    "explant",
    "green_kubo",
    "honeycomb_moduli",
    "limb",
    "limb_bud",
    "oscillatory_shear",
    "overlap",
    "pulsed",
    "pulsed_forcing",
    "record_bulk",
    "rheology",
    "rounding",
    "stress_relaxation",
    "t1_counts",
]
