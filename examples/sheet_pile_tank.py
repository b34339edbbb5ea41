"""A tank split by a thin sheet pile with different water levels on each side.

Built from the Python API (no scene file): the plate is one particle spacing
thick, and no water or pressure passes it. Prints each side's level and its
pressure error against rho g (H - y).

    python examples/sheet_pile_tank.py [--device cuda:0] [--num-frames 10] [--usd PATH] [--h5 PATH] [--quiet]
"""

import argparse

import numpy as np

import warpsph
from warpsph.io import open_recorders
from warpsph import analysis
from warpsph.config import (BlockConfig, DomainConfig, MaterialWater, OutputConfig, Scene, SceneInfo, SolverConfig,
                            WallConfig)


def make_scene(dx=0.025) -> Scene:
    return Scene(
        scene=SceneInfo(name="sheet-pile-tank", description="two water levels held apart by a thin plate"),
        domain=DomainConfig(lo=[0.0, 0.0], hi=[0.625, 0.6]),
        solver=SolverConfig(dx=dx, t_end=1.0),
        water=MaterialWater(sound_speed=20.0, artificial_viscosity=0.05, density_diffusion=0.1),
        output=OutputConfig(frames=10),
        block=[BlockConfig(lo=[0.0, 0.0], hi=[0.3, 0.4]), BlockConfig(lo=[0.325, 0.0], hi=[0.625, 0.2])],
        wall=[WallConfig(kind="box", lo=[0.0, 0.0], hi=[0.625, 0.6], open=["y+"]),
              WallConfig(kind="plate", p0=[0.3125, 0.0], p1=[0.3125, 0.6], thickness=dx)],
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--num-frames", type=int, default=10)
    ap.add_argument("--usd", default=None)
    ap.add_argument("--h5", default=None)
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    scene = make_scene()
    scene.validate()
    sim = warpsph.Simulation(scene, device=args.device)
    recorders = open_recorders(sim.output_info(), h5=args.h5, usd=args.usd)
    for k in range(args.num_frames + 1):
        if k:
            sim.advance_to(scene.solver.t_end * k / args.num_frames)
        frame = sim.frame()
        sim.check_frame(frame)
        for r in recorders:
            r.write(frame)
        if not args.quiet:
            w = frame.layers["water"]
            x, y, p = w["position"][:, 0], w["position"][:, 1], w["pressure"]
            out = []
            for side, depth in ((x < 0.3125, 0.4), (x > 0.3125, 0.2)):
                err = analysis.relative_l2(p[side], analysis.hydrostatic_pressure(y[side], depth))
                out.append(f"level {y[side].max() + scene.solver.dx / 2:.3f} m (p error {100 * err:.1f} %)")
            print(f"t = {frame.time:.2f} s  left {out[0]}  right {out[1]}")
    for r in recorders:
        r.close()
    return sim


if __name__ == "__main__":
    main()
