"""Ten-line tour: a free Voronoi explant with a posterior→anterior motility gradient.

The README's "Ten lines" example, as a script: it writes ``quickstart.json`` and the README's
picture, ``quickstart.png`` (the final tissue, cells coloured by shape index)::

    python examples/quickstart.py --out docs/_static
"""

import argparse
import json
import pathlib

import activevertex as av
import matplotlib
from activevertex import analysis

matplotlib.use("Agg")

p = argparse.ArgumentParser()
p.add_argument("--out", default="out")
p.add_argument("--duration", type=float, default=20.0)
a = p.parse_args()
out = pathlib.Path(a.out)
out.mkdir(parents=True, exist_ok=True)

tissue = av.Tissue.voronoi(200, aspect=3.0, seed=1)                      # a rectangular explant
x0 = tissue.vertices[:, 0].min()
field = av.motility.ExponentialGradient(m0=0.02, length=6.0, origin=(x0, 0.0))  # posterior at x0
sim = av.Simulation(tissue, av.Model(), motility=field, seed=1, t1_length=0.08)
c0 = analysis.hull_circularity(tissue.centroids())
sim.run(a.duration)
t = sim.tissue
result = {"time": sim.time, "t1": sim.t1_count, "t1_boundary": sim.counters["t1_boundary"],
          "circularity_start": float(c0), "circularity_end": float(analysis.hull_circularity(t.centroids())),
          "energy": sim.energy()}
(out / "quickstart.json").write_text(json.dumps(result, indent=2))
ax = av.plot.tissue(t, color_by="shape_index", boundary=True)
ax.set_title(f"t = {sim.time:g}: {sim.t1_count} T1 transitions, motility falling from the left")
ax.figure.set_size_inches(9, 3.6)
ax.figure.savefig(out / "quickstart.png", dpi=100, bbox_inches="tight")
print(json.dumps(result, indent=2))
