"""
From tyssue and back
====================

Convert a tyssue sheet to an activevertex tissue, run it here with motility and T1
transitions, and convert the result back to tyssue, with the mechanics written in tyssue's
columns (``K_A = 2λ``, ``K_P = 2β``, ``P0 = 0``, ``Λ = 2γ``).

Where tyssue is installed the sheet is tyssue's own ``Sheet.planar_sheet_2d``; without it (or
without its optional C++ extension, which that generator imports) the sheet's datasets are made
from an activevertex tissue, so the example runs with pandas alone
(``pip install "activevertex[interop]"``).
"""

import activevertex as av
import numpy as np
from activevertex import interop

# %%
# A tyssue sheet
# --------------
# tyssue's hexagonal sheet has open faces at its border: ``sanitize(trim_borders=True)``
# removes them, as tyssue's own examples do.
try:
    from tyssue import PlanarGeometry, Sheet

    sheet = Sheet.planar_sheet_2d("sheet", 12, 12, 1.0, 1.0)
    sheet.sanitize(trim_borders=True)
    PlanarGeometry.update_all(sheet)
    made_by = "tyssue's planar_sheet_2d"
except ImportError:
    sheet = interop.to_tyssue(av.Tissue.voronoi(100, seed=2))
    made_by = "to_tyssue (tyssue's generator not available)"
print(f"sheet from {made_by}: {type(sheet).__name__}")

# %%
# Into activevertex, and a run
# ----------------------------
# The cells follow the face table's rows; a Sheet and its datasets convert alike.
tissue = interop.from_tyssue(sheet)
print(tissue, f"mean area {tissue.areas().mean():.3f}")
model = av.Model()  # λ = A0 = 1, β = 0.1, γ = −0.74 (p0 = 3.7)
sim = av.Simulation(tissue, model, motility=0.02, seed=1, t1_length=0.08)
sim.run(20.0)
print(f"after t = {sim.time:g}: {sim.t1_count} T1 transitions, energy {model.energy(sim.tissue):.4f}")

# %%
# Back to tyssue
# --------------
# With the model, the sheet carries tyssue's parameter columns; tyssue's
# ``FaceAreaElasticity + PerimeterElasticity + LineTension`` then gives our energy and forces.
out = interop.to_tyssue(sim.tissue, model)
back = interop.from_tyssue(out)
same = np.array_equal(back.vertices, sim.tissue.vertices) and all(
    np.array_equal(a, b) for a, b in zip(back.cells, sim.tissue.cells))
print(f"round trip exact: {same}")
if not isinstance(out, dict):
    tyssue_model = interop.tyssue_model()
    e_ty = float(tyssue_model.compute_energy(out))
    f_ty = -tyssue_model.compute_gradient(out).to_numpy()
    print(f"tyssue energy {e_ty:.10f}, ours {model.energy(sim.tissue):.10f}; "
          f"max force difference {np.abs(f_ty - model.forces(sim.tissue)).max():.1e}")
