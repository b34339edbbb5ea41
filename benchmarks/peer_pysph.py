"""Side by side with PySPH 1.0b2 on this CPU, one thread each (issue 6).

    python benchmarks/peer_pysph.py [--pysph /tmp/pysph-venv/bin/pysph] [--dam-T-end 2.72] [--poiseuille-tau 0.25]

In one run: PySPH's ``dam_break_2d`` and ``poiseuille`` examples (their own set-ups,
serial Cython, no ``--openmp``) in the PySPH venv, and warpsph on the same geometry,
particle count and end time; the same error measures for both (warpsph.analysis on
both codes' particles) and the cost per particle-step. Writes
``benchmarks/results/cpu_peer_pysph.json`` and prints markdown tables.

Set-ups (PySPH's units; warpsph is run in the same units):

* Dam break: PySPH's example puts 34 x 67 fluid particles over 1 x 2 m (get_2d_block
  fits both ends: spacing 1/33 m) at 0.03 .. 1.03 m, but gives them the mass and h
  of dx = 0.03 m; its tank has 4 layers of wall particles at spacing 0.03 m, the
  innermost at x = 0, y = 0 and x = 4.02 m. With the wall face half a spacing off
  the wall particles its column is L = 1.03 m wide (front dx/2 beyond the last
  particle) in a tank 3.99 m wide. warpsph gets the same 34 x 67 particles on its
  lattice at dx = 1/33 m (L = 1.0303 m, 67 dx = 2.03 m high) in a box 132 dx =
  4.0 m wide. Front Z = (x_front - x_face)/L with ``analysis.dam_break_front``
  (dx/2 beyond the last particle with 2 neighbours within 1.5 dx) for both codes,
  each with its own L, at T = t sqrt(2g/L) (PySPH lands on those times exactly:
  its solver's output_at_times). Default end T = 2.72, the reference's 7th point:
  at its next one (T = 3.10, Z = 3.62) a front 8 % ahead of the experiment, as
  both codes' fronts are, would already have met this tank's far wall (Z = 3.88).
* Poiseuille: PySPH's channel Ly = 1 between no-slip walls, periodic length 0.4,
  dx = 1/60 (24 x 60 = 1,440 fluid particles), nu = 0.01, body force 1e-5
  (steady u_max = 1.25e-4), rho0 = 1, c0 = 10 u_max; warpsph the same numbers.
  Error against the start-up series (analysis.poiseuille_velocity) at the end time.
  Default tau = nu t/Ly^2 = 0.25 (PySPH t = 25; 7,200 of its steps): the slowest
  mode has decayed to exp(-pi^2 tau) = 8.5 % and the centre-line speed is at 91 % of
  the steady one, so the profile is developed while the error still tests the
  transient; tau = 1 (the example's own t = 100) would take four times longer.

warpsph runs each case twice: ``matched`` (the peer's sound speed, start from rest
at p = 0 for the dam break, and the dissipation and time-step knobs set as
close as the scene options allow) and ``own`` (the same geometry with warpsph's own
scene defaults for dissipation). The method differences that remain are listed in
``DIFFERENCES`` (and in the JSON).

Cost: PySPH's "Run took" (excludes the set-up and Cython compile; includes its
few output dumps); warpsph's stepping wall time (``advance_to`` calls only; the
build, frame reads and analysis excluded) after a warm-up run of the same scene in
the same process (kernels loaded). Both per fluid particle-step and per
particle-step counting boundary particles too (PySPH's dummy/wall particles;
warpsph's ghost particles). The machine is shared: compare ratios within one run.

This file is also its own PySPH-side helper: run with the PySPH venv's python as
``peer_pysph.py _pysph-app ...`` it runs an example's Application (set-up and
solve, without the example's matplotlib post-processing); as ``_pysph-dump`` it
reads the output files with ``pysph.solver.utils.load`` into one .npz. The
top-level imports are NumPy and the standard library only, for that reason.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import subprocess
import sys
import time

import numpy as np

G = 9.81
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

# PySPH dam_break_2d's constants (module level in the example): column 1 x 2 at dx 0.03,
# tank 4 x 4 of 4 wall layers, c0 = 10 sqrt(2 g H), H = 2
PYSPH_DAM_C0 = 10.0 * np.sqrt(2 * G * 2.0)
# PySPH poiseuille's: d = 0.5, Ly = 1, Lx = 0.4, nu = 0.01, Re = 0.0125, rho0 = 1, dx = 1/60
POIS_LY, POIS_LX, POIS_NU, POIS_RHO = 1.0, 0.4, 0.01, 1.0
POIS_UMAX = POIS_NU * 0.0125 / (2 * 0.5)
POIS_F = POIS_UMAX * 2 * POIS_NU / 0.5**2

DIFFERENCES = {
    "dam break": [
        "Scheme: PySPH WCSPHScheme: Tait EOS (gamma 7), continuity density, Monaghan momentum "
        "equation with artificial viscosity alpha = 0.1 (beta 0), XSPH position correction (eps 0.5), "
        "Hughes-Graham correction (wall-particle density >= rho0, so wall pressure >= 0), Ferrari "
        "variable h. warpsph: Tait (gamma 7), continuity, Morris viscosity + Monaghan alpha, optional "
        "delta-SPH density diffusion, no XSPH.",
        "Kernel: PySPH Wendland quintic (C2), h = 1.3 x 0.03 m, support 2h; warpsph cubic B-spline, "
        "h = 1.3 dx (dx = 1/33 m), support 2h.",
        "Integrator: PySPH predict-evaluate-correct (PEC), one force evaluation (one neighbour "
        "pass for continuity, momentum and XSPH together) per step; warpsph Stormer-Verlet "
        "kick-drift-kick for (rho, v), two neighbour passes per step (continuity after the drift, "
        "then momentum) plus the ghost pass.",
        "Time step: PySPH adaptive 0.3 min(h/max(c0 + h v.x/r^2), sqrt(h/|a|max)), the first 50 steps "
        "ramped up (n_damp); warpsph adaptive cfl h/(c0 + |v|max) and force_number sqrt(h/|a|max), "
        "matched 0.3 and 0.3, own 0.25 and 0.25, no ramp.",
        "Walls: PySPH 4 layers of dummy particles (1,660) at zero velocity, density by continuity "
        "from the fluid, acting through the same momentum and AV terms as fluid (a DBC-like wall "
        "whose AV also drags tangentially); warpsph Adami et al. (2012) ghost particles, 3 layers "
        "(1,230), pressure extrapolated from the fluid and clipped >= 0, free-slip as in its "
        "dam-break scene.",
        "Dissipation: PySPH alpha = 0.1, nu = 0, no density diffusion, XSPH; warpsph matched alpha = "
        "0.1, nu = 0, delta = 0 (no XSPH option); own alpha = 0.02, nu = 1e-6, delta = 0.1.",
        "Start: PySPH rho = rho0 (p = 0) everywhere; warpsph matched the same (block pressure "
        "'zero'), own hydrostatic.",
        "Smoothing length: PySPH h follows the density (Ferrari); warpsph matched variable_h = true "
        "(h = 1.3 (m/rho)^(1/2), the same rule), own fixed h.",
        "Particles: PySPH's fluid particles sit at spacing 1/33 m but carry the mass of 0.03 m "
        "(m = 0.9 kg), so its column has 2 % less mass than rho0 x its area; warpsph's carry rho0 dx^2 "
        "of dx = 1/33 m. Tank width 3.99 m (PySPH) against 4.0 m (warpsph).",
        "Same: 34 x 67 = 2,278 fluid particles, column 1.03 m x 2.03 m, rho0 = 1000 kg/m^3, c0 = "
        "10 sqrt(2 g 2 m) = 62.6 m/s, g = 9.81, end time T = t sqrt(2g/L).",
    ],
    "poiseuille": [
        "Scheme: PySPH TVFScheme, the transport-velocity formulation (Adami, Hu & Adams 2013): "
        "summation density, linear EOS p = c0^2 rho0 (rho/rho0 - 1), particles advected with a "
        "transport velocity driven by a background pressure pb = c0^2 rho0, plus its "
        "artificial-stress term, viscosity of Adami 2013 eq. 8; warpsph: continuity density, "
        "Tait (gamma 7), Morris (1997) viscosity, particles move with their velocity.",
        "Kernel: PySPH quintic spline, h = dx, support 3h = 3 dx; warpsph cubic B-spline, h = 1.3 dx, "
        "support 2.6 dx.",
        "Integrator: PySPH PEC, one force evaluation per step in four neighbour groups (summation "
        "density; wall velocity and wall pressure, over the wall particles; momentum); warpsph "
        "kick-drift-kick, two neighbour passes plus the ghost pass.",
        "Walls: PySPH 5 layers of wall particles each side (240), Adami generalised wall pressure and "
        "no-slip through extrapolated wall velocities; warpsph Adami ghosts, 3 layers each side (144), "
        "no-slip.",
        "Periodicity: PySPH copies periodic ghosts (720 fluid + 120 wall particles, not counted in "
        "the per-particle-step figures); warpsph wraps neighbour offsets, no copies.",
        "Time step: PySPH fixed dt = 0.125 h^2/nu with h = dx (3.47e-3); warpsph adaptive, here "
        "viscous-limited 0.125 h^2/nu with h = 1.3 dx (5.87e-3: 1.69x longer steps, 41 % fewer).",
        "Sound speed: PySPH c0 = 10 u_max; warpsph matched the same, own 500 u_max (its scene's "
        "choice; it does not change the result here).",
        "Same: channel width 1, periodic length 0.4, dx = 1/60, 1,440 fluid particles, nu = 0.01, "
        "F = 1e-5, rho0 = 1, start from rest at p = 0, end time.",
    ],
}


# ---- PySPH side (runs under the PySPH venv's python) ---------------------------------------


def _pysph_app(argv):
    """Run pysph.examples.<module>.<cls> (setup + solve), optionally with output at given times."""
    import importlib  # noqa: PLC0415

    ap = argparse.ArgumentParser()
    ap.add_argument("module")
    ap.add_argument("cls")
    ap.add_argument("--times", default="", help="comma-separated output times (the solver lands on them)")
    a, rest = ap.parse_known_args(argv)
    if rest and rest[0] == "--":
        rest = rest[1:]
    mod = importlib.import_module("pysph.examples." + a.module)
    app = getattr(mod, a.cls)(fname=a.module)
    app.setup(rest)
    if a.times:
        app.solver.set_output_at_times([float(t) for t in a.times.split(",")])
    app.solve()


def _pysph_dump(argv):
    """All output files of a PySPH run directory into one .npz (t, step count, x, y, u, v per array)."""
    from pysph.solver.utils import get_files, load  # noqa: PLC0415

    out_dir, npz = argv
    files = get_files(out_dir)
    data = {"n_files": np.array(len(files))}
    for k, fname in enumerate(files):
        d = load(fname)
        sd = d["solver_data"]
        data[f"t{k}"] = np.array(float(sd["t"]))
        data[f"count{k}"] = np.array(int(sd["count"]))
        for name, pa in d["arrays"].items():
            for prop in ("x", "y", "u", "v"):
                # a copy now: the array is a view of the ParticleArray's buffer, freed with it
                data[f"{name}_{prop}{k}"] = np.array(pa.get(prop), dtype=float, copy=True)
    np.savez(npz, **data)


def _load_dump(npz):
    raw = np.load(npz)
    frames = []
    for k in range(int(raw["n_files"])):
        arrays = {}
        for key in raw.files:
            m = re.fullmatch(rf"(\w+)_([xyuv]){k}", key)
            if m:
                arrays.setdefault(m.group(1), {})[m.group(2)] = raw[key]
        frames.append(dict(t=float(raw[f"t{k}"]), count=int(raw[f"count{k}"]), arrays=arrays))
    return sorted(frames, key=lambda f: f["t"])


def run_pysph(pysph, module, cls, out_dir, args, times=()):
    """Run one PySPH example as a subprocess; return its log timings and output frames."""
    python = os.path.join(os.path.dirname(pysph), "python")
    os.makedirs(out_dir, exist_ok=True)
    cmd = [python, os.path.abspath(__file__), "_pysph-app", module, cls]
    if len(times):
        cmd += ["--times", ",".join(f"{t:.10g}" for t in times)]
    cmd += ["--", "--no-openmp", "-d", out_dir, *args]
    env = dict(os.environ, **ONE_THREAD)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    total = time.perf_counter() - t0
    log = proc.stdout + proc.stderr
    with open(os.path.join(out_dir, "run.log"), "w") as fh:
        fh.write(" ".join(cmd) + "\n" + log)
    if proc.returncode != 0:
        raise RuntimeError(f"PySPH {module} failed (exit {proc.returncode}); log in {out_dir}/run.log:\n{log[-3000:]}")
    run_s = float(re.search(r"Run took: ([\d.]+) secs", log).group(1))
    setup_s = float(re.search(r"Setup took: ([\d.]+) secs", log).group(1))
    with_ghosts = int(re.search(r"Total: (\d+)", log).group(1))  # incl. periodic ghost copies
    npz = os.path.join(out_dir, "frames.npz")
    dump = subprocess.run([python, os.path.abspath(__file__), "_pysph-dump", out_dir, npz], capture_output=True,
                          text=True, env=env)
    if dump.returncode != 0:
        raise RuntimeError(f"reading PySPH output failed:\n{dump.stderr[-3000:]}")
    return dict(run_s=run_s, setup_s=setup_s, process_s=total, particles_with_ghosts=with_ghosts,
                cmd=" ".join(cmd[1:]), frames=_load_dump(npz))


def pysph_version(pysph):
    python = os.path.join(os.path.dirname(pysph), "python")
    out = subprocess.run([python, "-c", "import pysph; print(pysph.__version__)"], capture_output=True, text=True)
    return out.stdout.strip() or "unknown"


# ---- warpsph side ------------------------------------------------------------------------


def dam_break_toml(variant, dx, nx, ny, nw, c0):
    """The dam break on PySPH's geometry: column nx x ny dx, tank nw dx wide (faces at 0 and nw dx)."""
    matched = variant == "matched"
    width, height, wall_h = nx * dx, ny * dx, 136 * dx
    return f"""
[scene]
name = "dam-break-pysph-{variant}"
description = "PySPH dam_break_2d geometry ({variant})"
dim = 2

[domain]
lo = [0.0, 0.0]
hi = [{nw * dx:.10g}, {200 * dx:.10g}]
periodic = [false, false]

[solver]
dx = {dx:.10g}
t_end = 1.0
gravity = [0.0, -9.81]
cfl = {0.3 if matched else 0.25}
force_number = {0.3 if matched else 0.25}
variable_h = {"true" if matched else "false"}

[water]
density = 1000.0
sound_speed = {c0:.10g}
viscosity = {0.0 if matched else 1.0e-6}
artificial_viscosity = {0.1 if matched else 0.02}
density_diffusion = {0.0 if matched else 0.1}

[[block]]
lo = [0.0, 0.0]
hi = [{width:.10g}, {height:.10g}]
pressure = "{"zero" if matched else "hydrostatic"}"

[[wall]]
kind = "box"
lo = [0.0, 0.0]
hi = [{nw * dx:.10g}, {wall_h:.10g}]
open = ["y+"]
slip = "free-slip"
"""


