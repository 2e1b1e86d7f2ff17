"""Time-step bias of the study's observables: do the protocols' results depend on dt?

The work–precision benchmark measures the integrators' error on generic observables. This one
asks the question that sets the cost of a reproduction: at which dt do the study's own
measured quantities stop changing? For each dt (same seeds, same tissues) it runs

* a step-strain relaxation (``protocols.rheology.stress_relaxation``, Lees–Edwards box) and
  reports τ_s, the late stress and the T1 rate;
* an oscillatory sweep (``protocols.rheology.oscillatory_shear``) at two frequencies and
  reports G′ and G″;

each with its ensemble standard error, and the difference from the smallest dt in units of the
combined error (|z| < 2: no bias resolved at this ensemble size).

    python benchmarks/protocol_dt.py --out out/protocol_dt
    python benchmarks/protocol_dt.py --dts 0.0025 0.005 0.01 --members 6 --out out/protocol_dt
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np
from activevertex.protocols import rheology as rh


def _z(a: float, sa: float, b: float, sb: float) -> float:
    return (a - b) / math.hypot(sa, sb) if math.hypot(sa, sb) > 0 else float("nan")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dts", type=float, nargs="+", default=[0.0025, 0.005, 0.01])
    p.add_argument("--motility", type=float, nargs="+", default=[0.005, 0.01])
    p.add_argument("--omega", type=float, nargs="+", default=[0.02, 0.1])
    p.add_argument("--members", type=int, default=6)
    p.add_argument("--out", default="out/protocol_dt")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for dt in a.dts:
        t0 = time.perf_counter()
        sr = rh.stress_relaxation(motility=a.motility, strain=0.1, duration=300.0, members=a.members, n_cells=100,
                                  age_time=100.0, dt=dt, seed=0)
        t1 = time.perf_counter()
        osc = rh.oscillatory_shear(motility=a.motility, omega=a.omega, strain_amplitude=0.1, members=a.members,
                                   n_cells=100, window=300.0, transient=75.0, age_time=100.0, dt=dt, seed=0)
        t2 = time.perf_counter()
        rows.append({"dt": dt, "relax_s": t1 - t0, "osc_s": t2 - t1,
                     "tau_s": sr.tau_s.tolist(), "tau_s_err": sr.tau_s_err.tolist(),
                     "late_stress": sr.late_stress.tolist(), "late_stress_err": sr.late_stress_err.tolist(),
                     "t1_rate": sr.t1_rate.tolist(),
                     "storage": osc.storage.tolist(), "storage_err": osc.storage_err.tolist(),
                     "loss": osc.loss.tolist(), "loss_err": osc.loss_err.tolist(), "omega": osc.omega.tolist()})
        print(f"dt = {dt:g}: relaxation {t1 - t0:.0f} s, oscillatory {t2 - t1:.0f} s", flush=True)
    ref = rows[0]
    for r in rows:
        z = {}
        for key in ("tau_s", "late_stress", "storage", "loss"):
            v, e = np.asarray(r[key], float), np.asarray(r[key + "_err"], float)
            v0, e0 = np.asarray(ref[key], float), np.asarray(ref[key + "_err"], float)
            z[key] = np.vectorize(_z)(v, e, v0, e0).tolist()
        r["z_vs_smallest_dt"] = z
        print(f"dt = {r['dt']:g}: τ_s {np.round(r['tau_s'], 2)} ± {np.round(r['tau_s_err'], 2)}; "
              f"late σ {np.round(r['late_stress'], 5)}; T1 rate {np.round(r['t1_rate'], 4)}; "
              f"G' {np.round(r['storage'], 4)}; G'' {np.round(r['loss'], 4)}; z {json.dumps(z)}", flush=True)
    with open(os.path.join(a.out, "protocol_dt.json"), "w") as f:
        json.dump({"motility": a.motility, "members": a.members, "rows": rows}, f,
                  indent=1, allow_nan=True)
    print(f"wrote {a.out}/protocol_dt.json")


if __name__ == "__main__":
    main()
