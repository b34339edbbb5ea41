"""Which float32 state fields a step leaves unchanged: increments rounded away (issue 6, float32 against float64).

    python benchmarks/float32_steps.py sheet-pile-dense --device cpu --t 0.5 [--steps 20] [--head 0.23] [--json out.json]

The state is integrated in float32: x += dt v (compensated: a per-particle remainder keeps what
rounds away, THEORY section 6), v += dt a, rho += dt drho/dt and sigma += dt dsigma/dt. An increment
below half an ulp of the value it is added to is lost. Where a field creeps (a slow soil skeleton), a
lost increment is lost for good and the field is frozen: that is where float32 matters and float64
would not. This runs the scene to ``--t``, then takes ``--steps`` steps one at a time and counts, per
layer and field, the components a step leaves bit for bit unchanged although the physics moves them
(a creeping continuum has no exact zeros: its rates carry noise). For the position the remainder counts
too: a position is frozen only where x and its remainder both stay. Also printed: the median ratio of
the change a step made to the ulp of the value (changes under a few ulp are rounded coarsely).
The single steps skip the run's between-batch work (the instability check, damping switched off by
speed or time), and a reservoir transfer inside them counts its moved particles as changed.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import warp as wp

import warpsph
from warpsph.config import ConfigError, rechecked
from warpsph.piping import with_head
from warpsph.simulation import Simulation

FIELDS = {  # field -> (state array, its remainder if compensated)
    "position": ("particle_position", "particle_position_residual"),
    "velocity": ("particle_velocity", None),
    "density": ("particle_density", None),
    "stress": ("particle_stress", None),
}


def snapshot(sim) -> dict:
    """Each layer's integrated fields, ordered by particle id, flattened to (N, components)."""
    out = {}
    for name, ls in sim.state.layers.items():
        order = np.argsort(ls.particle_id.numpy())
        fields = {}
        for f, (key, rem) in FIELDS.items():
            arr = getattr(ls, key)
            if arr is None:
                continue
            a = arr.numpy()[order]
            a = a.reshape(len(a), -1)
            if f in ("position", "velocity") and sim.scene.dim == 2:
                a = a[:, :2]
            if f == "stress":  # the independent components (symmetric): xx, yy, zz, xy (and xz, yz in 3-D)
                cols = [0, 4, 8, 1] + ([2, 5] if sim.scene.dim == 3 else [])
                a = a[:, cols]
            r = None
            if rem is not None:
                r = getattr(ls, rem).numpy()[order].reshape(len(a), -1)[:, : a.shape[1]]
            fields[f] = (a.copy(), None if r is None else r.copy())
        out[name] = fields
    return out


def compare(before: dict, after: dict) -> dict:
    """Per layer and field: the fraction of components left bit for bit (and, compensated, with the
    remainder too), and the median |change| in ulp of the value."""
    rows = {}
    for name, fields in before.items():
        for f, (a0, r0) in fields.items():
            a1, r1 = after[name][f]
            same = a1 == a0
            frozen = same if r0 is None else same & (r1 == r0)
            moved = ~same
            ulps = np.abs(a1 - a0)[moved] / np.spacing(np.abs(a0[moved]).astype(np.float32))
            rows[f"{name}.{f}"] = dict(unchanged=float(same.mean()), frozen=float(frozen.mean()),
                                       median_ulp=float(np.median(ulps)) if ulps.size else float("nan"))
    return rows


def measure(scene, device: str, times: list[float], steps: int):
    """At each of ``times`` (one run, in order): ``steps`` single steps compared field by field (yields a row each)."""
    sim = Simulation(scene, device, graph=False)
    for t in sorted(times):
        sim.advance_to(t)
        sim.solver.set_stop_time(sim.state, t + 1.0)  # advance_to left dt clipped to land on t
        acc: dict[str, list[dict]] = {}
        prev = snapshot(sim)
        for _ in range(steps):
            sim._step_in_batch()  # one step with what runs between steps (reorder, reservoir transfer)
            cur = snapshot(sim)
            for key, row in compare(prev, cur).items():
                acc.setdefault(key, []).append(row)
            prev = cur
        mean = {k: {m: float(np.nanmean([r[m] for r in rs])) if any(np.isfinite(r[m]) for r in rs) else float("nan")
                    for m in rs[0]} for k, rs in acc.items()}
        yield dict(time=sim.state.time_host(), step=sim.state.step, fields=mean)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--dx", type=float, default=None)
    ap.add_argument("--head", type=float, default=None, help="head difference [m] (piping scenes; default: the scene's)")
    ap.add_argument("--t", type=float, nargs="+", default=[0.5], help="times to measure at [s]")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    if args.steps < 1:
        ap.error(f"--steps {args.steps}: must be >= 1")
    if min(args.t) < 0.0:
        ap.error(f"--t {min(args.t)}: times must be >= 0 [s]")
    wp.config.quiet = True
    try:  # the scene and its overrides checked by name and range
        sc = warpsph.builtin_scene(args.scene)
        if args.dx is not None:
            sc.solver.dx = args.dx
        if args.head is not None:
            sc = with_head(sc, args.head)
        sc.solver.t_end = max(sc.solver.t_end, max(args.t) + 1.0)
        sc = rechecked(sc)
    except ConfigError as e:
        ap.error(str(e))
    rows = []
    for r in measure(sc, args.device, args.t, args.steps):
        rows.append(dict(scene=args.scene, dx=sc.solver.dx, **r))
        print(f"## {args.scene} at t = {r['time']:.3f} s (step {r['step']}), {args.steps} steps")
        print("| layer.field | components a step leaves unchanged | frozen (with the remainder) | median change [ulp] |")
        print("|---|---|---|---|")
        for k, m in r["fields"].items():
            print(f"| {k} | {m['unchanged']:.1%} | {m['frozen']:.1%} | {m['median_ulp']:.3g} |", flush=True)
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