def poiseuille_toml(variant, dx, nx, ny, c0):
    return f"""
[scene]
name = "poiseuille-pysph-{variant}"
description = "PySPH poiseuille set-up ({variant})"
dim = 2

[domain]
lo = [0.0, 0.0]
hi = [{nx * dx:.10g}, {ny * dx:.10g}]
periodic = [true, false]

[solver]
dx = {dx:.10g}
t_end = 1.0
gravity = [{POIS_F:.10g}, 0.0]

[water]
density = {POIS_RHO}
sound_speed = {c0:.10g}
viscosity = {POIS_NU}

[[block]]
lo = [0.0, 0.0]
hi = [{nx * dx:.10g}, {ny * dx:.10g}]
pressure = "zero"

[[wall]]
kind = "box"
lo = [0.0, 0.0]
hi = [{nx * dx:.10g}, {ny * dx:.10g}]
slip = "no-slip"
"""


def run_ours(toml, times, device, on_frame):
    """Warm-up run (50 steps), then a fresh run through ``times``; on_frame(t, frame) at each.
    Returns steps, stepping wall time (advance_to only), particle and ghost counts."""
    import warpsph  # noqa: PLC0415
    from warpsph.simulation import Simulation  # noqa: PLC0415
    from warpsph.solver import InstabilityError  # noqa: PLC0415

    scene = warpsph.load_scene(toml, is_text=True)
    scene.solver.max_steps = 50
    warm = Simulation(scene, device)
    warm.advance_to(times[-1])
    del warm
    scene = warpsph.load_scene(toml, is_text=True)
    t0 = time.perf_counter()
    sim = Simulation(scene, device)
    build_s = time.perf_counter() - t0
    wall, error = 0.0, None
    for t in times:
        t0 = time.perf_counter()
        try:
            sim.advance_to(t)
        except InstabilityError as exc:
            wall += time.perf_counter() - t0
            error = str(exc).splitlines()[0]
            break
        wall += time.perf_counter() - t0
        on_frame(t, sim.frame().layers["water"])
    return dict(fluid=sim.model.particle_count, boundary=sim.model.walls.count, steps=sim.state.step,
                t_reached=sim.state.time_host(), wall_s=wall, build_s=build_s, error=error)


