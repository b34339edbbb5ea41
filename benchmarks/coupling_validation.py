"""Soil-water coupling validation at larger sizes (VALIDATION.md cases 7-8).

    python benchmarks/coupling_validation.py --device cuda:0 --out DIR

- submerged-soil at dx = 5, 2.5, 1.25 mm to t = 0.5 s: pore-pressure and
  effective-stress profile errors (warpsph.analysis.submerged_errors), wall time;
- darcy-column at dx = 2.5 mm for k = 1e-2 ... 1e-5 m/s at dt = 5e-5 s: flux error.
Prints a markdown table last; writes coupling_validation.json under --out.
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


def run(sc, device):
    t0 = time.perf_counter()
    sim = Simulation(sc, device, graph=str(device).startswith("cuda"))
    sim.advance_to(sc.solver.t_end)
    wp.synchronize_device(device)
    wall = time.perf_counter() - t0
    return sim, wall


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--out", default=".")
    ap.add_argument("--dx", type=float, nargs="+", default=[0.005, 0.0025, 0.00125])
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    name = wp.get_device(args.device).name if wp.get_device(args.device).is_cuda else "cpu"
    rows = []
    for dx in args.dx:
        sc = warpsph.builtin_scene("submerged-soil")
        sc.solver.dx = dx
        sim, wall = run(sc, args.device)
        err = A.submerged_errors(sim.frame(), sc, 0.2, 0.1)
        n = sim.model.particle_count
        rows.append(dict(case="submerged-soil", dx=dx, particles=n, steps=sim.state.step, wall_s=wall,
                         particle_steps_per_s=n * sim.state.step / wall, **err))
        print(json.dumps(rows[-1]), flush=True)
    for k in (1e-2, 1e-3, 1e-4, 1e-5):
        sc = warpsph.builtin_scene("darcy-column")
        sc.solver.dx = 0.0025
        sc.solver.dt = 5.0e-5  # the acoustic limit at this dx (the explicit drag limit at k = 1e-5: 2.7e-6 s)
        sc.soil.permeability = k
        sim, wall = run(sc, args.device)
        q = float(np.mean(sim.frame().layers["water"]["darcy_flux"][:, 0]))
        rows.append(dict(case="darcy-column", dx=0.0025, k=k, steps=sim.state.step, wall_s=wall,
                         flux_error=abs(q - k) / k))
        print(json.dumps(rows[-1]), flush=True)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "coupling_validation.json"), "w") as fh:
        json.dump(dict(device=name, rows=rows), fh, indent=1)
    print(f"\nsubmerged soil at rest (t = 0.5 s), {name}")
    print("| dx [mm] | particles | steps | pore pressure L2 | sigma'_v L2 | max displacement [m] | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        if r["case"] == "submerged-soil":
            print(f"| {r['dx'] * 1e3:g} | {r['particles']:,} | {r['steps']} | {r['pore_pressure']:.2%} | "
                  f"{r['effective_stress']:.2%} | {r['max_displacement']:.2e} | {r['wall_s']:.1f} |")
    print(f"\nDarcy column (rigid skeleton, i = 1, dt = 5e-5 s), {name}")
    print("| k [m/s] | steps | flux error | wall [s] |")
    print("|---|---|---|---|")
    for r in rows:
        if r["case"] == "darcy-column":
            print(f"| {r['k']:g} | {r['steps']} | {r['flux_error']:.2e} | {r['wall_s']:.1f} |")


if __name__ == "__main__":
    main()
