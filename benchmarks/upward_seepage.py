"""Upward seepage (VALIDATION.md case 9): gradient at the onset of heave against i_c.

    python benchmarks/upward_seepage.py --device cuda:0 [--dx 0.005] [--ramp 2.0]
"""

from __future__ import annotations

import argparse
import json
import time

import warp as wp

import warpsph
from warpsph.piping import upward_seepage_onset


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--dx", type=float, default=0.005)
    ap.add_argument("--ramp", type=float, default=2.0)
    ap.add_argument("--void-ratios", type=float, nargs="+", default=[0.9, 0.6])
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    rows = []
    for e in args.void_ratios:
        sc = warpsph.builtin_scene("upward-seepage")
        sc.solver.dx = args.dx
        sc.soil.void_ratio = e
        sc.solver.t_end = sc.reservoir.ramp_time = args.ramp
        t0 = time.perf_counter()
        r = upward_seepage_onset(sc, args.device, progress=lambda t, i, s, h: print(
            f"e {e} t {t:.3f} i {i:.3f} mean sigma'_yy {s:9.1f} Pa heave {h * 1e3:.3f} mm", flush=True))
        rows.append(dict(e=e, dx=args.dx, onset=r.onset_gradient, i_c=r.critical_gradient,
                         wall_s=time.perf_counter() - t0, series=dict(t=r.times, i=r.gradients,
                                                                      sigma=r.mean_stress, heave=r.heaves)))
        print(r.text(), flush=True)
    print(json.dumps([{k: v for k, v in r.items() if k != "series"} for r in rows]))


if __name__ == "__main__":
    main()
