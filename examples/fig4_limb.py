"""The study's Fig. 4d: four motility hotspots on a compressed sheet (limb-bud initiation).

    python examples/fig4_limb.py --quick --out out     # about half a minute on one core
    python examples/fig4_limb.py --out out             # paper scale, three members

Writes ``out/fig4.png`` and ``out/fig4.json``; see ``activevertex.figures.fig4`` and, for the
parameter choices, ``activevertex.protocols.limb``.
"""

from activevertex.figures import main

if __name__ == "__main__":
    main("fig4")
