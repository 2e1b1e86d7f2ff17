"""The study's Fig. 1 (explants, rounding, overlap, Green-Kubo) and its T1-count figure.

    python examples/fig1_explants.py --quick --out out     # about two minutes
    python examples/fig1_explants.py --out out             # study-scale sizes and ensembles

Writes ``out/fig1.png``, ``out/fig1.json`` and ``out/fig1_details.json``; see
``activevertex.figures.fig1``.
"""

from activevertex.figures import main

if __name__ == "__main__":
    main("fig1")
