"""Ensemble statistics: see :mod:`activevertex.analysis.stats` (kept as an import path)."""

from activevertex.analysis.stats import mean_err

__all__ = ["mean_err"]
