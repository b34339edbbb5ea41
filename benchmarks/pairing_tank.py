"""Pairing in a built-in scene: the nearest-neighbour spacing of each layer over time.

    python benchmarks/pairing_tank.py --device cpu [--scene sheet-pile-loose] [--kernel wendland-c2 --h-factor 1.6]
        [--times 0.05 0.2 0.4 0.6]

At each time it prints, per layer, the median distance of a particle to its nearest neighbour (in dx)
and the share closer than dx/2 to one; water is split into free water (porosity > 0.99) and pore
water where the scene has soil. A lattice reads 1.00 dx and 0 %; pairs (benchmarks/pairing.py,
the cubic spline's compressive instability) pull the median down and the share up.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp


def spacing(x, dx):
    """Each point's distance to its nearest neighbour, in dx (the first two coordinates of x)."""
    from scipy.spatial import cKDTree

    x = x[:, :2]
    return cKDTree(x).query(x, k=2)[0][:, 1] / dx


def main(argv=None):
    import warpsph
    from warpsph.config import KERNELS, rechecked
    from warpsph.params import ConfigError
    from warpsph.simulation import Simulation

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--scene", default="sheet-pile-loose")
    ap.add_argument("--kernel", default=None, choices=KERNELS)
    ap.add_argument("--h-factor", type=float, default=None)
    ap.add_argument("--times", type=float, nargs="+", default=[0.05, 0.2, 0.4, 0.6])
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    sc = warpsph.builtin_scene(args.scene)
    if args.kernel is not None:
        sc.solver.kernel = args.kernel
    if args.h_factor is not None:
        sc.solver.h_factor = args.h_factor
    try:
        sc = rechecked(sc)
    except ConfigError as exc:  # e.g. Wendland below 1.5 dx: the field and its range
        ap.error(str(exc))
    sim = Simulation(sc, args.device)
    dx = sc.solver.dx
    t0 = time.perf_counter()
    print(f"{args.scene}, kernel {sc.solver.kernel}, h = {sc.solver.h_factor} dx")
    for t in args.times:
        sim.advance_to(t)
        parts = []
        for name, lay in sim.frame().layers.items():
            d = spacing(lay["position"], dx)
            groups = [(name, np.ones(len(d), bool))]
            if name == "water" and "porosity" in lay:
                free = lay["porosity"] > 0.99
                groups = [("free water", free), ("pore water", ~free)]
            for label, sel in groups:
                if sel.any():
                    parts.append(f"{label} {np.median(d[sel]):.2f} dx, {np.mean(d[sel] < 0.5):.1%} below dx/2")
        print(f"t {t:g} s: " + "; ".join(parts) + f" ({sim.state.step} steps, {time.perf_counter() - t0:.0f} s)",
              flush=True)


if __name__ == "__main__":
    main()
