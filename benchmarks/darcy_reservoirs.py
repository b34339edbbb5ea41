"""Darcy column between two reservoirs (VALIDATION.md case 8, scene ``darcy-reservoirs``):
discharge against k dh/L and the linearity of the head, for several k at one time step.

    python benchmarks/darcy_reservoirs.py --device cpu [--k 1e-2 1e-3 1e-4 1e-5] [--t-end 1.2] [--former-forms] [--ramp-time 1]
        [--pore-shifting 2] [--dx 0.01 0.005 0.0025] [--kernel wendland-c2] [--h-factor 1.6]
        [--jitter 1e-4 --seed S]

--dx: a resolution series (each k at each dx; the time step scaled with dx from the scene's
6e-5 s at 5 mm, the acoustic limit). The JSON rows carry ``case`` = "darcy-reservoirs", ``dx``,
``flux_error`` = |q/(k dh/L) - 1| and ``wall_s``, which benchmarks/speed_error.py plots. The
scene's geometry is on a 2.5 mm grid (the sheet's gap 0.025 m, its face 0.0575 m): dx = 5, 2.5 and
1.25 mm. At 10 mm the column is 5 particles tall and the reservoirs do not hold their levels
(dh/L 1.14, 0.36, 0.26 in the last three frames at k = 1e-3): not a usable resolution.

--jitter J --seed S: an ensemble member; every water particle (the layer that flows here; piping_sweep.py
jitters the soil) starts moved by an independent uniform offset of up to J dx per axis (Simulation.jitter).

--former-forms: water.diffusion_correction = "hydrostatic" and water.pore_pressure_gradient =
"symmetric", the forms before session 7 (the default with soil is renormalized / difference,
docs/THEORY.md section 10).

Measured per frame, in the pore water of the column (more than 2 dx from its ends):
q = mean n v_y (the Darcy flux), the head h = p/(rho_w g) + y and its fitted gradient
i_col; dh = mean head of the free water below the column minus that above it.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import warp as wp

import warpsph
from warpsph.analysis import darcy_column_errors as measure
from warpsph.config import KERNELS, rechecked
from warpsph.simulation import Simulation


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--k", type=float, nargs="+", default=[1e-2, 1e-3, 1e-4, 1e-5])
    ap.add_argument("--dx", type=float, nargs="+", default=[None], help="particle spacings [m] (default: the scene's 5 mm)")
    ap.add_argument("--t-end", type=float, default=1.2)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--json", default=None)
    ap.add_argument("--pore-shifting", type=float, default=None, help="water.pore_shifting A (0 = off; default: the scene's; unset: 2 with soil)")
    ap.add_argument("--kernel", default=None, choices=KERNELS, help="solver.kernel (default: the scene's cubic)")
    ap.add_argument("--h-factor", type=float, default=None, help="solver.h_factor (default: the scene's)")
    ap.add_argument("--ramp-time", type=float, default=None, help="reservoir.ramp_time [s] (default: the scene's 0.2)")
    ap.add_argument("--jitter", type=float, default=0.0,
                    help="move every water particle by up to this many dx before the first step (Simulation.jitter; "
                         "an ensemble member, e.g. 1e-4)")
    ap.add_argument("--seed", type=int, default=0, help="the jitter's seed")
    ap.add_argument("--former-forms", action="store_true",
                    help="hydrostatic diffusion correction and symmetric grad p in soil (the defaults before session 7)")
    args = ap.parse_args(argv)
    if not (np.isfinite(args.jitter) and 0.0 <= args.jitter < 0.5):
        ap.error(f"--jitter = {args.jitter}: must be >= 0 and < 0.5 (in units of dx)")
    if args.seed < 0:
        ap.error(f"--seed = {args.seed}: must be >= 0")
    wp.config.log_level = wp.LOG_WARNING
    rows = []
    for k, dx in [(k, dx) for dx in args.dx for k in args.k]:
        sc = warpsph.builtin_scene("darcy-reservoirs")
        sc.soil.permeability = k
        if dx is not None:
            sc.solver.dt *= dx / sc.solver.dx
            sc.solver.dx = dx
        sc.solver.t_end = args.t_end
        if args.ramp_time is not None:
            sc.reservoir.ramp_time = args.ramp_time
        if args.former_forms:
            sc.water.diffusion_correction, sc.water.pore_pressure_gradient = "hydrostatic", "symmetric"
        if args.pore_shifting is not None:
            sc.water.pore_shifting = args.pore_shifting
        if args.kernel is not None:
            sc.solver.kernel = args.kernel
        if args.h_factor is not None:
            sc.solver.h_factor = args.h_factor
        sc = rechecked(sc)  # e.g. a negative --k: an error naming soil.permeability and its range
        sim = Simulation(sc, args.device)
        if args.jitter:
            sim.jitter("water", args.jitter * sc.solver.dx, seed=args.seed)
        t0 = time.perf_counter()
        series = []
        for j in range(1, args.frames + 1):
            t = args.t_end * j / args.frames
            sim.advance_to(t)
            m = measure(sim.frame(), sc)
            m["t"] = t
            series.append(m)
            print(f"k {k:g} dx {sc.solver.dx:g} t {t:.3f} q {m['q']:.4e} k dh/L {m['q_ref']:.4e} ratio {m['q'] / m['q_ref']:.4f} "
                  f"above {m['q_above'] / m['q_ref']:.4f} below {m['q_below'] / m['q_ref']:.4f} "
                  f"i_col {m['i_col']:.4f} dh/L {m['i_total']:.4f} head nonlinearity {m['head_nonlinearity']:.4f}",
                  flush=True)
        last = series[-max(1, args.frames // 4):]  # the last quarter: steady
        ratio = float(np.mean([m["q"] / m["q_ref"] for m in last]))
        rows.append(dict(case="darcy-reservoirs", device=args.device, dx=sc.solver.dx, flux_error=abs(ratio - 1.0),
                         gradient=float(np.mean([m["i_col"] / m["i_total"] for m in last])), k=k, former_forms=args.former_forms, ramp_time=sc.reservoir.ramp_time, pore_shifting=sim.model.layers['water'].material.pore_shifting, kernel=sc.solver.kernel, h_factor=sc.solver.h_factor, jitter=args.jitter, seed=args.seed if args.jitter else None, dt=sc.solver.dt, steps=int(sim.state.step), wall_s=time.perf_counter() - t0,
                         ratio=ratio, series=series))
        print(f"k {k:g} dx {sc.solver.dx:g}: q / (k dh/L) = {ratio:.4f} over the last quarter ({sim.state.step} steps of "
              f"{sc.solver.dt:g} s, {rows[-1]['wall_s']:.0f} s)", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