# ---- the two cases --------------------------------------------------------------------------


def _cost(row):
    ps = row["steps"]
    row["us_per_fluid_particle_step"] = row["wall_s"] / (row["fluid"] * ps) * 1e6 if ps else None
    row["us_per_particle_step_all"] = row["wall_s"] / ((row["fluid"] + row["boundary"]) * ps) * 1e6 if ps else None
    return row


def case_dam_break(args):
    from warpsph import analysis as A  # noqa: PLC0415

    Tref_all, Zref_all = A.dam_break_reference()
    keep = (Tref_all > 0) & (Tref_all <= args.dam_T_end + 1e-9)
    Tref, Zref = Tref_all[keep], Zref_all[keep]
    # PySPH: 34 x 67 particles spread over 1 x 2 m (spacing 1/33 m) with dx = 0.03 m's mass and h;
    # warpsph: the same 34 x 67 on its lattice at dx = 1/33 m, tank 132 dx = 4.0 m (PySPH's: 3.99 m)
    dx_p, dx, nx, ny, nw = 0.03, 1.0 / 33.0, 34, 67, 132
    L = nx * dx  # warpsph's column width (its initial front)
    rows = []

    def front_errors(Z):
        rel = (np.asarray(Z) - Zref[:len(Z)]) / Zref[:len(Z)]
        return dict(Z=[round(float(z), 4) for z in Z], front_rel_err=[round(float(r), 4) for r in rel],
                    front_mean_abs_rel_err=float(np.abs(rel).mean()) if len(rel) else None,
                    front_max_abs_rel_err=float(np.abs(rel).max()) if len(rel) else None)

    # PySPH: its column width L_p from its own initial front and wall face; its times T_ref/sqrt(2g/L_p)
    L_p = 1.03  # 34 particles at 0.03 .. 1.03 m, wall particles at x = 0: face at 0.015, front at 1.045 (checked below)
    times_p = Tref / np.sqrt(2 * G / L_p)
    out = os.path.join(args.out, "pysph_dam_break_2d")
    r = run_pysph(args.pysph, "dam_break_2d", "DamBreak2D", out,
                  ["--tf", f"{times_p[-1]:.10g}", "--pfreq", "1000000"], times_p)
    f0 = r["frames"][0]
    xb = f0["arrays"]["boundary"]["x"]
    fl = f0["arrays"]["fluid"]
    assert len(fl["x"]) == nx * ny, len(fl["x"])
    x_face = float(xb[xb < fl["x"].min() - 1e-9].max() + 0.5 * dx_p)  # innermost left wall particles + dx/2
    L_p_measured = A.dam_break_front(np.c_[fl["x"] - x_face, fl["y"]], dx_p)
    assert abs(L_p_measured - L_p) < 1e-9, L_p_measured
    Z = []
    for t in times_p:
        f = min(r["frames"], key=lambda fr: abs(fr["t"] - t))
        if abs(f["t"] - t) > 1e-6:
            break
        a = f["arrays"]["fluid"]
        Z.append(A.dam_break_front(np.c_[a["x"] - x_face, a["y"]], dx_p) / L_p)
    last = r["frames"][-1]
    rows.append(_cost(dict(code="PySPH 1.0b2", variant="dam_break_2d (wcsph)", fluid=len(fl["x"]),
                           boundary=len(xb), steps=last["count"], t_reached=last["t"], wall_s=r["run_s"],
                           setup_s=r["setup_s"], cmd=r["cmd"], L=L_p, **front_errors(Z))))
    print(f"PySPH dam break: {rows[-1]['steps']} steps, run {r['run_s']:.1f} s", flush=True)

    times = Tref / np.sqrt(2 * G / L)
    for variant in ("matched", "own"):
        toml = dam_break_toml(variant, dx, nx, ny, nw, PYSPH_DAM_C0)
        Z = []
        res = run_ours(toml, times, args.device,
                       lambda t, f: Z.append(A.dam_break_front(f["position"], dx) / L))
        rows.append(_cost(dict(code="warpsph", variant=variant, **res, L=L, **front_errors(Z), scene=toml)))
        print(f"warpsph dam break ({variant}): {res['steps']} steps, {res['wall_s']:.1f} s", flush=True)
    return dict(L_pysph=L_p, L_warpsph=L, dx_pysph=dx_p, dx_warpsph=dx, T_end=float(Tref[-1]),
                t_end_pysph=float(times_p[-1]), t_end=float(times[-1]), T_ref=Tref.tolist(),
                Z_ref=Zref.tolist(), rows=rows)


