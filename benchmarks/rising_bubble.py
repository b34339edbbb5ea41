"""Rising bubble, Hysing et al. (2009) test case 1 (issue 5): rise velocity and centroid against the reference.

    python benchmarks/rising_bubble.py --device cuda:0 --dx 0.025 0.0125 [--json out.json]

Runs warpsph.bubble.rising_bubble at each dx (R/dx = 10, 20, ...) to t = 3 and prints the largest
mean rise velocity (and when), the centroid height at t = 3, their errors against HYSING1 (the
centroid's as a fraction of the reference rise 0.5813), the smallest circularity (and when; the
benchmark's third quantity, warpsph.bubble.bubble_shape), particles, steps and wall time.
"""

from __future__ import annotations

import argparse
import json

import warp as wp

from warpsph.bubble import HYSING1, rising_bubble


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--dx", type=float, nargs="+", default=[0.025])
    ap.add_argument("--t-end", type=float, default=HYSING1["t_end"])
    ap.add_argument("--sound-speed", type=float, default=15.0, help="heavy fluid's c [m/s] (the light one's follows)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                    help="a scene value to change (repeatable), e.g. air.surface_tension=22.05 or "
                         "solver.kernel=wendland-c2; checked with the scene")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    overrides = {}
    for item in args.set:
        key, eq, value = item.partition("=")
        if not eq or not key or not value:
            ap.error(f"--set {item}: give SECTION.FIELD=VALUE, e.g. air.surface_tension=22.05")
        try:
            overrides[key] = float(value)
        except ValueError:
            overrides[key] = value  # a name (solver.kernel=wendland-c2): the scene check takes it or says why
    wp.config.log_level = wp.LOG_WARNING
    rows = []
    for dx in args.dx:
        r = rising_bubble(dx=dx, t_end=args.t_end, samples=max(1, int(round(args.t_end / 0.05))), device=args.device,
                          sound_speed=args.sound_speed, overrides=overrides)
        s = r.summary()
        print(f"dx {dx:g} (R/dx {HYSING1['radius'] / dx:.0f}): V_max {s['v_max']:.4f} at t {s['t_v_max']:.2f} "
              f"(ref {HYSING1['v_max']} at {HYSING1['t_v_max']}; {s['v_max_error']:+.1%}), y_c(t_end) {s['y_end']:.4f} "
              f"(ref {HYSING1['y_end']} at t = 3; rise {s['y_end_error']:+.1%}), circularity min {s['c_min']:.4f} at "
              f"t {s['t_c_min']:.2f} (ref {HYSING1['c_min']} at {HYSING1['t_c_min']}), at t_end {s['c_end']:.4f}, "
              f"curves (Hysing's figures): centroid lag up to {s['y_curve_max']:+.4f}, velocity rms {s['v_curve_rms']:.1%}"
              f" (after t = 2: {s['v_curve_late'] if s['v_curve_late'] is None else format(s['v_curve_late'], '+.1%')}), "
              f"air's median spacing {s['spacing_end']:.2f} dx at t_end (smallest {s['spacing_min']:.2f}), "
              f"{s['particles']} particles, "
              f"{s['steps']} steps, {s['wall']:.0f} s", flush=True)
        rows.append(dict(dx=dx, device=args.device, overrides=overrides, t=r.times.tolist(), y=r.centroid.tolist(), v=r.velocity.tolist(),
                         circularity=r.circularity.tolist(), spacing=r.spacing.tolist(), **s))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f)


if __name__ == "__main__":
    main()
