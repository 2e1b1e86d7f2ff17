"""The study's Fig. 2: shear rheology (step-strain stress relaxation and oscillatory shear).

    python examples/fig2_rheology.py --quick --out out     # about 2.3 minutes of one core
    python examples/fig2_rheology.py --out out             # paper scale (about 40 minutes)

Writes ``out/fig2.png`` and ``out/fig2.json``; see ``activevertex.figures.fig2``.
"""

from activevertex.figures import main

if __name__ == "__main__":
    main("fig2")
