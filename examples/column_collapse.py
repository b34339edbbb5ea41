"""Granular column collapse (Bui et al. 2008 aluminium bars), plane strain.

    python examples/column_collapse.py [--device cuda:0] [--num-frames 20] [--dx 0.0025] [--usd PATH] [--h5 PATH] [--quiet]

Writes stress (as 9 components), plastic strain and displacement of the soil in
both outputs, and prints the run-out, the height and the early failure-line angle.
"""

import argparse

import numpy as np

import warpsph
from warpsph.io import open_recorders
from warpsph import analysis


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--num-frames", type=int, default=20)
    ap.add_argument("--dx", type=float, default=None, help="particle spacing [m] (default: the scene's)")
    ap.add_argument("--t-end", type=float, default=None, help="end time [s] (default: the scene's 1 s)")
    ap.add_argument("--usd", default=None)
    ap.add_argument("--h5", default=None)
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    scene = warpsph.builtin_scene("column-collapse")
    if args.dx:
        scene.solver.dx = args.dx
    sim = warpsph.Simulation(scene, device=args.device)
    recorders = open_recorders(sim.output_info(), h5=args.h5, usd=args.usd)
    t_end = scene.solver.t_end if args.t_end is None else args.t_end
    dx = scene.solver.dx
    for k in range(args.num_frames + 1):
        if k:
            sim.advance_to(t_end * k / args.num_frames)
        frame = sim.frame()
        sim.check_frame(frame)
        for r in recorders:
            r.write(frame)
        soil = frame.layers["soil"]
        if not args.quiet:
            x = soil["position"]
            line = ""
            if frame.time > 0 and np.linalg.norm(soil["displacement"], axis=1).max() < 0.02:
                ang, xt, _ = analysis.failure_line(x - soil["displacement"], np.linalg.norm(soil["velocity"], axis=1),
                                                   dx)
                line = f"  failure line {ang:.1f} deg (Rankine {45 + scene.soil.friction_angle / 2:.1f}), top x {xt:.3f} m"
            print(f"t = {frame.time:.3f} s  run-out {x[:, 0].max() + dx / 2:.3f} m  "
                  f"height {x[:, 1].max() + dx / 2:.3f} m{line}")
    for r in recorders:
        r.close()
    return sim


if __name__ == "__main__":
    main()
