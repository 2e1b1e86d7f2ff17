import activevertex as av
import numpy as np
import pytest


@pytest.fixture
def disordered_free():
    """A Voronoi explant after a little motion (not at the Voronoi state), one whose relaxation
    without noise and T1 keeps every edge: in many such explants an edge shrinks through zero
    length, and a run with T1 off then stops (as it must)."""
    sim = av.Simulation(av.Tissue.voronoi(80, aspect=1.5, seed=3), av.Model(), motility=0.01, seed=7)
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
