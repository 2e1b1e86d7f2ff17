"""The study's Fig. 3: timescales side by side and pulsed patterned forcing with its theory.

    python examples/fig3_pulsed.py --quick --out out     # about a minute (runs Fig. 2 first if out/fig2.json is missing)
    python examples/fig3_pulsed.py --out out             # paper scale

Writes ``out/fig3.png`` and ``out/fig3.json``; see ``activevertex.figures.fig3``.
"""

from activevertex.figures import main

if __name__ == "__main__":
    main("fig3")
