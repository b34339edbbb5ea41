"""How far each particle moves per step against the float32 ulp of its position, from an HDF5 run.

    python benchmarks/ulp_moves.py OUT/sheet-pile-dense.h5 [--frames 1 10 20]

Per frame and layer: the median speed, the fraction of particles whose per-step move
|v_x| dt, |v_y| dt is below half an ulp of x, y (a move a plain float32 drift rounds away),
and the median move in ulp. dt is the run's mean step (time over steps between the first
and last frames). docs/THEORY.md section 6, "Positions in float32".
"""

from __future__ import annotations

import argparse

import numpy as np

from warpsph.io.hdf5 import load_h5


def moves(path: str, frames: list[int] | None = None) -> list[dict]:
    run = load_h5(path)
    t, st = run.times, run.steps
    dt = (t[-1] - t[0]) / max(st[-1] - st[0], 1)
    picks = frames if frames else [1, len(t) // 2, len(t) - 1]
    rows = []
    for k in picks:
        fr = run.frame(k)
        for name, lay in fr.layers.items():
            x = np.abs(lay["position"][:, :2]).astype(np.float32)
            ratio = np.abs(lay["velocity"][:, :2]) * dt / np.spacing(x)
            rows.append(dict(time=float(t[k]), layer=name, dt=float(dt),
                             median_speed=float(np.median(np.linalg.norm(lay["velocity"], axis=1))),
                             below_half_ulp=(ratio < 0.5).mean(axis=0).tolist(),
                             median_ulp=np.median(ratio, axis=0).tolist()))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("h5")
    ap.add_argument("--frames", type=int, nargs="*", default=None, help="frame indices (default: first, middle, last)")
    args = ap.parse_args(argv)
    print("| t [s] | layer | dt [s] | median speed [m/s] | move < ulp/2 (x, y) | median move [ulp] (x, y) |")
    print("|---|---|---|---|---|---|")
    for r in moves(args.h5, args.frames):
        bx, by = r["below_half_ulp"]
        mx, my = r["median_ulp"]
        print(f"| {r['time']:.2f} | {r['layer']} | {r['dt']:.3g} | {r['median_speed']:.2e} | {bx:.1%}, {by:.1%} | "
              f"{mx:.2f}, {my:.2f} |")


if __name__ == "__main__":
    main()
