"""One sheet-pile piping run, its heave series kept in JSON (written after every frame, so a
run cut short keeps what it reached). Many of these run side by side on one GPU
(benchmarks/gpu_piping.sh): each is launch-bound at these sizes.

    python benchmarks/piping_sweep.py ramp sheet-pile-loose --dx 0.005 --ramp-time 6 --json out.json
    python benchmarks/piping_sweep.py hold sheet-pile-dense --dx 0.0025 --t-end 3 --json out.json

ramp: the head difference ramps as `warpsph critical-head` does by default (from 0.9 to 1.4 x
Terzaghi's reference at 0.020 m/s, warpsph.piping.ramp_plan; --h-start, --h-end, --rate or --ramp-time),
stopping once the prism heave passes --stop (default 4 dx); hold: a constant head (--head, or
the scene's own) for --t-end. Every frame records t, H (the reservoirs' median heads), H_surface
(their heads at the soil surface, reservoir.free_water_heads(at=T)), the prism heave, the largest soil
displacement, the prism-base effective stress and pore head, the reservoirs' moved mass, the
wall time and the step count.

A run longer than one GPU call (a call's limit is 600 s) goes in parts: --checkpoint writes
``<json>.ckpt.h5`` after every frame (warpsph.checkpoint: the whole state, atomically), --wall-limit S
stops after the first frame past S seconds of this part, and --resume continues from the checkpoint
with the same arguments, appending to the JSON. On the CPU the resumed series is the uninterrupted
one bit for bit (tests/test_piping_sweep_resume.py).

    python benchmarks/piping_sweep.py ramp sheet-pile-dense --dx 0.00125 --json d.json --checkpoint --wall-limit 540
    python benchmarks/piping_sweep.py ramp sheet-pile-dense --dx 0.00125 --json d.json --checkpoint --wall-limit 540 --resume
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
from warpsph import checkpoint as ckp
from warpsph.config import PORE_PRESSURE_GRADIENTS, rechecked, scene_to_toml
from warpsph.piping import (PileGeometry, check_lattice, prism_base_head, prism_base_stress, prism_heave, ramp_plan,
                            ramp_scene, reference_or_nan, with_head)
from warpsph.reservoir import free_water_heads
from warpsph.simulation import Simulation


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=["ramp", "hold"])
    ap.add_argument("scene")
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--dx", type=float, default=None, help="particle spacing [m] (default: the scene's)")
    ap.add_argument("--ramp-time", type=float, default=None, help="ramp duration [s] (default: from --rate)")
    ap.add_argument("--rate", type=float, default=None, help="dH/dt [m/s] (default 0.020)")
    ap.add_argument("--h-start", type=float, default=None)
    ap.add_argument("--h-end", type=float, default=None)
    ap.add_argument("--head", type=float, default=None, help="hold: head difference [m] (default: the scene's)")
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--stop", type=float, default=None, help="ramp: stop once the prism heave exceeds this [m]")
    ap.add_argument("--rigid", action="store_true", help="rigid skeleton (law = rigid): the seepage field alone")
    ap.add_argument("--stress-diffusion", type=float, default=None, help="soil stress diffusion zeta (default: the scene's)")
    ap.add_argument("--permeability", type=float, default=None, help="soil permeability k [m/s] (default: the scene's)")
    ap.add_argument("--former-forms", action="store_true",
                    help="hydrostatic diffusion correction and symmetric grad p in soil (the defaults before session 7)")
    ap.add_argument("--gradient", default=None, choices=PORE_PRESSURE_GRADIENTS,
                    help="water.pore_pressure_gradient (default: the scene's, auto = consistent with soil)")
    ap.add_argument("--pore-shifting", type=float, default=None, help="water.pore_shifting A (default: the scene's; unset: 2 with soil)")
    ap.add_argument("--graph", action="store_true", help="capture the step as a CUDA graph (warp >= 1.20)")
    ap.add_argument("--direct", action="store_true", help="launch every kernel directly (no graph)")
    ap.add_argument("--jitter", type=float, default=0.0,
                    help="move each soil particle by a uniform offset in [-J dx, J dx] per axis at the start "
                         "(Simulation.jitter; an ensemble member, e.g. 1e-4)")
    ap.add_argument("--seed", type=int, default=0, help="the jitter's seed")
    ap.add_argument("--json", required=True)
    ap.add_argument("--checkpoint", action="store_true",
                    help="write the state to <json>.ckpt.h5 after every frame (for --resume)")
    ap.add_argument("--wall-limit", type=float, default=None,
                    help="stop after the first frame past this many seconds of this invocation [s]")
    ap.add_argument("--resume", action="store_true",
                    help="continue the run in <json> from <json>.ckpt.h5 (the same arguments otherwise)")
    args = ap.parse_args(argv)
    if args.wall_limit is not None and not (math.isfinite(args.wall_limit) and args.wall_limit >= 0.0):
        ap.error(f"--wall-limit = {args.wall_limit}: must be a finite number of seconds >= 0")
    if not (math.isfinite(args.jitter) and 0.0 <= args.jitter < 0.5):
        ap.error(f"--jitter = {args.jitter}: must be >= 0 and < 0.5 (in units of dx)")
    wp.config.log_level = wp.LOG_WARNING
    sc = warpsph.builtin_scene(args.scene)
    if args.dx:
        sc.solver.dx = args.dx
    dx = sc.solver.dx
    if args.rigid:
        sc.soil.law = "rigid"
    if args.stress_diffusion is not None:
        sc.soil.stress_diffusion = args.stress_diffusion
    if args.permeability is not None:
        sc.soil.permeability = args.permeability
    if args.former_forms:
        sc.water.diffusion_correction, sc.water.pore_pressure_gradient = "hydrostatic", "symmetric"
    if args.gradient is not None:
        sc.water.pore_pressure_gradient = args.gradient
    if args.pore_shifting is not None:
        sc.water.pore_shifting = args.pore_shifting
    sc = rechecked(sc)  # the overrides checked by name and range
    check_lattice(sc)
    ref = reference_or_nan(sc)  # nan without scipy: pass --h-start/--h-end
    if args.mode == "ramp":
        h0, h1, ramp_time = ramp_plan(sc, args.h_start, args.h_end, args.ramp_time, args.rate, reference=ref)
        sc = ramp_scene(sc, h0, h1, ramp_time)
        stop = args.stop or 4.0 * dx
    else:
        sc.solver.t_end, ramp_time = args.t_end, 0.0
        if args.head is not None:
            sc = with_head(sc, args.head)
        stop = math.inf
    geom = PileGeometry.from_scene(sc)
    t0 = time.perf_counter()
    sim = Simulation(sc, args.device, graph=True if args.graph else False if args.direct else None)
    ck_path = args.json + ckp.SUFFIX
    prior = _resume(sim, sc, args, ck_path) if args.resume else None
    if args.jitter and prior is None:
        sim.jitter("soil", args.jitter * dx, seed=args.seed)
    n_part = sum(len(v["position"]) for v in sim.frame().layers.values())
    rec = prior or dict(mode=args.mode, scene=args.scene, former_forms=args.former_forms, gradient=args.gradient, pore_shifting=sim.model.layers['water'].material.pore_shifting, dx=dx, permeability=sc.soil.permeability, reference=ref,
               particles=n_part, device=args.device, precision=warpsph.PRECISION, jitter=args.jitter, seed=args.seed,
               gpu=wp.get_device(args.device).name, ramp_time=ramp_time,
               t=[], H=[], H_surface=[], heave=[], dmax=[], dmax_at=[], base_stress=[], base_head=[], moved=[], wall=[], steps=[])
    done = len(rec["t"])
    if rec["wall"]:  # the wall clock goes on from the part before
        t0 -= rec["wall"][-1]
    t_part = time.perf_counter()
    if done and (rec["heave"][-1] > stop or done == args.frames):
        print(f"{args.json}: the run had already ended (t = {rec['t'][-1]:.3f} s, heave "
              f"{rec['heave'][-1] * 1e3:.3f} mm)")
        return
    for k in range(done + 1, args.frames + 1):
        t = sc.solver.t_end * k / args.frames
        sim.advance_to(t)
        fr = sim.frame()
        hu, hd = free_water_heads(fr, sc.reservoir, dx, sc.water.density, y_min=geom.T)
        heave = prism_heave(fr, geom, dx)
        rec["t"].append(t)
        rec["H"].append(hu - hd)
        hus, hds = free_water_heads(fr, sc.reservoir, dx, sc.water.density, y_min=geom.T, at=geom.T)
        rec["H_surface"].append(hus - hds)  # the heads at the soil surface (what the ground sees; THEORY section 7)
        rec["heave"].append(heave)
        u = np.linalg.norm(fr.layers["soil"]["displacement"], axis=1)
        rec["dmax"].append(float(u.max()))  # largest |u|, and where that particle is (x, y)
        rec["dmax_at"].append([float(c) for c in fr.layers["soil"]["position"][int(u.argmax()), :2]])
        rec["base_stress"].append(prism_base_stress(fr, geom, dx))
        rec["base_head"].append(prism_base_head(fr, geom, dx, sc.water.density, hd))
        moved = sim.reservoirs.moved_mass() if sim.reservoirs is not None else 0.0
        rec["moved"].append(moved)  # mass moved by the reservoirs so far [kg]
        rec["wall"].append(time.perf_counter() - t0)
        rec["steps"].append(sim.state.step)
        _write_json(args.json, rec, ck_path if args.checkpoint else None, sim,
                    ckp.RunPoint(out_dir=os.path.dirname(os.path.abspath(ck_path)), frame_count=k + 1,
                                 frames=args.frames, t_end=sc.solver.t_end, h5=False))
        print(f"{args.scene} dx {dx:g} t {t:.3f} H {hu - hd:.4f} heave {heave * 1e3:.3f} mm "
              f"base sigma' {rec['base_stress'][-1]:.0f} Pa h_a/H {rec['base_head'][-1] / max(hu - hd, 1e-9):.3f} "
              f"wall {rec['wall'][-1]:.0f} s", flush=True)
        if heave > stop:
            break
        if k < args.frames and args.wall_limit is not None and time.perf_counter() - t_part > args.wall_limit:
            print(f"{args.json}: stopped at t = {t:.3f} s after {time.perf_counter() - t_part:.0f} s "
                  f"(--wall-limit); go on with --resume", flush=True)
            break


def _write_json(path: str, rec: dict, ck_path=None, sim=None, point=None) -> None:
    """The record to ``path``; with ``ck_path`` the checkpoint of the same frame too. Order: the record to
    <json>.tmp, the checkpoint (atomic), then the rename, so that a kill at any moment leaves a checkpoint
    and a record of the same frame (<json> or, between the last two, <json>.tmp: _resume takes either)."""
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(rec, fh)
    if ck_path is not None:
        ckp.write_checkpoint(sim, ck_path, point)
    os.replace(tmp, path)


def _resume(sim, sc, args, ck_path: str):
    """The record so far, with sim restored to the checkpoint at its last frame; SystemExit naming what
    does not match (a missing file, another scene or other arguments, frames out of step)."""
    for path in (args.json, ck_path):
        if not os.path.exists(path):
            raise SystemExit(f"--resume: {path} not found (write it with --checkpoint)")
    ck = ckp.read_checkpoint(ck_path)
    rec = None
    for path in (args.json, args.json + ".tmp"):  # the record of the checkpoint's frame (see _write_json)
        if os.path.exists(path):
            with open(path) as fh:
                rec = json.load(fh)
            if len(rec["t"]) + 1 == ck.point.frame_count:
                break
    if ck.scene_toml != scene_to_toml(sc):
        raise SystemExit(f"--resume: {ck_path} holds another scene than these arguments build "
                         "(scene, --dx and the other overrides must be the run's own, and the code the same)")
    mine = dict(mode=args.mode, scene=args.scene, jitter=args.jitter, seed=args.seed)
    theirs = {k: rec.get(k) for k in mine}
    if theirs != mine:
        raise SystemExit(f"--resume: {args.json} was written by {theirs}, not {mine}")
    if ck.point.frames != args.frames or ck.point.frame_count != len(rec["t"]) + 1:
        raise SystemExit(f"--resume: {ck_path} is at frame {ck.point.frame_count - 1} of {ck.point.frames}, "
                         f"{args.json} at frame {len(rec['t'])} of --frames {args.frames}")
    ckp.restore(sim, ck)
    return rec


if __name__ == "__main__":
    main()
