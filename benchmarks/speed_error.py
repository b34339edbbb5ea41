"""Speed against error (issue 6): error against wall time, log-log, from the JSON the validation
scripts write, with the observed convergence order per case.

    python benchmarks/speed_error.py results/h100_validation_water.json results/cpu_validation_water_s13.json \
        [--png results/speed_error.png] [--md results/speed_error.md]

Reads files written by benchmarks/validation.py and soil_validation.py ({"device": ..., "results":
{case: [rows]}}), coupling_validation.py ({"device": ..., "rows": [rows with "case"]}),
darcy_reservoirs.py --dx (a list of such rows, each with its "device"), ``wall_s`` per
row (its Darcy rows vary k at one dx, not a resolution series, and are left out), and piping_sweep.py's ramps
(one run per file, one point: case "critical-head SCENE", the head at the scene's onset heave, 0.5 mm, read by
warpsph.piping.heave_onset_reading against the file's Terzaghi reference, the run's wall time, its card and
precision; files from before session 27 carry no precision and count as float32). Points
of one case and device from several files make one series (a later file's point replaces one at the same
resolution). Each case's error is the
measure its row names (below, against the references of VALIDATION.md); the order is
p = log(e_1/e_2)/log(N_2/N_1) between successive resolutions N (particles per length: ``n``, or
1/dx), and the cost slope s = log(e_1/e_2)/log(w_1/w_2) (error against wall time: s = -p/(d+1)
for an explicit 2-D scheme whose steps grow with N). Plots one panel per case, one line per file
(device). Without matplotlib it prints the table only.
"""

from __future__ import annotations

import argparse
import json
import math

#: case -> (error key in its rows, label); the first key a file's rows hold is used
MEASURES = {
    "poiseuille": ("l2_steady", "Poiseuille, steady u L2 / u_max"),
    "hydrostatic": ("l2_pressure", "hydrostatic tank, p L2 (t = 2 s)"),
    "geostatic": ("err_sigma_v", "geostatic column, sigma_v L2"),
    "submerged-soil": ("pore_pressure", "submerged soil, pore pressure L2"),
    "darcy-reservoirs": ("flux_error", "Darcy column, |q/(k dh/L) - 1|"),
    "dam-break": ("front_mean_rel_err", "dam break, surge front mean |rel. err|"),
    "critical-head": ("critical_head_error", "critical head by ramp, |H(0.5 mm)/H_Terzaghi - 1|"),
}


def resolution(row: dict) -> float:
    """Particles per unit length: ``n`` where the row has it, else 1/dx."""
    if "n" in row:
        return float(row["n"])
    return 1.0 / float(row["dx"])


def base_case(case) -> str:
    """The MEASURES key of a series: its case name without what follows a space, the " k=..." that keeps one
    permeability's resolution series apart from another's (darcy_reservoirs.py runs each k at each dx) or the
    scene of a critical head."""
    return str(case).split(" ")[0]


def cost_of(row: dict, cost: str) -> float:
    """A row's cost: its wall time [s] (``cost`` = "wall"), or its particle-steps ("particle-steps": the
    particles times the steps, a cost that does not depend on the card or on runs sharing it); nan where the
    row does not say."""
    if cost == "wall":
        return float(row.get("wall_s", math.nan))
    if "particle_steps" in row:
        return float(row["particle_steps"])
    return float(row["particles"]) * float(row["steps"]) if "particles" in row and "steps" in row else math.nan


def series(path: str, cost: str = "wall") -> tuple[str, dict[str, list[tuple[float, float, float]]]]:
    """(device, {case: [(resolution, cost, error), ...]}) of one JSON file (cost: see cost_of); rows without the
    case's error (a failed run) or its cost are skipped."""
    with open(path) as fh:
        data = json.load(fh)
    if isinstance(data, dict) and data.get("mode") == "ramp" and "heave" in data:  # piping_sweep.py: one ramp
        data = {"device": data.get("gpu") or data.get("device", path), "precision": data.get("precision", "float32"),
                "rows": [critical_head_row(data)]}
    if isinstance(data, list):  # darcy_reservoirs.py: a list of rows, each naming its case, device and k
        data = {"device": next((r["device"] for r in data if "device" in r), path),
                "rows": [dict(r, case=f"{r['case']} k={r['k']:g}") if "k" in r else r for r in data]}
    by_case = dict(data.get("results", {}))
    for r in data.get("rows", []):
        by_case.setdefault(r.get("case"), []).append(r)
    out = {}
    for case, rows in by_case.items():
        if base_case(case) not in MEASURES:
            continue
        key = MEASURES[base_case(case)][0]
        pts = [(resolution(r), cost_of(r, cost), float(r[key])) for r in rows
               if key in r and math.isfinite(cost_of(r, cost)) and math.isfinite(float(r[key])) and float(r[key]) > 0.0]
        if pts:
            out[case] = sorted(pts)
    return label(data, path), out


