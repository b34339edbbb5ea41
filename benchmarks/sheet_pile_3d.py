"""The 3-D sheet pile of finite width: the SPH head field against the 3-D Laplace reference.

    python benchmarks/sheet_pile_3d.py [--dx 0.005] [--depth 0.2] [--width 0.05 0.15] [--rigid]
        [--pore-shifting A] [--periodic-z] [--two-d] [--water FIELD=VALUE ...] [--t-end 0.4] [--frames 8]
        [--device cuda:0] [--json out.json]

The built-in sheet-pile-3d (or a slab of it, ``--depth``/``--width``: piping.slab_3d; at dx 1 cm
the pile is 1 cm thick) runs to ``--t-end``; at each frame the pore water's head
phi = (h - h_d)/(h_u - h_d), h = p/(rho_w g) + y, normalised by the reservoirs' measured heads
(reservoir.free_water_heads), is compared with warpsph.seepage3d's Laplace solution of the same
geometry (RMS over the pore water more than dx below the surface and more than dx from the pile),
in the gaps round the pile's ends and behind it separately; and the mean head on the prism's
base over the pile's width (piping.prism_base_head) with the reference's (what sets Terzaghi's
H_c), and ``prism_err``: the weighted mean of phi - phi_ref on the particles of the prism's
base (piping.prism_base_weights), the SPH error there, free of where the particles sample the
base (at dx 1 cm the strip's four columns start dx/2 from the pile, where the head is
steepest: the reference read at them is about 2 % below its mean over the base). Each also
normalised by the reservoirs' heads at the soil surface (``*_surface``), the Laplace problem's
boundary values. With a deformable skeleton the prism heave is printed as well. The 2-D
counterpart is VALIDATION.md case 11 (tests/test_coupling.py::test_sheet_pile_seepage_head_field).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import warp as wp

from warpsph import piping
from warpsph.config import ConfigError, rechecked
from warpsph.reservoir import free_water_heads
from warpsph.simulation import Simulation

G = 9.81


def compare(frame, sc, geom, ref):
    """RMS of phi - phi_ref (all, gaps, behind the pile), its mean (all; and deep downstream: more than
    D/1.5 past the pile's face and below the tip's height, where the slow drift of RESULTS session 21 shows most),
    prism-base head against the reference;
    phi normalised by the reservoirs' median heads, and (``*_surface``) by their heads at the soil
    surface (free_water_heads(at=T): the Laplace problem's boundary values; in 3-D the free water's
    head drifts with depth, so its median misses them by ~1 % of H at dx 1 cm, docs/THEORY.md section 7)."""
    dx = sc.solver.dx
    rho = sc.water.density
    w = frame.layers["water"]
    x = w["position"]
    near = (np.abs(x[:, 0] - geom.x_p) < 0.5 * geom.thickness + dx) & (x[:, 1] > geom.T - geom.D - dx)
    if geom.z_range is not None:
        z0, z1 = geom.z_range
        near &= (x[:, 2] > z0 - dx) & (x[:, 2] < z1 + dx)
    pores = (x[:, 1] < geom.T - dx) & ~near
    if geom.z_range is None:  # the 2-D section: no gaps
        gap = np.zeros(int(pores.sum()), bool)
        ref_phi = ref.head_at(x[pores, 0], x[pores, 1])
    else:
        gap = (x[pores, 2] < z0) | (x[pores, 2] > z1)
        ref_phi = ref.head_at(x[pores, 0], x[pores, 1], x[pores, 2])
    rms = lambda e: float(np.sqrt(np.mean(e**2))) if len(e) else float("nan")  # noqa: E731
    wb = piping.prism_base_weights(x, geom, dx)  # the prism base's particles and the reference there
    on = wb > 0
    ref_b = ref.head_at(*(x[on, k] for k in range(sc.scene.dim)))
    deep = (x[pores, 0] > geom.x_p + 0.5 * geom.thickness + geom.D / 1.5) & (x[pores, 1] < geom.T - geom.D / 1.5)
    row = {}
    for tag, at in (("", None), ("_surface", geom.T)):
        hu, hd = free_water_heads(frame, sc.reservoir, dx, rho, y_min=geom.T, at=at)
        phi = (w["pressure"] / (rho * G) + x[:, 1] - hd) / (hu - hd)
        err = phi[pores] - ref_phi
        row.update({f"H{tag}": hu - hd, f"rms{tag}": rms(err), f"rms_gaps{tag}": rms(err[gap]),
                    f"mean{tag}": float(np.mean(err)), f"mean_deep_downstream{tag}": float(np.mean(err[deep])),
                    f"rms_behind{tag}": rms(err[~gap]),
                    f"prism_head{tag}": piping.prism_base_head(frame, geom, dx, rho, hd) / (hu - hd),
                    f"prism_err{tag}": float(np.sum(wb[on] * (phi[on] - ref_b)) / wb[on].sum())})
    row["prism_head_ref"] = ref.prism_excess_head()
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, default=0.005)
    ap.add_argument("--depth", type=float, help="slab depth [m] (default: the scene's 0.2 m)")
    ap.add_argument("--width", type=float, nargs=2, help="the embedded pile's z-range [m] (default 0.05 0.15)")
    ap.add_argument("--rigid", action="store_true", help="rigid skeleton: the seepage field alone")
    ap.add_argument("--pore-shifting", type=float, help="water.pore_shifting (default: the scene's)")
    ap.add_argument("--periodic-z", action="store_true", help="periodic along z (no walls at the slab's faces)")
    ap.add_argument("--two-d", action="store_true", help="the 2-D section instead (piping.section_2d: sheet-pile-loose "
                    "with the same pile), for a full-width slab's counterpart")
    ap.add_argument("--water", nargs="+", default=[], metavar="FIELD=VALUE",
                    help="water material overrides, e.g. density_diffusion=0 diffusion_correction=hydrostatic")
    ap.add_argument("--t-end", type=float, default=0.4)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    wp.config.quiet = True
    try:
        if args.two_d:
            if args.depth is not None or args.width is not None or args.periodic_z:
                raise ConfigError("--two-d takes no --depth, --width or --periodic-z")
            sc = piping.section_2d(args.dx, rigid=args.rigid)
        else:
            sc = piping.slab_3d(args.dx, args.depth, args.width, rigid=args.rigid)
        if args.pore_shifting is not None:
            sc.water.pore_shifting = args.pore_shifting
        for item in args.water:
            key, _, value = item.partition("=")
            if not hasattr(sc.water, key) or not value:
                raise ConfigError(f"--water {item!r}: expected FIELD=VALUE with FIELD a water field")
            try:
                setattr(sc.water, key, float(value))
            except ValueError:
                setattr(sc.water, key, value)
        if args.periodic_z:
            sc.domain.periodic[2] = True
        sc = rechecked(sc)
        piping.check_lattice(sc)
    except ConfigError as e:  # the overrides checked by name and range
        ap.error(str(e))
    geom = piping.PileGeometry.from_scene(sc)
    t0 = time.perf_counter()
    ref = piping.reference_field(geom, piping.reference_step(sc))
    t_ref = time.perf_counter() - t0
    sim = Simulation(sc, args.device)
    n = sim.model.particle_count
    three = sc.scene.dim == 3
    depth = sc.domain.hi[2] if three else None
    print(f"{sc.scene.name} dx {args.dx} depth {depth} pile z {geom.z_range} rigid {args.rigid}: "
          f"{n:,} particles; reference grid {ref.dx} m ({ref.h.size:,} cells, {t_ref:.0f} s); "
          f"H_c (prism over the width) {piping.reference_critical_head(sc, ref):.4f} m", flush=True)
    rows = []
    t0 = time.perf_counter()
    for k in range(1, args.frames + 1):
        t = args.t_end * k / args.frames
        sim.advance_to(t)
        fr = sim.frame()
        row = {"t": t, **compare(fr, sc, geom, ref), "steps": sim.state.step, "wall": time.perf_counter() - t0}
        if not args.rigid:
            row["prism_heave"] = piping.prism_heave(fr, geom, args.dx)
        rows.append(row)
        print(json.dumps({k2: (round(v, 5) if isinstance(v, float) else v) for k2, v in row.items()}), flush=True)
        if args.json:
            with open(args.json, "w") as fh:
                json.dump({"dx": args.dx, "dim": sc.scene.dim, "depth": depth, "width": geom.z_range,
                           "rigid": args.rigid, "pore_shifting": sc.water.pore_shifting, "water": args.water,
                           "periodic_z": bool(three and sc.domain.periodic[2]),
                           "particles": n, "device": args.device, "reference_dx": ref.dx, "rows": rows}, fh,
                          indent=1)


if __name__ == "__main__":
    main()
