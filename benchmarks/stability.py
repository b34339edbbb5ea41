"""Stability suite, large (issue 7): the hard cases of tests/test_stability.py run longer and finer.

    python benchmarks/stability.py --device cuda:0 [--cases dam-break,still-water,...] [--quick]
                                   [--json out/stability.json] [--md out/stability.md]

Not run in CI. Each case records whether the run stayed finite and inside its domain (the
instability guard: an InstabilityError is recorded as the case's status, not raised), whether
every particle stayed on its side of the walls (and the sheet pile), the mass ledger's
residual, the case's own bound (energy, speed, displacement, spacing; the test module
derives each), and the cost. ``--quick`` shortens every case (times / 10 or so) for a CPU
trial of a few minutes. Cases:

- dam-break: T = t sqrt(2g/L) = 10 at dx = L/25 (the scene's); L/50 too with --fine (a GPU).
  Bound: KE + PE <= KE_0 + PE_0 + IE_0 + 1e-3 E_a (E_a: the available energy). The guard's
  status is the result: at L/25 spray particles whose continuity density fell to 0.04-0.1
  rho0 (Tait pressure -B) pull each other to 30 m/s (> c0) at T = 5.85.
- still-water: the still-water scene (hydrostatic tank, dx = 2.5 cm) held for 1e5 steps.
  Pressure error against hydrostatic (relative L2) at the start and end, largest speed
  against sqrt(gH) and kinetic energy against M g H over the run: bounded, not growing.
- stiff-drag: darcy-column with k = 1e-5 m/s at the adaptive (acoustic) time step to 1 s
  (|v| <= 1.01 k i/n, dt = cfl h/(c0 + |v|)); submerged-soil with k = 1e-5 m/s to 0.5 s
  (damped to 0.3 s, then free; soil displacement < gamma' H^2/M).
- cohesive-block: the built-in scene (c = 10 kPa, overhang; artificial stress 0.3, stress
  diffusion off) to 2 s at dx = 1 cm, with stress diffusion on (zeta = 0.1) too, and at
  dx = 5 mm to 1 s with and without artificial stress.
  Bounds: displacement < 2 rho g L^2/E, spacing > 0.9 dx.
- sheet-pile: sheet-pile-dense (H = 0.22 m, below its critical head 0.239 m) held for 2 s
  (0.05 s with --quick): finite, in the tank, no particle through the pile, ledger exact.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np
import warp as wp

import warpsph
from warpsph import analysis as A
from warpsph.config import PORE_PRESSURE_GRADIENTS
from warpsph.simulation import Simulation
from warpsph.solver import InstabilityError

G = 9.81
L_DAM = 0.146


def _ledger_residual(sim) -> float:
    """max over layers of |stored - start - in + out| / stored."""
    return max(abs(d["stored"] - d["start"] - d["in"] + d["out"]) / d["stored"] for d in sim.mass_ledger().values())


def _drive(sim, t_end, frames, each):
    """Advance to t_end through ``frames`` frames calling each(frame); returns (status, wall_s).
    Stops after the frame at which the scene's max_steps is reached (later frames would repeat
    the same state and skew per-half statistics)."""
    t0 = time.perf_counter()
    status = "ok"
    max_steps = sim.scene.solver.max_steps
    try:
        for k in range(1, frames + 1):
            sim.advance_to(t_end * k / frames)
            fr = sim.frame()
            sim.check_frame(fr)
            each(fr)
            if max_steps and sim.state.step >= max_steps:
                break
    except InstabilityError as exc:
        status = f"InstabilityError: {exc}"
    wp.synchronize_device(sim.device)
    return status, time.perf_counter() - t0


def _row(name, sim, status, wall, **extra):
    n = sim.model.particle_count
    row = dict(case=name, device=sim.device, particles=n, steps=sim.state.step, t=sim.state.time_host(),
               wall_s=round(wall, 2), particle_steps_per_s=n * sim.state.step / wall if wall > 0 else float("nan"),
               ledger_residual=_ledger_residual(sim), status=status)
    row.update(extra)
    print(json.dumps(row), flush=True)
    return row


def _in_box(x, lo, hi) -> bool:
    return bool((x[:, 0] >= lo[0]).all() and (x[:, 0] <= hi[0]).all() and (x[:, 1] >= lo[1]).all()
                and (x[:, 1] <= hi[1]).all())


def dam_break(device, quick, fine):
    rows = []
    T = 10.0 / math.sqrt(2.0 * G / L_DAM)
    divisions = [12.5] if quick else [25.0, 50.0] if fine else [25.0]
    for div in divisions:
        sc = warpsph.builtin_scene("dam-break")
        sc.solver.dx = L_DAM / div
        # The run-up jet at the right wall leaves its 4L top at 3-4 m/s (L/25, T ~ 4.6): ballistically
        # it rises to ~10L and at L/25 it crossed the scene's 6L domain top at T ~ 6.5-7 once the
        # density floor kept the spray finite. For this stability case the walls are 8L and the domain
        # 12L high, so that the physical splash stays in the tank and the domain.
        sc.domain.hi[1] = 12 * L_DAM
        sc.wall[0].hi[1] = 8 * L_DAM
        sim = Simulation(sc, device)
        lm = sim.model.layers["water"]
        m = lm.particle_mass
        f0 = sim.frame().layers["water"]
        e0 = A.kinetic_energy(f0["velocity"], m) + m * G * float(np.sum(f0["position"][:, 1]))
        ie0 = m * float(np.sum(A.tait_internal_energy(f0["density"], sc.water)))
        avail = e0 + ie0 - m * lm.count * G * L_DAM / 4
        acc = dict(gain=-np.inf, in_tank=True, y_max=0.0)

        def each(fr):
            f = fr.layers["water"]
            x = f["position"]
            acc["gain"] = max(acc["gain"], A.kinetic_energy(f["velocity"], m) + m * G * float(np.sum(x[:, 1])) - e0)
            acc["in_tank"] &= _in_box(x, (0.0, 0.0), (4 * L_DAM, np.inf))
            acc["y_max"] = max(acc["y_max"], float(x[:, 1].max()))

        status, wall = _drive(sim, T, 40, each)
        T_reached = sim.state.time_host() * math.sqrt(2 * G / L_DAM)
        rows.append(_row(f"dam-break L/{div:g}", sim, status, wall, T_reached=T_reached,
                         energy_gain_over_Ea=acc["gain"] / avail, bound_over_Ea=(ie0 + 1e-3 * avail) / avail,
                         in_tank=acc["in_tank"], y_max_over_L=acc["y_max"] / L_DAM))
    return rows


def still_water(device, quick):
    sc = warpsph.builtin_scene("still-water")
    steps = 10_000 if quick else sc.solver.max_steps
    sc.solver.max_steps = steps
    sim = Simulation(sc, device)
    H = sc.block[0].hi[1]
    lm = sim.model.layers["water"]
    m = lm.particle_mass

    def p_err(f):
        deep = f["position"][:, 1] < H - 2 * sc.solver.dx  # away from the free surface
        return A.relative_l2(f["pressure"][deep], A.hydrostatic_pressure(f["position"][deep, 1], H))

    acc = dict(err0=p_err(sim.frame().layers["water"]), ke=[], vmax=[], in_box=True)

    def each(fr):
        f = fr.layers["water"]
        acc["ke"].append(A.kinetic_energy(f["velocity"], m) / (m * lm.count * G * H))
        acc["vmax"].append(float(np.linalg.norm(f["velocity"], axis=1).max()) / math.sqrt(G * H))
        acc["in_box"] &= _in_box(f["position"], (0.0, 0.0), (0.5, np.inf))
        acc["err"] = p_err(f)

    status, wall = _drive(sim, sc.solver.t_end, sc.output.frames, each)
    ke, vm = np.array(acc["ke"]), np.array(acc["vmax"])
    half = len(ke) // 2
    return [_row("still-water", sim, status, wall, pressure_l2_start=acc["err0"], pressure_l2_end=acc.get("err"),
                 ke_over_MgH_max=float(ke.max()), ke_over_MgH_first_half=float(ke[:half].max()),
                 ke_over_MgH_second_half=float(ke[half:].max()), vmax_over_sqrt_gH_max=float(vm.max()),
                 in_box=acc["in_box"])]


def still_coupled(device, quick, steps=None, gradient=None):
    """submerged-soil (0.1 m of sand under 0.1 m of water, both at rest, damped to 0.3 s) for 1e5
    steps: the pore pressure and the effective stress keep their profiles (VALIDATION case 7's
    errors at the start and the end), the kinetic energy of both layers stays bounded, the soil
    does not creep (largest displacement per frame), both layers stay in the box."""
    sc = warpsph.builtin_scene("submerged-soil")
    if gradient is not None:
        sc.water.pore_pressure_gradient = gradient
    steps = steps or (10_000 if quick else 100_000)
    sc.solver.max_steps = steps
    sc.solver.t_end = 10.0  # ~1.4e5 steps at the soil's acoustic dt (6.8e-5 s): max_steps ends it first
    frames = 100
    sim = Simulation(sc, device)
    m = {n: lm.particle_mass for n, lm in sim.model.layers.items()}
    weight = sum(m[n] * lm.count for n, lm in sim.model.layers.items()) * G * 0.2
    err0 = A.submerged_errors(sim.frame(), sc, 0.2, 0.1)
    acc = dict(ke=[], disp=[], in_box=True)

    def each(fr):
        acc["ke"].append(sum(A.kinetic_energy(f["velocity"], m[n]) for n, f in fr.layers.items()) / weight)
        acc["disp"].append(float(np.linalg.norm(fr.layers["soil"]["displacement"], axis=1).max()))
        for f in fr.layers.values():
            acc["in_box"] &= _in_box(f["position"], (0.0, 0.0), (0.1, 0.25))
        acc["err"] = A.submerged_errors(fr, sc, 0.2, 0.1)

    status, wall = _drive(sim, sc.solver.t_end, frames, each)
    ke, disp = np.array(acc["ke"]), np.array(acc["disp"])
    half = len(ke) // 2
    end = acc.get("err", {})
    return [_row(f"still-coupled (submerged-soil, {sim.model.layers['water'].material.pore_pressure_gradient})", sim, status, wall,
                 pore_pressure_l2_start=err0["pore_pressure"], pore_pressure_l2_end=end.get("pore_pressure"),
                 sigma_eff_l2_start=err0["effective_stress"], sigma_eff_l2_end=end.get("effective_stress"),
                 ke_over_Mgh_first_half=float(ke[:half].max()), ke_over_Mgh_second_half=float(ke[half:].max()),
                 soil_disp_max_m=float(disp.max()), soil_disp_half_m=float(disp[half - 1]),
                 soil_disp_end_m=float(disp[-1]), in_box=acc["in_box"])]


def stiff_drag(device, quick):
    rows = []
    sc = warpsph.builtin_scene("darcy-column")
    sc.soil.permeability, sc.solver.dt = 1e-5, 0.0
    t_end = 0.1 if quick else 1.0
    sim = Simulation(sc, device)
    h = sc.solver.h_factor * sc.solver.dx
    v_d = sc.soil.permeability / sc.soil.porosity
    acc = dict(v_ratio=0.0, dt_ratio=[])

    def each(fr):
        acc["v_ratio"] = max(acc["v_ratio"], float(np.linalg.norm(fr.layers["water"]["velocity"], axis=1).max()) / v_d)
        vmax = float(sim.solver.stats.numpy()[0])
        sim.solver.set_stop_time(sim.state, math.inf)
        acc["dt_ratio"].append(sim.state.dt_host() / (sc.solver.cfl * h / (sc.water.sound_speed + vmax)))

    status, wall = _drive(sim, t_end, 10, each)
    cfl_dt = sc.solver.cfl * h / sc.water.sound_speed
    rows.append(_row("darcy-column k=1e-5", sim, status, wall, v_over_vD_max=acc["v_ratio"],
                     dt_over_acoustic=[min(acc["dt_ratio"]), max(acc["dt_ratio"])],
                     dt_over_drag_time=cfl_dt / (sc.soil.permeability / (sc.soil.porosity * G))))
    sc = warpsph.builtin_scene("submerged-soil")
    sc.soil.permeability = 1e-5
    t_end = 0.1 if quick else 0.5
    sim = Simulation(sc, device)
    mat = sc.soil
    gamma_b = (mat.specific_gravity - 1.0) / (1.0 + mat.void_ratio) * 1000.0 * G
    m_mod = mat.youngs_modulus * (1 - mat.poisson_ratio) / ((1 + mat.poisson_ratio) * (1 - 2 * mat.poisson_ratio))
    acc = dict(disp=0.0, in_box=True)

    def each2(fr):
        acc["disp"] = max(acc["disp"], float(np.linalg.norm(fr.layers["soil"]["displacement"], axis=1).max()))
        for f in fr.layers.values():
            acc["in_box"] &= _in_box(f["position"], (0.0, 0.0), (0.1, np.inf))

    status, wall = _drive(sim, t_end, 10, each2)
    rows.append(_row("submerged-soil k=1e-5", sim, status, wall, soil_disp_m=acc["disp"],
                     disp_bound_m=gamma_b * 0.1**2 / m_mod, in_box=acc["in_box"]))
    return rows


def cohesive_block(device, quick):
    rows = []
    # (dx, stress diffusion zeta, artificial stress epsilon, t_end); the scene's: zeta 0, epsilon 0.3
    variants = [(0.01, 0.0, 0.3, 2.0), (0.01, 0.1, 0.3, 2.0), (0.005, 0.0, 0.3, 1.0), (0.005, 0.0, 0.0, 1.0)]
    if quick:
        variants = [(0.01, 0.0, 0.3, 0.6), (0.01, 0.1, 0.3, 0.6)]
    for dx, zeta, eps, t_end in variants:
        sc = warpsph.builtin_scene("cohesive-block")
        sc.soil.stress_diffusion, sc.soil.artificial_stress, sc.solver.dx = zeta, eps, dx
        bound = 2.0 * sc.soil.density * G * 0.26**2 / sc.soil.youngs_modulus  # 2 rho g L^2/E (the test's)
        sim = Simulation(sc, device)
        acc = dict(disp=[], spacing=[], plastic=0.0, in_box=True)

        def each(fr):
            f = fr.layers["soil"]
            acc["disp"].append(float(np.linalg.norm(f["displacement"], axis=1).max()))
            acc["spacing"].append(A.min_spacing(f["position"]) / dx)
            acc["plastic"] = max(acc["plastic"], float(f["plastic_strain"].max()))
            acc["in_box"] &= _in_box(f["position"], (0.0, 0.0), (0.5, np.inf))

        status, wall = _drive(sim, t_end, 20, each)
        rows.append(_row(f"cohesive-block dx={dx:g} zeta={zeta:g} eps={eps:g}", sim, status, wall,
                         disp_max_m=max(acc["disp"]), disp_bound_m=bound, disp_end_m=acc["disp"][-1],
                         spacing_min_over_dx=min(acc["spacing"]), spacing_end_over_dx=acc["spacing"][-1],
                         plastic_strain_max=acc["plastic"], in_box=acc["in_box"]))
    return rows


def sheet_pile(device, quick):
    sc = warpsph.builtin_scene("sheet-pile-dense")
    t_end = 0.05 if quick else 2.0
    sim = Simulation(sc, device)
    plate = sc.wall[1]
    xp, half, tip = plate.p0[0], 0.5 * plate.thickness, plate.p0[1]
    start = sim.frame().layers
    side0 = {n: np.sign(start[n]["position"][:, 0] - xp) for n in start}
    prev = {n: start[n]["position"].copy() for n in start}
    acc = dict(crossed=0, through=0, through_at=[], inside=set(), inside_at=[], in_box=True, disp=0.0)

    def each(fr):
        for name, f in fr.layers.items():
            x = f["position"]
            acc["in_box"] &= _in_box(x, (0.0, 0.0), (0.4, np.inf))
            above = x[:, 1] > tip
            ins = above & (np.abs(x[:, 0] - xp) < half)
            acc["inside"] |= {(name, int(i)) for i in f["id"][ins]}
            acc["inside_at"] += [(name, int(i), round(float(fr.time), 3), float(p[0]), float(p[1]))
                                 for i, p in zip(f["id"][ins], x[ins])]
            crossed = above & (np.sign(x[:, 0] - xp) != side0[name])
            if name == "water":  # moved by the reservoirs onto the upstream surface
                top = x[x[:, 0] < xp - half, 1].max()
                crossed &= ~((side0[name] > 0) & (x[:, 1] > top - 3 * sc.solver.dx))
            acc["crossed"] = max(acc["crossed"], int(crossed.sum()))  # seepage under the tip counts here too
            # through the pile: the straight path since the last frame (frames 0.1 s apart: pore water moves
            # < 1 mm) crosses x = xp above the tip (a move from one side to the other, not round the tip)
            x0 = prev[name]  # frames are in id order; the reservoirs move particles, they add or remove none
            a, b = x0[:, 0] - xp, x[:, 0] - xp
            cut = (a * b < 0.0) & (np.abs(a) + np.abs(b) > 0.0)
            w = np.where(cut, np.abs(a) / np.maximum(np.abs(a) + np.abs(b), 1e-30), 0.0)
            y_cut = x0[:, 1] + w * (x[:, 1] - x0[:, 1])
            jump = np.linalg.norm(x - x0, axis=1) > 5 * sc.solver.dx  # a reservoir transfer, not a flow
            thru = cut & (y_cut > tip) & ~jump
            acc["through"] += int(thru.sum())
            acc["through_at"] += [(name, int(i), round(float(fr.time), 3), float(yc - tip))
                                  for i, yc in zip(f["id"][thru], y_cut[thru])]  # height of the cut above the tip
            prev[name] = x.copy()
        acc["disp"] = max(acc["disp"], float(np.linalg.norm(fr.layers["soil"]["displacement"], axis=1).max()))

    status, wall = _drive(sim, t_end, 20, each)
    return [_row("sheet-pile-dense H=0.22", sim, status, wall, through_pile=acc["through"],
                 through_pile_at=acc["through_at"][:20],
                 on_other_side_above_tip_max=acc["crossed"], inside_pile=len(acc["inside"]),
                 inside_pile_at=acc["inside_at"][:20], pile=(xp, half, tip),
                 in_box=acc["in_box"], soil_disp_max_m=acc["disp"], moved_kg=sim.mass_ledger()["water"]["in"])]


CASES = ("dam-break", "still-water", "still-coupled", "stiff-drag", "cohesive-block", "sheet-pile")


def _markdown(rows) -> str:
    keys = ["case", "device", "particles", "steps", "wall_s", "ledger_residual", "status"]
    lines = ["| " + " | ".join(keys + ["bounds"]) + " |", "|" + "---|" * (len(keys) + 1)]
    for r in rows:
        extra = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items()
                          if k not in keys and k not in ("t", "particle_steps_per_s"))
        cells = [str(r[k]) if not isinstance(r[k], float) else f"{r[k]:.3g}" for k in keys]
        cells[-1] = cells[-1][:160]
        lines.append("| " + " | ".join(cells + [extra]) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--cases", default=",".join(CASES), help=f"comma-separated among {', '.join(CASES)}")
    ap.add_argument("--quick", action="store_true", help="shorter, coarser cases (a CPU trial)")
    ap.add_argument("--fine", action="store_true", help="also the dam break at L/50")
    ap.add_argument("--still-steps", type=int, default=None, help="still-coupled: steps (default 1e5, 1e4 quick)")
    ap.add_argument("--gradient", default=None, choices=PORE_PRESSURE_GRADIENTS,
                    help="still-coupled: water.pore_pressure_gradient (default: the scene's, auto)")
    ap.add_argument("--json", default=None, help="write the rows as JSON here")
    ap.add_argument("--md", default=None, help="write a markdown table here")
    args = ap.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    chosen = [c for c in args.cases.split(",") if c]
    for c in chosen:
        if c not in CASES:
            ap.error(f"--cases: unknown case {c!r} (choose among {', '.join(CASES)})")
    rows = []
    for c in chosen:
        if c == "dam-break":
            rows += dam_break(args.device, args.quick, args.fine)
        elif c == "still-water":
            rows += still_water(args.device, args.quick)
        elif c == "still-coupled":
            rows += still_coupled(args.device, args.quick, args.still_steps, args.gradient)
        elif c == "stiff-drag":
            rows += stiff_drag(args.device, args.quick)
        elif c == "cohesive-block":
            rows += cohesive_block(args.device, args.quick)
        elif c == "sheet-pile":
            rows += sheet_pile(args.device, args.quick)
    for path, text in ((args.json, json.dumps(rows, indent=1, default=float)), (args.md, _markdown(rows))):
        if path:
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            with open(path, "w") as fh:
                fh.write(text)
    print(_markdown(rows))
    return rows


if __name__ == "__main__":
    main()
