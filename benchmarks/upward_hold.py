"""Upward seepage at a constant head: the soil's sigma'_yy and the pore water's head by row.

    python benchmarks/upward_hold.py --device cpu --void-ratio 0.6 --head 0.08 --t-end 1.5 [--former-forms]

The `upward-seepage` scene with its reservoirs ramped to the head difference H over 0.5 s and then
held (i ~ H/L, L = 0.1 m). Prints each 0.1 s the column top's mean heave, the soil's largest speed,
sigma'_yy averaged over rows of 2 dx (by initial height, base to top) and the water's head
p/(rho_w g) + y averaged over 2 cm bins in the column, with the effective stress that Terzaghi's
balance gives at the base, -(1 - i/i_c) gamma' L, at the end. A column that heaves while its
sigma' is well below zero is lifted by something other than the seepage force.
"""

from __future__ import annotations

import argparse

import numpy as np
import warp as wp

import warpsph
from warpsph.config import PORE_PRESSURE_GRADIENTS, rechecked
from warpsph.simulation import Simulation


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--void-ratio", type=float, default=0.6)
    ap.add_argument("--head", type=float, default=0.08, help="head difference H held after 0.5 s [m]")
    ap.add_argument("--t-end", type=float, default=1.5)
    ap.add_argument("--former-forms", action="store_true", help="hydrostatic diffusion correction and symmetric "
                    "grad p (the scene's choice until session 12); default: the scene's seepage forms ('auto')")
    ap.add_argument("--gradient", default=None, choices=PORE_PRESSURE_GRADIENTS,
                    help="water.pore_pressure_gradient, with the renormalized diffusion correction (overrides "
                    "--former-forms' choice of it)")
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    sc = warpsph.builtin_scene("upward-seepage")
    sc.soil.void_ratio = args.void_ratio
    if args.former_forms:
        sc.water.diffusion_correction, sc.water.pore_pressure_gradient = "hydrostatic", "symmetric"
    if args.gradient is not None:
        sc.water.diffusion_correction, sc.water.pore_pressure_gradient = "renormalized", args.gradient
    res = sc.reservoir
    wu, wd = res.upstream[1] - res.upstream[0], res.downstream[1] - res.downstream[0]
    res.level_end = res.level - args.head / (1.0 + wd / wu)  # the downstream fall that makes H (mass kept)
    res.ramp_time = 0.5
    sc.solver.t_end = args.t_end
    sc = rechecked(sc)
    sim = Simulation(sc, args.device)
    soil = [b for b in sc.block if b.layer == "soil"][0]
    dx = sc.solver.dx
    rows = np.arange(soil.lo[1], soil.hi[1] + 1e-9, 2 * dx)
    e = sc.soil.void_ratio
    i_c = (sc.soil.specific_gravity - 1.0) / (1.0 + e)
    gamma_sub = i_c * sc.water.density * 9.81
    frames = max(1, int(round(args.t_end / 0.1)))
    for k in range(1, frames + 1):
        t = args.t_end * k / frames
        sim.advance_to(t)
        fr = sim.frame()
        w, s = fr.layers["water"], fr.layers["soil"]
        xw, yw = w["position"][:, 0], w["position"][:, 1]
        head = w["pressure"] / (sc.water.density * 9.81) + yw
        y0 = s["position"][:, 1] - s["displacement"][:, 1]
        top = y0 > soil.hi[1] - dx
        sig = s["stress"][:, 4]
        prof_s = [float(np.mean(sig[(y0 >= a) & (y0 < b)])) for a, b in zip(rows[:-1], rows[1:])]
        inside = (xw > soil.lo[0]) & (xw < soil.hi[0])
        bins = np.arange(soil.lo[1] - 0.045, soil.hi[1] + 0.055, 0.02)
        prof_h = [float(np.mean(head[inside & (yw >= a) & (yw < a + 0.02)])) for a in bins[:-1]]
        print(f"t {t:.2f} heave {np.mean(s['displacement'][top, 1]) * 1e3:.3f} mm  "
              f"max soil speed {np.abs(s['velocity']).max():.4f} m/s", flush=True)
        print("  sigma'_yy by row (base -> top) [Pa]:", " ".join(f"{v:7.1f}" for v in prof_s), flush=True)
        print(f"  head by 2 cm (y {bins[0]:.3f} -> {bins[-1]:.3f}) [mm]:", " ".join(f"{v * 1e3:6.1f}" for v in prof_h),
              flush=True)
    print(f"Terzaghi's base sigma' at i = H/L: {-(1.0 - args.head / 0.1 / i_c) * gamma_sub * 0.1:.1f} Pa "
          f"(i_c = {i_c:.4f})")


if __name__ == "__main__":
    main()
