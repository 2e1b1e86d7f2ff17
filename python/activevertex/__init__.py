"""activevertex: active vertex models of tissue, with a Rust core.

>>> import activevertex as av
>>> t = av.Tissue.voronoi(50, seed=1)
>>> sim = av.Simulation(t, av.Model(), motility=0.02, seed=1)
>>> sim.run(0.5)
>>> sim.tissue.n_cells
50
"""

from activevertex import analysis, ensemble, io, motility, plot, testing, theory, tracking
from activevertex._core import __version__
from activevertex.exceptions import ActiveVertexError, InvalidMeshError, SimulationDivergedError
from activevertex.model import Model
from activevertex.simulation import Simulation
from activevertex.tissue import Tissue

__all__ = [
    "ActiveVertexError",
    "InvalidMeshError",
    "Model",
    "Simulation",
    "SimulationDivergedError",
    "Tissue",
    "__version__",
    "analysis",
    "ensemble",
    "io",
    "motility",
    "plot",
    "testing",
    "theory",
    "tracking",
]
