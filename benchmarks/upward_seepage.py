"""Upward seepage (VALIDATION.md case 9): gradient at the onset of heave against i_c.

    python benchmarks/upward_seepage.py --device cuda:0 [--dx 0.005] [--ramp 2.0] [--pore-shifting 2]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import warp as wp

import warpsph
from warpsph.config import PORE_PRESSURE_GRADIENTS, rechecked
from warpsph.piping import default_local_window, heave_onset_reading, local_onset_reading, upward_seepage_onset
from warpsph.solver import InstabilityError


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--dx", type=float, default=0.005)
    ap.add_argument("--ramp", type=float, default=2.0)
    ap.add_argument("--frames", type=int, default=None, help="frames over the ramp (default: the scene's, 40; "
                    "keep ramp/frames = 0.1 s when the ramp is longer)")
    ap.add_argument("--gradient", default=None, choices=PORE_PRESSURE_GRADIENTS,
                    help="water.pore_pressure_gradient (with the renormalized diffusion correction unless "
                    "symmetric); default: the scene's own (auto: consistent, renormalized)")
    ap.add_argument("--pore-shifting", type=float, default=None, help="water.pore_shifting A (default: the scene's; unset: 2 with soil)")
    ap.add_argument("--void-ratios", type=float, nargs="+", default=[0.9, 0.6])
    ap.add_argument("--out", default=None, help="folder for the per-void-ratio JSON series (default: none written)")
    ap.add_argument("--heave", type=float, default=5e-4, help="second criterion: onset when the column's top "
                    "heaves past this [m] (default 0.5 mm = L/200); i read off a line through the measured "
                    "gradients after 0.3 s, and off a line through the frames within --window of the onset")
    ap.add_argument("--window", type=float, default=None, help="half-width of the local reading's window [s] "
                    "(piping.local_onset_reading; default max(0.1 s, 3 frames); use frames of 0.01 s: --frames 100 "
                    "per second of ramp)")
    args = ap.parse_args(argv)
    if args.window is not None and not args.window > 0.0:
        ap.error(f"--window = {args.window}: must be > 0 seconds")
    wp.config.log_level = wp.LOG_WARNING
    rows = []
    for e in args.void_ratios:
        sc = warpsph.builtin_scene("upward-seepage")
        sc.solver.dx = args.dx
        sc.soil.void_ratio = e
        sc.solver.t_end = sc.reservoir.ramp_time = args.ramp
        if args.frames is not None:
            sc.output.frames = args.frames
        if args.gradient is not None:
            sc.water.pore_pressure_gradient = args.gradient
            sc.water.diffusion_correction = "hydrostatic" if args.gradient == "symmetric" else "renormalized"
        if args.pore_shifting is not None:
            sc.water.pore_shifting = args.pore_shifting
        sc = rechecked(sc)  # --dx, --void-ratios, --ramp checked by name and range
        t0 = time.perf_counter()
        series = dict(t=[], i=[], sigma=[], heave=[], i_across=[])

        def show(t, i, sig, h, i_across, e=e):
            for k, v in zip(series, (t, i, sig, h, i_across)):
                series[k].append(v)
            print(f"e {e} t {t:.3f} i {i:.3f} (across {i_across:.3f}) mean sigma'_yy {sig:9.1f} Pa "
                  f"heave {h * 1e3:.3f} mm", flush=True)

        status, onset = "ok", float("nan")
        try:
            r = upward_seepage_onset(sc, args.device, progress=show, heave_threshold=args.heave,
                                     local_window=args.window)
            onset, i_c = r.onset_gradient, r.critical_gradient
            print(r.text(), flush=True)
        except InstabilityError as exc:  # e.g. a splash out of the domain late in the ramp: keep the series
            status = f"InstabilityError: {exc}"
            i_c = (sc.soil.specific_gravity - 1.0) / (1.0 + e)
            print(status, flush=True)
        # the library's rule on the series kept by `show`, also for a run stopped by the guard
        tc, i_heave, se_heave = heave_onset_reading(series["t"], series["i"], series["heave"], args.heave)
        _, i_across, se_across = heave_onset_reading(series["t"], series["i_across"], series["heave"], args.heave)
        # the gradient near the onset itself (piping.local_onset_reading), with the library's window
        window = args.window if args.window is not None else default_local_window(sc.solver.t_end, sc.output.frames)
        _, i_loc, se_loc = local_onset_reading(series["t"], series["i"], series["heave"], args.heave, window)
        _, a_loc, se_aloc = local_onset_reading(series["t"], series["i_across"], series["heave"], args.heave, window)
        print(f"e {e}: heave > {args.heave * 1e3:g} mm at t = {tc:.3f} s, "
              f"i = {i_heave:.4g} in the pore water, {i_across:.4g} across the column (fitted; i_c = {i_c:.4g}, "
              f"errors {i_heave / i_c - 1:+.1%} +- {se_heave / i_c:.1%}, {i_across / i_c - 1:+.1%} +- "
              f"{se_across / i_c:.1%}, the line's standard errors)", flush=True)
        print(f"e {e}: read within {window:g} s of the onset: i = {i_loc:.4g} in the pore water "
              f"({i_loc / i_c - 1:+.1%} +- {se_loc / i_c:.1%}), {a_loc:.4g} across the column "
              f"({a_loc / i_c - 1:+.1%} +- {se_aloc / i_c:.1%})", flush=True)
        rows.append(dict(e=e, dx=args.dx, ramp=args.ramp, pore_shifting=sc.water.resolved(True).pore_shifting, onset=onset, onset_by_heave=i_heave,
                         across_by_heave=i_across, i_c=i_c, status=status, se_by_heave=se_heave,
                         se_across_by_heave=se_across, window=window, local_by_heave=i_loc, se_local=se_loc,
                         local_across=a_loc, se_local_across=se_aloc,
                         wall_s=time.perf_counter() - t0, series=series))
        if args.out:
            os.makedirs(args.out, exist_ok=True)
            with open(os.path.join(args.out, f"upward_seepage_e{e:g}_dx{args.dx:g}.json"), "w") as fh:
                json.dump(rows[-1], fh)
    print(json.dumps([{k: v for k, v in r.items() if k != "series"} for r in rows]))


if __name__ == "__main__":
    main()
