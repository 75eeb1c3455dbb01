"""Speed and memory of the FE pantograph-catenary model (prints the figures; no assertions).

Usage: ``python benchmarks/bench_fe.py [--repeat 3] [--spans 10 20 40]``

- EN 50318 at 250 km/h, default (converged) settings: wall time, real-time factor (simulated
  seconds per wall second, build + integration + post-processing), time per step, peak
  resident memory of a fresh process (ru_maxrss) - each configuration runs in its own child
  process, on one core (OPENBLAS_NUM_THREADS=1).
- How the cost grows with the line length (10 -> 40 spans): time per step and per step per DOF.
- The floor set by the two O(n) kernels of each step, timed alone: the banded back-substitution
  (LAPACK dpbtrs) and the stiffness SpMV.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
from pantodyn.catenary.simulation import run_preset
spans = int(sys.argv[1])
r = run_preset("en50318-2002", 250.0, n_spans=spans)
steps = round(r.simulated_time / r.parameters["time_step_s"])
print(json.dumps({"spans": spans, "n_dof": r.n_dof, "wall_s": r.wall_time, "simulated_s": r.simulated_time,
                  "rtf": r.real_time_factor, "steps": steps, "us_per_step": 1e6 * r.wall_time / steps,
                  "active_set_steps": r.parameters["active_set_steps"],
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""

KERNELS = r"""
import json, sys, time
import numpy as np
from scipy.linalg import lapack
from pantodyn.catenary.dynamics import PantographOnLine, TimeIntegrator
from pantodyn.catenary.model import build_catenary
from pantodyn.catenary.preset import load_fe_preset
from pantodyn.pantograph import LumpedMassPantograph
pr = load_fe_preset("en50318-2002", n_spans=int(sys.argv[1]))
m = build_catenary(pr.catenary, 0.5)
ti = TimeIntegrator(m, [PantographOnLine(pr.pantograph, 0.0)], 69.4, 5e4, 1e-3)
b = np.random.default_rng(0).random(ti.n)
def best(f, n=300):
    out = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n): f()
        out.append((time.perf_counter() - t0) / n * 1e6)
    return min(out)
print(json.dumps({"dpbtrs_us": best(lambda: lapack.dpbtrs(ti.solver.factor, b)),
                  "spmv_us": best(lambda: ti.Kneg @ b), "n": ti.n, "window_radius": ti.local.radius}))
"""


def child(code: str, *args) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--spans", type=int, nargs="+", default=[10, 20, 40])
    args = ap.parse_args()
    print("EN 50318:2002, 250 km/h, default settings (element 0.5 m, dt 1 ms), one core")
    print(f"{'spans':>5} {'n_dof':>7} {'steps':>6} {'wall [s]':>9} {'RTF':>6} {'us/step':>8} {'ns/step/DOF':>11} "
          f"{'peak RSS [MB]':>13}  (best of {args.repeat}; median RTF)")
    for spans in args.spans:
        runs = [child(CHILD, spans) for _ in range(args.repeat)]
        best = min(runs, key=lambda r: r["wall_s"])
        med = statistics.median(r["rtf"] for r in runs)
        print(f"{spans:>5} {best['n_dof']:>7} {best['steps']:>6} {best['wall_s']:>9.2f} {best['rtf']:>6.2f} "
              f"{best['us_per_step']:>8.1f} {1e3 * best['us_per_step'] / best['n_dof']:>11.1f} "
              f"{max(r['peak_rss_mb'] for r in runs):>13.0f}  (median RTF {med:.2f})")
    print("\nper-step kernels timed alone (the floor of the step cost):")
    for spans in args.spans:
        k = child(KERNELS, spans)
        print(f"  {spans:>3} spans, n = {k['n']}: banded solve (dpbtrs) {k['dpbtrs_us']:.1f} us, "
              f"stiffness SpMV {k['spmv_us']:.1f} us, local-inverse window radius {k['window_radius']} stations")


if __name__ == "__main__":
    main()
