"""No-regression guard for the GPU throughput figures (issue 6).

Every run of ``benchmarks/throughput.py`` compares its rows with the last figures recorded for
the same case on the same card (device name as Warp reports it), launched the same way (captured
graph or direct launches; entries without the key were captured) at the same size (particle count
within ``rel`` of each other) and prints the ratio of the step times; ``--record`` appends the
new rows to the history, ``benchmarks/results/throughput_history.json``, with the commit and the
date. Figures of another card are never compared (H100 and H200 differ; GPU.md).

A ratio above ``slower`` (default 1.10: the scatter between two machines of one card kind was
~4 % in RESULTS.md's water re-measure) is flagged as a regression.
"""

from __future__ import annotations

import datetime
import json
import os
import subprocess

HISTORY = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "throughput_history.json")


def load(path: str = HISTORY) -> list:
    """The recorded entries, oldest first ([] if there is no history yet)."""
    if not os.path.exists(path):
        return []
    with open(path) as fh:
        return json.load(fh)


def last_recorded(history: list, case: str, device: str, particles: int, rel: float = 0.05, graph: bool = True,
                  block_dim: int = 256, dtype: str = "fp32"):
    """The latest entry of ``case`` on ``device``, captured (``graph``) or not, at ``block_dim`` threads
    per block (entries without the key: Warp's default 256) and in ``dtype`` (without the key: fp32),
    whose particle count is within ``rel`` of ``particles``; None if there is none."""
    for e in reversed(history):
        if (e["case"] == case and e["device"] == device and e.get("graph", True) == graph
                and e.get("block_dim", 256) == block_dim and e.get("dtype", "fp32") == dtype
                and abs(e["particles"] - particles) <= rel * particles):
            return e
    return None


def compare(rows: list, history: list, case: str, slower: float = 1.10) -> list[str]:
    """One line per row: its step time against the last recorded one and their ratio (now / then),
    'REGRESSION' where the ratio exceeds ``slower``."""
    lines = []
    for r in rows:
        graph = r.get("graph", True)
        base = last_recorded(history, case, r["device"], r["particles"], graph=graph,
                             block_dim=r.get("block_dim", 256), dtype=r.get("dtype", "fp32"))
        head = (f"{case} {r['particles']:,} particles on {r['device']} ({'captured' if graph else 'direct'}): "
                f"{r['step_ms']:.4g} ms/step")
        if base is None:
            lines.append(f"{head}; no figure recorded for this case, card, launch and size")
            continue
        ratio = r["step_ms"] / base["step_ms"]
        flag = "  REGRESSION" if ratio > slower else ""
        lines.append(f"{head} against {base['step_ms']:.4g} at {base['commit']} ({base['date']}): "
                     f"ratio {ratio:.3f}{flag}")
    return lines


def commit() -> str:
    """The working tree's short commit, '+dirty' if it has changes ('unknown' outside git)."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return rev + ("+dirty" if dirty else "")


def record(rows: list, case: str, path: str = HISTORY, rev: str | None = None) -> None:
    """Append the rows to the history (written whole to a temporary file, then renamed)."""
    hist = load(path)
    rev = commit() if rev is None else rev
    day = datetime.date.today().isoformat()
    for r in rows:
        hist.append({"case": case, "device": r["device"], "graph": bool(r.get("graph", True)),
                     "block_dim": int(r.get("block_dim", 256)), "dtype": r.get("dtype", "fp32"),
                     "particles": int(r["particles"]),
                     "step_ms": float(r["step_ms"]), "ns_per_particle_step": float(r["ns_per_particle_step"]),
                     "commit": rev, "date": day})
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(hist, fh, indent=1)
    os.replace(tmp, path)
