"""Figures of sheet-pile piping like the paper's (matplotlib, PNG; imported lazily).

- :func:`piping_figure`: per case (e.g. loose and dense), the soil particles coloured
  by displacement and the pore-water velocity vectors.
- :func:`head_contours`: the SPH head field against the independent Laplace solution.
"""

from __future__ import annotations

import numpy as np


def available() -> bool:
    """Whether matplotlib can be imported (figures are skipped with a note otherwise)."""
    import importlib.util  # noqa: PLC0415

    return importlib.util.find_spec("matplotlib") is not None


def _mpl():
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def piping_figure(cases: dict, geom, path: str, dx: float):
    """cases: label -> Frame. Left: |displacement| of the soil [mm]; right: water velocity in and
    just above the soil (vectors, one in four particles), the pile drawn as a line."""
    plt = _mpl()
    fig, axes = plt.subplots(len(cases), 2, figsize=(12, 3.3 * len(cases)), squeeze=False)
    vmax = max(float(np.percentile(np.linalg.norm(f.layers["soil"]["displacement"], axis=1), 99.5))
               for f in cases.values()) * 1e3 or 1.0
    for row, (label, fr) in zip(axes, cases.items()):
        s, w = fr.layers["soil"], fr.layers["water"]
        d = np.linalg.norm(s["displacement"], axis=1) * 1e3
        sc = row[0].scatter(s["position"][:, 0], s["position"][:, 1], c=d, s=2.5, cmap="jet", vmin=0, vmax=vmax)
        fig.colorbar(sc, ax=row[0], label="|displacement| [mm]")
        row[0].set_title(f"{label}: soil displacement, t = {fr.time:.3g} s")
        x, v = w["position"], w["velocity"]
        sel = np.flatnonzero(x[:, 1] < geom.T + 4 * dx)[::4]
        row[1].quiver(x[sel, 0], x[sel, 1], v[sel, 0], v[sel, 1], angles="xy", width=0.002)
        row[1].set_title(f"{label}: pore-water velocity")
        for ax in row:
            ax.plot([geom.x_p, geom.x_p], [geom.T - geom.D, geom.T + 0.05], "k-", lw=2)
            ax.set_xlim(0, geom.W)
            ax.set_ylim(0, geom.T + 0.05)
            ax.set_aspect("equal")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def head_contours(frame, geom, field, h_up: float, h_down: float, path: str, g: float = 9.81):
    """Contours of phi = (h - h_d)/(h_u - h_d) in the soil: SPH (pore water, interpolated
    linearly onto the reference grid) solid, the Laplace reference dashed."""
    from scipy.interpolate import griddata  # noqa: PLC0415

    plt = _mpl()
    w = frame.layers["water"]
    x, y = w["position"][:, 0], w["position"][:, 1]
    phi = (w["pressure"] / (1000.0 * g) + y - h_down) / (h_up - h_down)
    pores = y < geom.T
    X, Y = np.meshgrid(field.x, field.y)
    sph = griddata((x[pores], y[pores]), phi[pores], (X, Y), method="linear")
    fig, ax = plt.subplots(figsize=(9, 4))
    levels = np.linspace(0.1, 0.9, 9)
    c1 = ax.contour(X, Y, sph, levels=levels, colors="C0")
    ax.contour(X, Y, field.h / field.H, levels=levels, colors="k", linestyles="--")
    ax.clabel(c1, fmt="%.1f", fontsize=7)
    ax.plot([geom.x_p, geom.x_p], [geom.T - geom.D, geom.T], "k-", lw=3)
    ax.set_aspect("equal")
    ax.set_title("head (h - h_d)/H: SPH (solid) against Laplace (dashed)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