def critical_head_row(run: dict) -> dict:
    """A piping_sweep.py ramp as a speed-against-error row: |H_c/H_ref - 1| with H_c the head at the scene's
    onset heave (piping.onset_heave: D/150, 0.5 mm in the built-in scenes) read by heave_onset_reading (nan if
    the ramp stopped before it), the run's wall time and particle-steps."""
    from warpsph import builtin_scene  # noqa: PLC0415
    from warpsph.piping import PileGeometry, heave_onset_reading, onset_heave  # noqa: PLC0415

    thr = onset_heave(PileGeometry.from_scene(builtin_scene(run["scene"])))
    _, h, _ = heave_onset_reading(run["t"], run["H"], run["heave"], thr)
    return dict(case=f"critical-head {run['scene']}", dx=run["dx"], wall_s=run["wall"][-1],
                particle_steps=run["particles"] * run["steps"][-1], critical_head_error=abs(h / run["reference"] - 1.0))


def label(data: dict, path: str) -> str:
    """A series' name: its device, and its precision where that is not float32 (warpsph.PRECISION, written by
    validation.py and soil_validation.py; benchmarks/float64_build.py makes a float64 copy)."""
    device = data.get("device", path)
    precision = data.get("precision", "float32")
    return device if precision == "float32" else f"{device}, {precision}"


def merge(into: dict, cases: dict) -> None:
    """Add a file's series to a device's: the points of one case join, sorted by resolution; at a resolution
    both have, the later file's point is kept."""
    for case, pts in cases.items():
        by_res = {p[0]: p for p in into.get(case, [])}
        by_res.update({p[0]: p for p in pts})
        into[case] = sorted(by_res.values())


def orders(pts: list[tuple[float, float, float]]) -> list[tuple[float, float]]:
    """(order p, cost slope s) between successive points (the first has none)."""
    res = []
    for (n1, w1, e1), (n2, w2, e2) in zip(pts, pts[1:]):
        p = math.log(e1 / e2) / math.log(n2 / n1)
        s = math.log(e1 / e2) / math.log(w1 / w2) if w1 != w2 else math.nan
        res.append((p, s))
    return res


def table(files: dict[str, dict], cost: str = "wall") -> str:
    name = "wall s" if cost == "wall" else "particle-steps"
    lines = [f"| case | device | resolution | {name} | error | order | error ~ cost^s |", "|---|---|---|---|---|---|---|"]
    for device, cases in files.items():
        for case, pts in cases.items():
            o = [(math.nan, math.nan)] + orders(pts)
            for (n, w, e), (p, s) in zip(pts, o):
                ps = "" if math.isnan(p) else f"{p:.2f}"
                ss = "" if math.isnan(s) else f"{s:.2f}"
                lines.append(f"| {case} | {device} | {n:g} | {w:.3g} | {e:.3g} | {ps} | {ss} |")
    return "\n".join(lines)


def plot(files: dict[str, dict], path: str, cost: str = "wall") -> bool:
    """One log-log panel per case; False (nothing written) without matplotlib."""
    try:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415
    except ImportError:
        return False
    cases = sorted({c for cases in files.values() for c in cases})
    if not cases:
        return False
    fig, axes = plt.subplots(1, len(cases), figsize=(4.2 * len(cases), 3.6), squeeze=False)
    for ax, case in zip(axes[0], cases):
        for device, cs in files.items():
            if case not in cs:
                continue
            pts = cs[case]
            ax.loglog([w for _, w, _ in pts], [e for _, _, e in pts], "o-", label=device)
            for (n, w, e) in pts:
                ax.annotate(f"{n:g}", (w, e), textcoords="offset points", xytext=(3, 3), fontsize=7)
        more = case[len(base_case(case)):].strip()  # k=..., or the scene
        ax.set_title(MEASURES[base_case(case)][1] + (f"\n{more}" if more else ""), fontsize=9)
        ax.set_xlabel("wall time [s]" if cost == "wall" else "particle-steps")
        ax.set_ylabel("error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json", nargs="+")
    ap.add_argument("--png", default=None, help="write the plot here")
    ap.add_argument("--md", default=None, help="write the table here")
    ap.add_argument("--cost", choices=("wall", "particle-steps"), default="wall",
                    help="the cost axis: wall time, or particles x steps (for runs that shared a card or ran on "
                         "different ones: the files' points then make one series per precision, whatever the card; "
                         "a later file's point replaces one at the same resolution)")
    args = ap.parse_args(argv)
    files = {}
    for path in args.json:
        device, cases = series(path, args.cost)
        if args.cost == "particle-steps":  # a card's cost no more: one series per precision, whatever the card
            device = "any card" + device[device.index(", float"):] if ", float" in device else "any card"
        merge(files.setdefault(device, {}), cases)
    text = table(files, args.cost)
    if args.md:
        with open(args.md, "w") as fh:
            fh.write(text + "\n")
    if args.png and not plot(files, args.png, args.cost):
        print("(no plot: matplotlib is not installed, or no case has an error series)")
    print(text)


if __name__ == "__main__":
    main()
