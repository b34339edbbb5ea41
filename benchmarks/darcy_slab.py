"""Periodic soil slab in water (a diagnostic of the Darcy case, VALIDATION.md case 8): water
periodic along x and y with a rigid sand slab across it (e = 0.9, a third of the height), driven
by a body force g_b = g/6 along -y; no walls, no free surface, so the steady state is exact:

    q = k (g_b/g) L/L_soil (the same volume flux in the slab and in the free water),
    dp/dy = -rho g_b in free water, -rho g_b + rho g q/k in the slab (a sawtooth).

    python benchmarks/darcy_slab.py [--k 1e-3] [--t-end 1.5] [--former-forms] [--delta 0.1]

Prints, per window of t_end/6, the time-averaged mass flux per 1-cm bin against q (free water and
slab must agree) and the pressure's departure from the sawtooth. What it showed (benchmarks/NOTES.md,
session 6): with the hydrostatic diffusion correction (--former-forms) the free water carries
1.15-1.3 q while the slab carries 1.00 q (the density diffusion's own flux); with --delta 0 both
carry q. Session 7: at k = 1e-4 the slab carried 1.09 q with a 10 Pa pressure step at each face
(the implicit drag's chi without the drag weight); after that fix 0.96 q and no step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

import warpsph
from warpsph.config import rechecked
from warpsph.simulation import Simulation

G = 9.81
WIDTH, HEIGHT, SLAB = 0.03, 0.15, (0.05, 0.10)


def exact_pressure(y, g_b: float, q: float, k: float, rho: float = 1000.0):
    """The sawtooth up to a constant [Pa]."""
    s_free, s_soil = -rho * g_b, -rho * g_b + rho * G * q / k
    lo, hi = SLAB
    return np.where(y < lo, s_free * y, np.where(y < hi, s_free * lo + s_soil * (y - lo),
                                                 s_free * lo + s_soil * (hi - lo) + s_free * (y - hi)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--k", type=float, default=1e-3)
    ap.add_argument("--t-end", type=float, default=1.5)
    ap.add_argument("--delta", type=float, default=0.1, help="delta-SPH coefficient")
    ap.add_argument("--former-forms", action="store_true",
                    help="hydrostatic diffusion correction and symmetric grad p in soil (the defaults before session 7)")
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    g_b = G / 6
    sc = warpsph.builtin_scene("darcy-column")
    sc.soil.permeability, sc.soil.void_ratio = args.k, 0.9
    sc.solver.gravity, sc.solver.t_end, sc.solver.dt = [0.0, -g_b], args.t_end, 6e-5
    sc.water.sound_speed, sc.water.density_diffusion = 25.0, args.delta
    if args.former_forms:
        sc.water.diffusion_correction, sc.water.pore_pressure_gradient = "hydrostatic", "symmetric"
    sc.domain.hi = [WIDTH, HEIGHT]
    for b in sc.block:
        b.lo, b.hi = ([0.0, 0.0], [WIDTH, HEIGHT]) if b.layer == "water" else ([0.0, SLAB[0]], [WIDTH, SLAB[1]])
    sc = rechecked(sc)
    q_ref = args.k * g_b / G * HEIGHT / (SLAB[1] - SLAB[0])
    sim = Simulation(sc, args.device)
    edges = np.linspace(0.0, HEIGHT, 16)
    windows, acc, n_acc, t0 = 6, None, 0, time.perf_counter()
    for j in range(1, 100 * windows + 1):
        t = args.t_end * j / (100 * windows)
        sim.advance_to(t)
        w = sim.frame().layers["water"]
        y = w["position"][:, 1]
        which = np.digitize(y, edges) - 1
        mflux = np.bincount(which, w["mass"] * w["velocity"][:, 1], minlength=15)[:15]
        dp = w["pressure"] - exact_pressure(y, g_b, q_ref, args.k)
        dp -= dp.mean()
        dpb = np.bincount(which, dp, minlength=15)[:15] / np.maximum(np.bincount(which, minlength=15)[:15], 1)
        row = np.concatenate([-mflux / (WIDTH * (edges[1] - edges[0]) * 1000.0 * q_ref), dpb])
        acc, n_acc = (row if acc is None else acc + row), n_acc + 1
        if j % 100 == 0:
            a = acc / n_acc
            print(f"t <= {t:.2f} s ({time.perf_counter() - t0:.0f} s) mass flux / q per 1-cm bin: "
                  + " ".join(f"{v:.3f}" for v in a[:15]), flush=True)
            print("    p - sawtooth [Pa]: " + " ".join(f"{v:+.1f}" for v in a[15:]), flush=True)
            acc, n_acc = None, 0


if __name__ == "__main__":
    main()
