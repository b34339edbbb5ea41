"""2-D dam break (Koshizuka & Oka 1996): a water column collapses in a tank.

    python examples/dam_break.py [--device cuda:0] [--num-frames 40] [--usd out/dam.usdc] [--h5 out/dam.h5] [--quiet]

Prints the front position Z = x/L against the experiment at each frame.
"""

import argparse

import numpy as np

import warpsph
from warpsph.io import open_recorders
from warpsph import analysis


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--num-frames", type=int, default=40)
    ap.add_argument("--t-end", type=float, default=None, help="end time [s] (default: the scene's 0.4 s)")
    ap.add_argument("--usd", default=None, help="write a USD animation to this path")
    ap.add_argument("--h5", default=None, help="write HDF5 frames to this path")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)

    scene = warpsph.builtin_scene("dam-break")
    sim = warpsph.Simulation(scene, device=args.device)
    recorders = open_recorders(sim.output_info(), h5=args.h5, usd=args.usd)
    L = 0.146
    scale = np.sqrt(2 * 9.81 / L)
    T_ref, Z_ref = analysis.dam_break_reference()
    t_end = scene.solver.t_end if args.t_end is None else args.t_end
    for k in range(args.num_frames + 1):
        if k:
            sim.advance_to(t_end * k / args.num_frames)
        frame = sim.frame()
        sim.check_frame(frame)
        for r in recorders:
            r.write(frame)
        if not args.quiet:
            T = frame.time * scale
            Z = analysis.dam_break_front(frame.layers["water"]["position"], scene.solver.dx) / L
            ref = np.interp(T, T_ref, Z_ref) if T <= T_ref[-1] else float("nan")
            print(f"t = {frame.time:.4f} s  T = {T:.3f}  front Z = {Z:.3f}  experiment {ref:.3f}")
    for r in recorders:
        r.close()
    return sim


if __name__ == "__main__":
    main()
