"""Pairing of fluid particles under a positive pressure (found with the rising bubble, session 17).

    python benchmarks/pairing.py --device cpu [--json out.json]

A periodic box (0.5 m, dx 2.5 cm, no gravity, no walls) of one fluid layer at a uniform gauge
pressure p0, its lattice jittered by +-5 % dx, is run for 0.6 s. Without forcing it should stay
as it is. The table gives the median distance of each particle to its nearest neighbour (in dx)
and the share of particles closer than dx/2 to one, at the end, for each case of CASES.

Swegle, Hicks & Attaway (1995): a pair of SPH particles is unstable when W'' times the stress is
positive, so under compression (p > 0) where W'' < 0: for the cubic B-spline r < 2h/3, i.e.
0.87 dx at h = 1.3 dx, 1.07 dx at 1.6 dx. Particles jittered or stirred into that range pair up
at a rate ~ sqrt(p/rho)/h, unless the viscosity (nu/h^2) damps it first.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import warp as wp

#: (label, layer, rho0 [kg/m^3], c [m/s], p0 [Pa], h/dx, nu [m^2/s], kernel)
CASES = [
    ("bubble's light fluid", "air", 100.0, 21.2132, 1470.0, 1.3, 0.01, "cubic"),
    ("same, h = 1.0 dx", "air", 100.0, 21.2132, 1470.0, 1.0, 0.01, "cubic"),
    ("same, h = 1.6 dx", "air", 100.0, 21.2132, 1470.0, 1.6, 0.01, "cubic"),
    ("same, at p0 = 0", "air", 100.0, 21.2132, 0.0, 1.3, 0.01, "cubic"),
    ("same, nu x 3", "air", 100.0, 21.2132, 1470.0, 1.3, 0.03, "cubic"),
    ("bubble's heavy fluid", "water", 1000.0, 15.0, 1470.0, 1.3, 0.01, "cubic"),
    ("heavy fluid, p0 x 10", "water", 1000.0, 15.0, 14700.0, 1.3, 0.01, "cubic"),
    ("light fluid, Wendland C2, h = 1.6 dx", "air", 100.0, 21.2132, 1470.0, 1.6, 0.01, "wendland-c2"),
    ("same, Wendland C2, h = 2.0 dx", "air", 100.0, 21.2132, 1470.0, 2.0, 0.01, "wendland-c2"),
    ("heavy fluid, p0 x 10, Wendland C2, h = 1.6 dx", "water", 1000.0, 15.0, 14700.0, 1.6, 0.01, "wendland-c2"),
]


def run_case(layer, rho0, c, p0, h_factor, nu, kernel="cubic", device="cpu", dx=0.025, size=0.5, t_end=0.6,
             seed=1):
    """(median nearest-neighbour distance / dx, share below dx/2, largest speed) after t_end."""
    from scipy.spatial import cKDTree

    from warpsph.builder import ModelBuilder, tait_density_np
    from warpsph.config import MaterialAir, MaterialWater, SolverConfig
    from warpsph.geometry import lattice
    from warpsph.solver import Solver

    b = ModelBuilder(2, dx, [0, 0], [size, size], gravity=(0.0, 0.0), periodic=[True, True], h_factor=h_factor,
                     kernel=kernel)
    kind = MaterialAir if layer == "air" else MaterialWater
    mat = kind(density=rho0, sound_speed=c, viscosity=nu, density_diffusion=0.1)
    (b.add_air if layer == "air" else b.add_water)(mat)
    x = lattice([0, 0], [size, size], dx, 2)[:, :2]
    x = x + np.random.default_rng(seed).uniform(-0.05, 0.05, x.shape) * dx
    b.add_particles(layer, x, density=tait_density_np(np.full(len(x), p0), mat))
    model = b.finalize(device)
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, 0.0], h_factor=h_factor))
    state = model.state()
    solver.initialize(state)
    solver.set_stop_time(state, t_end)
    while state.time_host() < t_end - 1e-12:
        solver.step(state, state)
    y = state.layers[layer].particle_position.numpy()[:, :2]
    nn = cKDTree(y, boxsize=size).query(y, k=2)[0][:, 1] / dx
    speed = float(np.abs(state.layers[layer].particle_velocity.numpy()).max())
    return float(np.median(nn)), float(np.mean(nn < 0.5)), speed


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    rows = []
    print("| case | rho0 | c | p0 | h/dx | nu | kernel | median spacing / dx | below dx/2 | largest speed | wall |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for label, layer, rho0, c, p0, hf, nu, kernel in CASES:
        t0 = time.perf_counter()
        med, close, speed = run_case(layer, rho0, c, p0, hf, nu, kernel, args.device)
        wall = time.perf_counter() - t0
        rows.append(dict(case=label, layer=layer, rho0=rho0, c=c, p0=p0, h_factor=hf, nu=nu, kernel=kernel, median=med,
                         below_half=close, speed=speed, wall_s=wall))
        print(f"| {label} | {rho0:g} | {c:g} | {p0:g} | {hf:g} | {nu:g} | {kernel} | {med:.2f} | {close:.0%} | {speed:.3g} m/s "
              f"| {wall:.0f} s |", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
