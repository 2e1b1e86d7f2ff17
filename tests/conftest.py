import activevertex as av
import numpy as np
import pytest


@pytest.fixture
def disordered_free():
    """A Voronoi explant after a little motion (not at the Voronoi state)."""
    sim = av.Simulation(av.Tissue.voronoi(80, aspect=1.5, seed=3), av.Model(), motility=0.01, seed=4)
    sim.run(0.25)
    return sim.tissue


@pytest.fixture
def disordered_periodic():
    sim = av.Simulation(av.Tissue.voronoi(64, periodic=True, seed=5), av.Model(), motility=0.01, seed=6)
    sim.run(0.25)
    return sim.tissue


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