def case_poiseuille(args):
    from warpsph import analysis as A  # noqa: PLC0415

    dx, nx, ny = 1.0 / 60.0, 24, 60
    t_end = args.poiseuille_tau * POIS_LY**2 / POIS_NU
    ref = dict(width=POIS_LY, force=POIS_F, nu=POIS_NU)

    def errors(y, u, t):
        pos = np.c_[np.zeros_like(y), y]
        vel = np.c_[u, np.zeros_like(u)]
        l2_umax, linf_umax = A.poiseuille_errors(pos, vel, t, **ref)
        return dict(rel_l2=A.relative_l2(u, A.poiseuille_velocity(y, t, **ref)), l2_over_umax=l2_umax,
                    linf_over_umax=linf_umax,
                    u_centre_over_steady=float(np.mean(u[np.abs(y - 0.5 * POIS_LY) < dx]) / POIS_UMAX))

    rows = []
    out = os.path.join(args.out, "pysph_poiseuille")
    r = run_pysph(args.pysph, "poiseuille", "PoiseuilleFlow", out, ["--tf", f"{t_end:.10g}", "--pfreq", "1000000"])
    last = r["frames"][-1]
    fl = last["arrays"]["fluid"]
    assert len(fl["x"]) == nx * ny, len(fl["x"])
    rows.append(_cost(dict(code="PySPH 1.0b2", variant="poiseuille (tvf)", fluid=len(fl["x"]),
                           boundary=len(last["arrays"]["channel"]["x"]), steps=last["count"], t_reached=last["t"],
                           wall_s=r["run_s"], setup_s=r["setup_s"], cmd=r["cmd"],
                           particles_with_periodic_ghosts=r["particles_with_ghosts"],
                           **errors(fl["y"], fl["u"], last["t"]))))
    print(f"PySPH poiseuille: {rows[-1]['steps']} steps, run {r['run_s']:.1f} s", flush=True)

    for variant, c0 in (("matched", 10 * POIS_UMAX), ("own", 500 * POIS_UMAX)):
        toml = poiseuille_toml(variant, dx, nx, ny, c0)
        got = {}
        res = run_ours(toml, [t_end], args.device, lambda t, f: got.update(f=f))
        err = {}
        if "f" in got:
            f = got["f"]
            err = errors(f["position"][:, 1], f["velocity"][:, 0], res["t_reached"])
        rows.append(_cost(dict(code="warpsph", variant=variant, **res, **err, scene=toml)))
        print(f"warpsph poiseuille ({variant}): {res['steps']} steps, {res['wall_s']:.1f} s", flush=True)
    u_centre = A.poiseuille_velocity(np.array([0.5 * POIS_LY]), t_end, **ref)[0] / POIS_UMAX
    return dict(dx=dx, tau_end=args.poiseuille_tau, t_end=t_end, u_max=POIS_UMAX, force=POIS_F,
                u_centre_series=float(u_centre), rows=rows)


