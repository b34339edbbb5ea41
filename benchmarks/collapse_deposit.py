"""Column collapse (VALIDATION.md case 6) over time: run-out, height, and the failure line by three rules.

    python benchmarks/collapse_deposit.py [--dx 0.005] [--device cpu] [--alpha A] [--stress-diffusion Z]

At each sample: run-out (from the back wall) and height of the deposit, the largest speed, and the
failure line (angle from horizontal, x where it meets the top; `analysis.failure_line`) read from the
start positions of the particles whose displacement exceeds 0.1 or 0.3 of the largest, or 2 mm.
References: the aluminium-rod fits of Nguyen, Bui & Fukagawa (2015, arXiv:1512.05180), d/d0 =
4.30 a^0.72 or 1 + 3.25 a^0.96 (a > 0.65; 2.61-2.67 extrapolated to a = 0.5) and h/h0 = 1 (a < 0.65);
the Rankine wedge 45 + phi/2 = 54.9 deg meeting the top at 0.13 m.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

import warpsph
from warpsph import analysis as A
from warpsph.config import ConfigError, rechecked
from warpsph.simulation import Simulation


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, default=0.005)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--times", type=float, nargs="+", default=[0.03, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0])
    ap.add_argument("--alpha", type=float, help="soil.artificial_viscosity (default: the scene's, 0.1)")
    ap.add_argument("--stress-diffusion", type=float, help="soil.stress_diffusion (default: the scene's, 0.1)")
    args = ap.parse_args(argv)
    wp.config.quiet = True
    sc = warpsph.builtin_scene("column-collapse")
    sc.solver.dx = dx = args.dx
    if args.alpha is not None:
        sc.soil.artificial_viscosity = args.alpha
    if args.stress_diffusion is not None:
        sc.soil.stress_diffusion = args.stress_diffusion
    try:
        sc = rechecked(sc)  # the overrides checked by name and range
    except ConfigError as e:
        ap.error(str(e))
    sim = Simulation(sc, args.device)
    t0 = time.perf_counter()
    for t in args.times:
        sim.advance_to(t)
        f = sim.frame().layers["soil"]
        x0, x = f["position"] - f["displacement"], f["position"]
        u = np.linalg.norm(f["displacement"], axis=1)
        lines = []
        for rule, moved in (("u>0.1max", u), ("u>0.3max", u), ("u>2mm", (u > 0.002) + 1e-9)):
            frac = {"u>0.1max": 0.1, "u>0.3max": 0.3, "u>2mm": 0.5}[rule]
            try:
                ang, xt, _ = A.failure_line(x0, moved, dx, fraction=frac)
                lines.append(f"{rule} {ang:.1f} {xt:.3f}")
            except ValueError:
                lines.append(f"{rule} none")
        print(f"t {t:.2f} runout {x[:, 0].max() + dx / 2:.3f} H {x[:, 1].max() + dx / 2:.4f} "
              f"vmax {np.linalg.norm(f['velocity'], axis=1).max():.3g} | " + " | ".join(lines)
              + f" {time.perf_counter() - t0:.0f}s", flush=True)


if __name__ == "__main__":
    main()
