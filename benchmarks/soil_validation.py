"""Soil cases at several resolutions: geostatic column errors, column collapse.

    python benchmarks/soil_validation.py --device cuda:0 [--large]

Geostatic: sigma_v and sigma_h errors (relative L2) and residual kinetic energy
after damping. Column collapse (Bui et al. 2008): early failure-line angle and
its top intersection, run-out and final height at t = 1 s, against the Rankine
wedge (45 + phi/2) and, for the deposit, the true-2-D aluminium-rod fits of Nguyen,
Bui & Fukagawa (2015, arXiv:1512.05180): h/h0 = 1 for a = h0/d0 < 0.65, and
d/d0 = 4.30 a^0.72 or 1 + 3.25 a^0.96 for a > 0.65 (here extrapolated to a = 0.5);
beside them the quasi-2-D sand scaling (L_f - L_0)/L_0 = 1.2 a of Lube et al. (2005).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import warp as wp

import warpsph
from warpsph import analysis as A
from warpsph.simulation import Simulation

G = 9.81


def geostatic(device, ns):
    rows = []
    for n in ns:
        sc = warpsph.builtin_scene("geostatic")
        sc.solver.dx = 1.0 / n
        sim = Simulation(sc, device)
        t0 = time.perf_counter()
        sim.advance_to(sc.solver.t_end)
        wall = time.perf_counter() - t0
        f = sim.frame().layers["soil"]
        y = f["position"][:, 1]
        s = f["stress"].reshape(-1, 3, 3)
        sv = -sc.soil.particle_density * G * (1.0 - y)
        sh = sc.soil.poisson_ratio / (1 - sc.soil.poisson_ratio) * sv
        lm = sim.model.layers["soil"]
        rows.append(dict(n=n, particles=lm.count, steps=sim.state.step, wall_s=wall,
                         err_sigma_v=A.relative_l2(s[:, 1, 1], sv), err_sigma_h=A.relative_l2(s[:, 0, 0], sh),
                         ke_over_mgHN=A.kinetic_energy(f["velocity"], lm.particle_mass) / (lm.particle_mass * G * lm.count)))
    return rows


def collapse(device, dxs):
    rows = []
    for dx in dxs:
        sc = warpsph.builtin_scene("column-collapse")
        sc.solver.dx = dx
        sim = Simulation(sc, device)
        t0 = time.perf_counter()
        sim.advance_to(0.03)
        f = sim.frame().layers["soil"]
        ang, xt, _ = A.failure_line(f["position"] - f["displacement"], np.linalg.norm(f["velocity"], axis=1), dx)
        status = "ok"
        try:
            sim.advance_to(1.0)
        except warpsph.InstabilityError as exc:
            status = str(exc)
        wall = time.perf_counter() - t0
        x = sim.frame().layers["soil"]["position"]
        rows.append(dict(dx=dx, particles=sim.model.layers["soil"].count, steps=sim.state.step, wall_s=wall,
                         failure_angle_deg=ang, failure_top_x=xt, runout_m=float(x[:, 0].max() + dx / 2),
                         height_m=float(x[:, 1].max() + dx / 2), status=status))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--large", action="store_true")
    ap.add_argument("--out", default="benchmarks/out")
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    os.makedirs(args.out, exist_ok=True)
    from validation import table  # noqa: PLC0415  (same folder)

    dev = wp.get_device(args.device)
    dname = dev.name if dev.is_cuda else "cpu (1 thread)"
    res = {"geostatic": geostatic(args.device, [20, 40, 80] if args.large else [20, 40]),
           "column-collapse": collapse(args.device, [0.005, 0.0025, 0.00125] if args.large else [0.005, 0.0025])}
    for name, rows in res.items():
        print(table(name, rows, dname), flush=True)
    print(f"\nRankine failure line 45 + phi/2 = {45 + 19.8 / 2:.1f} deg, top at x = 0.130 m; "
          f"aluminium-rod run-out (Nguyen et al. 2015, extrapolated to a = 0.5) d = d0 x "
          f"{4.30 * 0.5**0.72:.2f}-{1 + 3.25 * 0.5**0.96:.2f} = {0.2 * 4.30 * 0.5**0.72:.3f}-{0.2 * (1 + 3.25 * 0.5**0.96):.3f} m, "
          f"final height h0 = 0.100 m; quasi-2-D sands (Lube et al. 2005) L_0 (1 + 1.2 a) = {0.2 * (1 + 1.2 * 0.5):.3f} m")
    with open(os.path.join(args.out, "soil_validation.json"), "w") as fh:
        json.dump({"device": dname, "precision": warpsph.PRECISION, "results": res}, fh, indent=1)


if __name__ == "__main__":
    main()
