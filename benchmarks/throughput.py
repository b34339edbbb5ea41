"""GPU throughput of a step: 2-D dam break at 1M and 4M particles (default), or another case (--case).

Prints ms per step, ns per particle per pass for each kernel, particle-steps/s,
and the floor estimate. Usage (on the GPU machine):

    python benchmarks/throughput.py --device cuda:0 --sizes 1e6 4e6 [--json out.json] [--record]

Each row is compared with the last figure recorded for its case, card and size
(``benchmarks/regression.py``; the ratio now / then is printed last, a ratio above 1.10 is
flagged); ``--record`` appends the rows to ``benchmarks/results/throughput_history.json``.

Method: build the scene, run warm-up steps (JIT, first launches, a reorder),
capture one step as a CUDA graph and time ``--steps`` replays between
``wp.synchronize_device`` calls (median of ``--repeat`` runs). Each pass is then
timed on its own by launching it ``--steps`` times inside a capture.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
import regression
import warp as wp

import warpsph
from warpsph.simulation import Simulation


def dam_break_scene(n_fluid: float):
    """The built-in dam break rescaled so that the column holds ~n_fluid particles (2 (L/dx)^2)."""
    sc = warpsph.builtin_scene("dam-break")
    L = 0.146
    per_side = math.sqrt(n_fluid / 2.0)
    sc.solver.dx = L / round(per_side)
    return sc


def to_3d(sc, depth: float):
    """A 2-D scene extruded to 3-D over z in [0, depth] (blocks and box walls span it)."""
    sc.scene.dim = 3
    sc.domain.lo, sc.domain.hi = sc.domain.lo + [0.0], sc.domain.hi + [depth]
    sc.domain.periodic = list(sc.domain.periodic) + [False]
    sc.solver.gravity = sc.solver.gravity + [0.0]
    for item in list(sc.block) + [w for w in sc.wall if w.kind == "box"]:
        item.lo, item.hi = item.lo + [0.0], item.hi + [depth]
    return sc


def dam_break_3d_scene(n_fluid: float):
    """The built-in dam break extruded over a depth L (3-D): the column holds ~n_fluid
    particles (2 (L/dx)^3)."""
    L = 0.146
    sc = to_3d(warpsph.builtin_scene("dam-break"), L)
    sc.solver.dx = L / round((n_fluid / 2.0) ** (1.0 / 3.0))
    return warpsph.config.rechecked(sc)


def piping_3d_scene(n_total: float):
    """The built-in sheet-pile-3d at the dx that divides 5 mm and gives at least ~n_total
    particles of both layers (325,000 at dx = 5 mm; about 27 x that, 8.8M, at 5/3 mm, the first dx at >= 5M)."""
    sc = warpsph.builtin_scene("sheet-pile-3d")
    per5 = max(1, math.ceil((n_total / 327_680.0) ** (1.0 / 3.0) - 1e-9))
    sc.solver.dx = 0.005 / per5
    return sc


def collapse_scene(n_soil: float):
    """The built-in column collapse rescaled to ~n_soil particles (0.02 m^2 / dx^2)."""
    sc = warpsph.builtin_scene("column-collapse")
    sc.solver.dx = math.sqrt(0.02 / n_soil)
    return sc


def submerged_scene(n_total: float):
    """The built-in submerged soil (0.2 m water over 0.1 m sand, dx = 1.25 mm) widened to ~n_total
    particles of both layers (240 per column of width dx)."""
    sc = warpsph.builtin_scene("submerged-soil")
    dx = 0.00125
    width = round(n_total / 240.0) * dx
    sc.solver.dx = dx
    sc.domain.hi[0] = width
    for blk in sc.block:
        blk.hi[0] = width
    sc.wall[0].hi[0] = width
    sc.soil.damping = 0.0
    return sc


def piping_scene(n_total: float, name: str = "sheet-pile-loose"):
    """A built-in sheet-pile scene at the dx that divides 5 mm (the scenes' geometry is on a 5 mm
    lattice) and gives at least ~n_total particles of all layers (129,760 at dx = 1.25 mm)."""
    sc = warpsph.builtin_scene(name)
    per5 = max(1, math.ceil(4.0 * math.sqrt(n_total / 129_760.0) - 1e-9))  # dx = 5 mm / 4 at n = 129,760
    sc.solver.dx = 0.005 / per5
    return sc


def timed(device, fn, steps, repeat):
    out = []
    for _ in range(repeat):
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        for _ in range(steps):
            fn()
        wp.synchronize_device(device)
        out.append((time.perf_counter() - t0) / steps)
    return statistics.median(out)


SCENES = {"water": dam_break_scene, "soil": collapse_scene, "coupled": submerged_scene,
          "sheet-pile": piping_scene, "sheet-pile-air": lambda n: piping_scene(n, "sheet-pile-air"),
          "water-3d": dam_break_3d_scene, "sheet-pile-3d": piping_3d_scene}


def measure(n_fluid, device, steps, repeat, case="water", graph=True, block_dim=None):
    sc = SCENES[case](n_fluid)
    if block_dim is not None:
        sc.solver.block_dim = block_dim
    t_build = time.perf_counter()
    sim = Simulation(sc, device, graph=graph)
    t_build = time.perf_counter() - t_build
    st = sim.state
    sim.solver.set_stop_time(st, 1.0e9)
    for _ in range(20):  # warm-up: compile, first launches, graph capture
        sim._one_step()
    sim.solver.reorder(st)
    wp.synchronize_device(device)
    n = sim.model.particle_count
    nw = sim.model.walls.count
    step = timed(device, sim._one_step, steps, repeat)

    lay = sim.solver.layers[0]
    passes = {
        "kick_drift": lambda: lay.kick_drift(st, st),
        "grid_build": lambda: lay.build_grid(st),
        "density+update": lambda: lay.density(st, st.dt),
        "wall_ghosts": lambda: lay.wall_ghosts(st),
        "momentum": lambda: lay.momentum(st),
        "kick": lambda: lay.kick(st, sim.solver.stats, st.dt),
    }
    for other in sim.solver.layers[1:]:  # per particle of all layers
        nm = other.name
        passes.update({f"{nm}_density": lambda o=other: o.density(st, st.dt),
                       f"{nm}_momentum": lambda o=other: o.momentum(st),
                       f"{nm}_rest": lambda o=other: (o.kick_drift(st, st), o.build_grid(st), o.wall_ghosts(st),
                                                      o.kick(st, sim.solver.stats, st.dt))})
    for lay_s in sim.solver._shifted:  # pore-water shifting: its two passes and the grid rebuilt after them
        passes[f"shift_{lay_s.name}"] = lambda o=lay_s: (o.shift(st, st.dt), o.build_grid(st))
    for cpl in sim.solver.couplings:  # one per pore fluid
        nm = cpl.water.name  # the pore fluid (water or air)
        passes.update({f"porosity_{nm}": lambda c=cpl: c.porosity(st),
                       f"coupling_{nm}": lambda c=cpl: c.forces(st, st.dt)})
    if sim.solver.interface is not None:  # water-air: the cross-phase rate and force passes
        passes["interface"] = lambda: (sim.solver.interface.rates(st), sim.solver.interface.forces(st))
    passes["advance_time"] = lambda: sim.solver._advance_time(st, st)  # last: it writes the next dt into st.dt
    res = {"particles": n, "walls": nw, "dx": sc.solver.dx, "build_s": t_build, "step_ms": step * 1e3,
           "particle_steps_per_s": n / step, "ns_per_particle_step": step / n * 1e9, "passes_ns_per_particle": {},
           "block_dim": sim.model.block_dim, "dtype": "fp64" if st.dt.dtype == wp.float64 else "fp32"}
    zero = wp.zeros(1, dtype=st.dt.dtype, device=device)  # float64 in the float64 build
    saved, time_saved = st.dt, wp.clone(st.time)
    st.dt = zero  # passes timed at dt = 0 so the state does not drift while they repeat
    for name, fn in passes.items():
        if wp.get_device(device).is_cuda:  # each pass captured alone and replayed
            with wp.ScopedCapture(device=device) as cap:
                fn()
            g = cap.graph
            fn = lambda g=g: wp.capture_launch(g)  # noqa: PLW2901
        res["passes_ns_per_particle"][name] = timed(device, fn, steps, repeat) / n * 1e9
    st.dt = saved
    wp.copy(st.time, time_saved)  # the time update's replays advanced it
    res["untimed_ns_per_particle"] = res["ns_per_particle_step"] - sum(res["passes_ns_per_particle"].values())
    reorder = timed(device, lambda: sim.solver.reorder(st), max(steps // 10, 3), repeat)
    res["reorder_ms"] = reorder * 1e3
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--sizes", type=float, nargs="+", default=[1e6, 4e6])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    ap.add_argument("--record", action="store_true", help="append the rows to the throughput history "
                    "(benchmarks/results/throughput_history.json) after comparing with it")
    ap.add_argument("--history", default=regression.HISTORY, help="the history file to compare with (and record to)")
    ap.add_argument("--case", default="water", choices=tuple(SCENES),
                    help="water: dam break; soil: column collapse (stress update + momentum); "
                         "coupled: submerged soil (water + soil layers, porosity and drag passes); "
                         "sheet-pile: sheet-pile-loose, the full coupled step (its reservoirs move water between "
                         "batches, not in the timed steps; dx divides 5 mm); "
                         "sheet-pile-air: sheet-pile-air, three layers; water-3d: the dam break extruded over "
                         "its column's width L; sheet-pile-3d: the 3-D tank with a pile of finite width (dx divides "
                         "5 mm)")
    ap.add_argument("--direct", action="store_true", help="time direct launches, not the captured step")
    ap.add_argument("--block-dim", type=int, default=None,
                    help="threads per block of every launch (default: the scene's solver.block_dim, 128). The "
                         "registers per thread do not change with it (benchmarks/registers.py), so a 129-168-register "
                         "pass keeps 3 blocks "
                         "of 128 (12 warps) per SM against 1 of 256 (8). Rows carry it and are compared only "
                         "with figures at the same block size")
    args = ap.parse_args(argv)
    if args.block_dim is not None and (not 32 <= args.block_dim <= 1024 or args.block_dim % 32):
        ap.error(f"--block-dim = {args.block_dim}: must be a multiple of 32 from 32 to 1024 threads per block "
                 "(whole warps; CUDA's limit)")
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    dev = wp.get_device(args.device)
    name = dev.name if dev.is_cuda else "cpu"
    rows = []
    for size in args.sizes:
        r = measure(size, args.device, args.steps, args.repeat, args.case, graph=not args.direct,
                    block_dim=args.block_dim)
        r["graph"] = not args.direct
        r["device"] = name
        rows.append(r)
        print(json.dumps(r), file=sys.stderr, flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    title = {"water": "water step, 2-D dam break", "soil": "soil step, 2-D column collapse",
             "coupled": "coupled water + soil step, 2-D submerged soil (particles of both layers)",
             "sheet-pile": "full coupled step, 2-D sheet-pile-loose (particles of both layers; reservoir moves "
                           "between batches not timed)",
             "sheet-pile-air": "three-layer step, 2-D sheet-pile-air (particles of all layers)",
             "water-3d": "water step, 3-D dam break",
             "sheet-pile-3d": "full coupled step, 3-D sheet-pile-3d (particles of both layers; reservoir moves "
                              "between batches not timed)"}[args.case]
    launch = "direct launches" if args.direct else "captured"
    print(f"\n{title}, {rows[0]['dtype']}, {name}, {rows[0]['block_dim']} threads per block, {launch}")
    if args.case in ("coupled", "sheet-pile", "sheet-pile-air", "sheet-pile-3d"):
        for r in rows:
            print("passes ns per particle (of all layers):", json.dumps({k: round(v, 3) for k, v in
                                                                       r["passes_ns_per_particle"].items()}),
                  f"; untimed (step - passes): {r['untimed_ns_per_particle']:.3f}")
    print("| particles | walls | ms/step | ns/particle-step | particle-steps/s | momentum ns/p | density (+stress) ns/p "
          "| grid build ns/p | reorder ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        p = r["passes_ns_per_particle"]
        print(f"| {r['particles']:,} | {r['walls']:,} | {r['step_ms']:.3f} | {r['ns_per_particle_step']:.3f} | "
              f"{r['particle_steps_per_s']:.3g} | {p['momentum']:.3f} | {p['density+update']:.3f} | "
              f"{p['grid_build']:.3f} | {r['reorder_ms']:.3f} |")
    print("\nagainst the last recorded figures (benchmarks/regression.py):")
    for line in regression.compare(rows, regression.load(args.history), args.case):
        print(line)
    if args.record:
        regression.record(rows, args.case, args.history)
        print(f"recorded in {args.history}")


if __name__ == "__main__":
    main()
