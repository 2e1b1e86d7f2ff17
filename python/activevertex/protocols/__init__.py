"""Protocols: the study's numerical experiments, each returning a frozen result with the
data, ``.plot()`` and ``.to_dict()``.

>>> from activevertex.protocols import explant
>>> r = explant.rounding(n_cells=20, duration=20.0, interval=10.0, seeds=1)   # doctest: +SKIP
>>> r.circularity.shape                                                       # doctest: +SKIP
(3, 3)
"""

from activevertex.protocols import explant, rheology
from activevertex.protocols.explant import bulging, green_kubo, overlap, record_bulk, rounding, t1_counts
from activevertex.protocols.rheology import honeycomb_moduli, oscillatory_shear, stress_relaxation

__all__ = [
    "bulging",
    "explant",
    "green_kubo",
    "honeycomb_moduli",
    "oscillatory_shear",
    "overlap",
    "record_bulk",
    "rheology",
    "rounding",
    "stress_relaxation",
    "t1_counts",
]
