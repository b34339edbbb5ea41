"""Speed against error: the water validation cases at several resolutions.

    python benchmarks/validation.py --device cpu  [--cases poiseuille hydrostatic dam-break still-water]
    python benchmarks/validation.py --device cuda:0 --large
    python benchmarks/validation.py --kernel wendland-c2 --h-factor 1.6   (every case with that kernel and h)

Prints one markdown table per case (resolution, particles, steps, wall time,
errors, device) and writes JSON plus the dam-break wall-pressure series under
``--out``. References: analysis.py (Morris series, rho g (H - y), Koshizuka &
Oka front data).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import warp as wp

import warpsph
from warpsph import analysis as A
from warpsph.config import ConfigError, check_kernel, rechecked
from warpsph.simulation import Simulation
from warpsph.smoothing import KERNELS
from warpsph.solver import InstabilityError

G = 9.81
SOLVER: dict = {}
"""Solver fields set on every case's scene (main's --kernel and --h-factor)."""


def _sim(name, device, **solver):
    sc = warpsph.builtin_scene(name)
    for k, v in {**SOLVER, **solver}.items():
        setattr(sc.solver, k, v)
    sc = rechecked(sc)  # e.g. --h-factor out of range: the field and its range
    t0 = time.perf_counter()
    sim = Simulation(sc, device)
    return sc, sim, time.perf_counter() - t0


def _finish(device):
    wp.synchronize_device(device)
    return time.perf_counter()


def case_poiseuille(device, ns):
    rows = []
    for n in ns:
        sc, sim, _ = _sim("poiseuille", device, dx=1e-3 / n)
        t0 = time.perf_counter()
        errs = {}
        for t in (0.0225, 0.1125, 1.0):
            sim.advance_to(t)
            f = sim.frame().layers["water"]
            errs[t] = A.poiseuille_errors(f["position"], f["velocity"], t)
        wall = _finish(device) - t0
        rows.append(dict(n=n, particles=sim.model.particle_count, steps=sim.state.step, wall_s=wall,
                         l2_0225=errs[0.0225][0], l2_1125=errs[0.1125][0], l2_steady=errs[1.0][0],
                         linf_steady=errs[1.0][1]))
    for a, b in zip(rows, rows[1:]):
        b["order_steady"] = float(np.log(a["l2_steady"] / b["l2_steady"]) / np.log(b["n"] / a["n"]))
    return rows


def case_hydrostatic(device, ns, t_end=2.0):
    rows = []
    for n in ns:
        sc, sim, _ = _sim("hydrostatic", device, dx=0.5 / n)
        t0 = time.perf_counter()
        sim.advance_to(t_end)
        wall = _finish(device) - t0
        f = sim.frame().layers["water"]
        y = f["position"][:, 1]
        rows.append(dict(n=n, particles=sim.model.particle_count, steps=sim.state.step, wall_s=wall,
                         l2_pressure=A.relative_l2(f["pressure"], A.hydrostatic_pressure(y, 0.5)),
                         vmax_over_sqrt_gH=float(np.linalg.norm(f["velocity"], axis=1).max() / np.sqrt(G * 0.5)),
                         min_y=float(y.min()), x_range=[float(f["position"][:, 0].min()),
                                                        float(f["position"][:, 0].max())]))
    return rows


def case_dam_break(device, ns, out_dir):
    L = 0.146
    scale = np.sqrt(2 * G / L)
    Tref, Zref = A.dam_break_reference()
    rows = []
    for n in ns:
        sc, sim, _ = _sim("dam-break", device, dx=L / n)
        wm = sim.model.walls
        wx = wm.position.numpy()
        probe = np.abs(wx[:, 0] - (4 * L + 0.5 * sc.solver.dx)) < 1e-6
        probe &= np.abs(wx[:, 1] - 0.2 * L) < sc.solver.dx  # right wall, y ~ 0.2 L
        t0 = time.perf_counter()
        Z, series = [], []
        times = np.union1d(Tref, np.linspace(0, 6.0, 121)) / scale
        for t in times:
            sim.advance_to(t)
            f = sim.frame().layers["water"]
            if np.any(np.isclose(t * scale, Tref)):
                Z.append(A.dam_break_front(f["position"], sc.solver.dx) / L)
            pw = sim.state.layers["water"].wall_pressure.numpy()[probe].mean()
            series.append((t * scale, pw / (1000 * G * L)))
        wall = _finish(device) - t0
        rel = (np.array(Z) - Zref) / Zref
        rows.append(dict(n=n, particles=sim.model.particle_count, steps=sim.state.step, wall_s=wall,
                         front_mean_rel_err=float(np.abs(rel).mean()), front_max_rel_err=float(np.abs(rel).max()),
                         front_rel_err=[round(float(r), 4) for r in rel],
                         peak_wall_pressure_over_rho_g_L=float(max(p for _, p in series))))
        if out_dir:
            np.savetxt(os.path.join(out_dir, f"dam_break_wall_pressure_n{n}.csv"), np.array(series),
                       delimiter=",", header="T = t sqrt(2g/L), p/(rho g L) at the right wall, y = 0.2 L")
    return rows


def case_still_water(device, n, steps):
    sc, sim, _ = _sim("still-water", device, dx=0.5 / n, max_steps=steps)
    lm = sim.model.layers["water"]
    scale = lm.particle_mass * G * 0.5 * lm.count
    t0 = time.perf_counter()
    ke, pm = [], []
    while sim.state.step < steps:
        sim.advance_to(sim.state.time_host() + 0.5)
        f = sim.frame().layers["water"]
        ke.append(A.kinetic_energy(f["velocity"], lm.particle_mass) / scale)
        pm.append(float(f["pressure"].mean()))
    wall = _finish(device) - t0
    p_ref = 1000 * G * 0.5 / 2
    return [dict(n=n, particles=lm.count, steps=sim.state.step, sim_time=sim.state.time_host(), wall_s=wall,
                 ke_max=float(max(ke)), ke_last=float(ke[-1]), mean_p_drift=float(pm[-1] / p_ref - 1),
                 mean_p_max_dev=float(max(abs(p / p_ref - 1) for p in pm)))]


def table(name, rows, device):
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys and not isinstance(r[k], list)]
    out = [f"\n### {name} ({device})", "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        out.append("| " + " | ".join(f"{r.get(k, ''):.4g}" if isinstance(r.get(k), float) else str(r.get(k, ""))
                                     for k in keys) + " |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--cases", nargs="+", default=["poiseuille", "hydrostatic", "dam-break", "still-water"])
    ap.add_argument("--large", action="store_true", help="GPU sizes (one more resolution, 1e5 still-water steps)")
    ap.add_argument("--out", default="benchmarks/out")
    ap.add_argument("--kernel", default=None, choices=KERNELS, help="solver.kernel for every case (default: the scenes')")
    ap.add_argument("--h-factor", type=float, default=None, help="solver.h_factor for every case")
    args = ap.parse_args(argv)
    SOLVER.clear()
    SOLVER.update({k: v for k, v in (("kernel", args.kernel), ("h_factor", args.h_factor)) if v is not None})
    try:  # before any case runs: e.g. --kernel wendland-c2 without --h-factor >= 1.5
        check_kernel(SOLVER.get("kernel", "cubic"), SOLVER.get("h_factor", 1.3), "solver")
    except ConfigError as exc:
        ap.error(str(exc))
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    os.makedirs(args.out, exist_ok=True)
    dev = wp.get_device(args.device)
    dname = dev.name if dev.is_cuda else "cpu (1 thread)"
    big = args.large
    results = {}
    runs = {
        "poiseuille": lambda: case_poiseuille(args.device, [10, 20, 40, 80] if big else [10, 20, 40]),
        "hydrostatic": lambda: case_hydrostatic(args.device, [10, 20, 40, 80] if big else [10, 20]),
        "dam-break": lambda: case_dam_break(args.device, [25, 50, 100] if big else [20, 25], args.out),
        "still-water": lambda: case_still_water(args.device, 20 if big else 10, 100000 if big else 10000),
    }
    for name in args.cases:
        try:
            results[name] = runs[name]()
        except InstabilityError as exc:  # record it, go on with the other cases
            results[name] = [dict(error=str(exc))]
        print(table(name, results[name], dname), flush=True)
        with open(os.path.join(args.out, "validation.json"), "w") as fh:
            json.dump({"device": dname, "precision": warpsph.PRECISION, "solver": SOLVER, "results": results}, fh, indent=1)


if __name__ == "__main__":
    main()
