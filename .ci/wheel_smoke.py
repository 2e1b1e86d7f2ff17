"""Smoke test of an installed wheel: import it, run a short noisy simulation with T1s, convert the
result to tyssue's datasets and back (the interop extra)."""

import pathlib
import sys

import activevertex as av
import numpy as np
from activevertex import interop

core = pathlib.Path(av._core.__file__)
assert "site-packages" in core.parts, f"activevertex imported from {core}, not from the installed wheel"
assert "abi3" in core.name, f"the extension module {core.name} is not the abi3 build"
tissue = av.Tissue.voronoi(60, seed=1)
model = av.Model()
sim = av.Simulation(tissue, model, motility=0.02, seed=1, t1_length=0.08)
sim.run(5.0)
t = sim.tissue
t.validate()
err = av.testing.check_forces(t, model)
assert sim.t1_count > 0 and err < 1e-6, (sim.t1_count, err)
back = interop.from_tyssue(interop.to_tyssue(t, model, as_sheet=False))
assert np.array_equal(back.vertices, t.vertices) and back.box == t.box
print(f"wheel check: activevertex {av.__version__} on Python {sys.version.split()[0]} from {core.name}: "
      f"{sim.t1_count} T1s in t = {sim.time:g}, force check {err:.1e}")
