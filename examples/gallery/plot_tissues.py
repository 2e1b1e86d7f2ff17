"""
Drawing tissues
===============

A periodic and a free tissue drawn with :func:`activevertex.plot.tissue`, each cell coloured
by its shape index :math:`P/\\sqrt{A}`. Periodic cells are drawn whole, unwrapped across the
box (dashed); the free tissue's boundary is highlighted. Run as a script, it writes
``plot_tissues.png``::

    python examples/gallery/plot_tissues.py --out out
"""

import argparse
import pathlib

import activevertex as av
import matplotlib.pyplot as plt
import numpy as np
from activevertex import plot

periodic = av.Tissue.voronoi(100, periodic=True, seed=1)
free = av.Tissue.voronoi(100, aspect=1.5, seed=2)

# One colour scale for both panels, so that their colours compare.
q = np.concatenate([periodic.shape_index(), free.shape_index()])
clim = (float(q.min()), float(q.max()))

fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.5), layout="constrained")
plot.tissue(periodic, left, color_by="shape_index", clim=clim, colorbar=False)
left.set_title(f"periodic, {periodic.n_cells} cells")
plot.tissue(free, right, color_by="shape_index", clim=clim, boundary=True)
right.set_title(f"free boundary, {free.n_cells} cells")

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Draw a periodic and a free tissue by shape index.")
    parser.add_argument("--out", default=".", help="output directory (default: .)")
    out = pathlib.Path(parser.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "plot_tissues.png", dpi=120)
    print(f"wrote {out / 'plot_tissues.png'}")