# ---- report ---------------------------------------------------------------------------------


def _g(v, fmt=".3g"):
    return "" if v is None else format(v, fmt)


def _cost_cells(r, base):
    """run s, µs per fluid particle-step, its ratio to PySPH's, the same counting boundary particles."""
    f, a = r["us_per_fluid_particle_step"], r["us_per_particle_step_all"]
    return (f"{r['wall_s']:.1f} | {_g(f)} | {_g(f / base['us_per_fluid_particle_step'], '.2f')} | {_g(a)} | "
            f"{_g(a / base['us_per_particle_step_all'], '.2f')}")


COST_HEAD = "run s | µs / fluid particle-step | × PySPH | µs / particle-step (fluid + boundary) | × PySPH"


def tables(res):
    out = []
    db = res["cases"]["dam_break"]
    base = db["rows"][0]
    out += [f"\n### Dam break to T = {db['T_end']:.2f}, front Z = x/L against Koshizuka & Oka (1996)",
            f"| code | set-up | fluid | boundary | steps | {COST_HEAD} | mean abs rel. error | max abs rel. error "
            "| Z at T = " + ", ".join(f"{t:.2f}" for t in db["T_ref"]) + " |",
            "|" + "---|" * 14]
    for r in db["rows"]:
        status = "" if not r.get("error") else f" (stopped: {r['error']})"
        out.append(f"| {r['code']} | {r['variant']}{status} | {r['fluid']:,} | {r['boundary']:,} | {r['steps']:,} | "
                   f"{_cost_cells(r, base)} | {_g(r['front_mean_abs_rel_err'], '.1%')} | "
                   f"{_g(r['front_max_abs_rel_err'], '.1%')} | " + ", ".join(f"{z:.2f}" for z in r["Z"]) + " |")
    out.append("| experiment | | | | | | | | | | | | | " + ", ".join(f"{z:.2f}" for z in db["Z_ref"]) + " |")
    po = res["cases"]["poiseuille"]
    base = po["rows"][0]
    out += [f"\n### Poiseuille to tau = nu t/Ly^2 = {po['tau_end']:g} (t = {po['t_end']:g}), u_x against the "
            "start-up series",
            f"| code | set-up | fluid | boundary | steps | {COST_HEAD} | rel. L2 ‖u−u_ref‖/‖u_ref‖ | RMS / u_max "
            "| max / u_max | u_centre / u_steady |",
            "|" + "---|" * 14]
    for r in po["rows"]:
        status = "" if not r.get("error") else f" (stopped: {r['error']})"
        out.append(f"| {r['code']} | {r['variant']}{status} | {r['fluid']:,} | {r['boundary']:,} | {r['steps']:,} | "
                   f"{_cost_cells(r, base)} | {_g(r.get('rel_l2'))} | {_g(r.get('l2_over_umax'))} | "
                   f"{_g(r.get('linf_over_umax'))} | {_g(r.get('u_centre_over_steady'), '.4f')} |")
    series_centre = float(res["cases"]["poiseuille"]["u_centre_series"])
    out.append(f"| series | | | | | | | | | | | | | {series_centre:.4f} |")
    return "\n".join(out)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "_pysph-app":
        return _pysph_app(argv[1:])
    if argv and argv[0] == "_pysph-dump":
        return _pysph_dump(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pysph", default="/tmp/pysph-venv/bin/pysph",
                    help="the PySPH venv's pysph script; its examples run with the python beside it")
    ap.add_argument("--dam-T-end", type=float, default=2.72, help="dam break end T = t sqrt(2g/L) (reference points "
                    "up to it)")
    ap.add_argument("--poiseuille-tau", type=float, default=0.25, help="Poiseuille end tau = nu t / Ly^2")
    ap.add_argument("--cases", nargs="+", default=["dam_break", "poiseuille"])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", default="benchmarks/out/peer_pysph", help="PySPH output folders and logs")
    ap.add_argument("--json", default="benchmarks/results/cpu_peer_pysph.json")
    args = ap.parse_args(argv)
    for k, v in ONE_THREAD.items():
        os.environ.setdefault(k, v)
    args.out = os.path.abspath(args.out)
    os.makedirs(args.out, exist_ok=True)

    import warp as wp  # noqa: PLC0415

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=ROOT).stdout.strip()
    res = dict(date=datetime.date.today().isoformat(), commit=commit, warp=wp.__version__,
               pysph=pysph_version(args.pysph), device=f"{args.device} (warpsph: Warp CPU kernels, one thread; "
               "PySPH: serial Cython, no --openmp)",
               machine="shared 2-core CPU (other jobs running): compare ratios within one run",
               cases={}, differences=DIFFERENCES)
    runs = {"dam_break": case_dam_break, "poiseuille": case_poiseuille}
    for name in args.cases:
        res["cases"][name] = runs[name](args)
    if set(res["cases"]) == {"dam_break", "poiseuille"}:
        print(tables(res))
    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    with open(args.json, "w") as fh:
        json.dump(res, fh, indent=1)
    print(f"\nJSON: {args.json}")


if __name__ == "__main__":
    main()
