"""Head-controlled reservoirs: the downstream level is held (or lowered on a ramp)
by moving the water that rises above it back to the upstream surface.

Seepage carries water from the upstream reservoir under the sheet pile into the
downstream one; every ``every`` steps the water standing above the downstream
level is put on the upstream surface, so both levels stay put and the head
difference H = upstream level - downstream level holds. Lowering the downstream
level on a ramp raises the upstream one by the same volume, so H grows
(by 2 x the drop for reservoirs of equal width). The particle count is fixed
and the moved mass is counted (``moved_mass``): the ledger is exact.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from . import kernels_reservoir as kr


class Reservoirs:
    """Device-side level control of one water layer. In 3-D the reservoirs span the
    domain's z-range and the upstream surface is read on an (x, z) grid of columns.

    Args:
        model: the model; config: a ``ReservoirConfig``; water: the water layer's name.
    """

    def __init__(self, model, config, water: str = "water"):
        self.model = model
        self.config = config
        self.water = water
        r = kr.ReservoirParams()
        r.up_lo, r.up_hi = config.upstream
        r.down_lo, r.down_hi = config.downstream
        r.level = config.level
        r.level_end = config.level if config.level_end is None else config.level_end
        r.ramp_time = config.ramp_time
        r.dx = model.dx
        r.nx = max(1, int(math.floor((r.up_hi - r.up_lo) / model.dx + 1e-6)))
        r.nz, r.z_lo = 1, 0.0
        if model.dim == 3:
            r.z_lo = float(model.domain_lo[2])
            r.nz = max(1, int(math.floor((model.domain_hi[2] - model.domain_lo[2]) / model.dx + 1e-6)))
        r.columns = r.nx * r.nz
        r.rho0 = model.layers[water].material.density
        self.params = r
        dev = model.device
        self._top = wp.zeros(r.columns, dtype=float, device=dev)  # surface height per upstream column
        self._count = wp.zeros(1, dtype=wp.int32, device=dev)
        self._cursor = wp.zeros(1, dtype=wp.int32, device=dev)  # first column among equal heights
        self._order = wp.zeros(r.columns, dtype=wp.int32, device=dev)  # columns by surface height
        self.moved = wp.zeros(1, dtype=wp.float64, device=dev)

    def level(self, t: float) -> float:
        """The downstream level at time t [m]."""
        r = self.params
        s = 1.0 if r.ramp_time <= 0 else min(t / r.ramp_time, 1.0)
        return r.level + (r.level_end - r.level) * s

    def transfer(self, state):
        """Move the water above the downstream level to the upstream surface (device only)."""
        ls = state.layers[self.water]
        n = self.model.layers[self.water].count
        dev = self.model.device
        self._top.fill_(-1.0e30)
        self._count.zero_()
        wp.launch(kr.reservoir_top, dim=n, device=dev, block_dim=self.model.block_dim,
                  inputs=[self.params, ls.particle_position, ls.particle_porosity], outputs=[self._top])
        wp.launch(kr.reservoir_order, dim=self.params.columns, device=dev, block_dim=self.model.block_dim,
                  inputs=[self.params, self._top, self._cursor], outputs=[self._order])
        wp.launch(kr.reservoir_transfer, dim=n, device=dev, block_dim=self.model.block_dim,
                  inputs=[self.params, state.time, self._top, ls.particle_porosity, ls.particle_mass, self._order],
                  outputs=[self._count, ls.particle_position, ls.particle_velocity, ls.particle_density,
                           ls.particle_pressure, ls.particle_acceleration, ls.particle_position_residual,
                           ls.particle_density_residual, self.moved])
        wp.launch(kr.reservoir_advance_cursor, dim=1, device=dev, block_dim=self.model.block_dim,
                  inputs=[self.params, self._count], outputs=[self._cursor])

    def moved_mass(self) -> float:
        """Mass moved from the downstream to the upstream reservoir so far [kg; per m of depth in 2-D]."""
        return float(self.moved.numpy()[0])


def free_water_heads(frame, config, dx: float, rho_w: float = 1000.0, g: float = 9.81,
                     y_min: float | None = None, at: float | None = None) -> tuple[float, float]:
    """(upstream, downstream) hydraulic heads h = p/(rho_w g) + y [m]: medians over the free
    water (porosity >= 0.99) of each reservoir's x-range, more than 2 dx below its surface
    where the reservoir is deep enough; with ``y_min`` the downstream one only above it
    (e.g. over the soil, when free water also lies under a screen).

    ``at`` [m]: instead of the median, a least-squares line h(y) through the same water,
    evaluated at y = at (e.g. the soil surface: the head the ground sees, the boundary value of
    the Laplace problem); where that water spans no more than 1.5 dx in y, the median. Still
    free water holds h constant only where the discrete pressure gradient is exact. The
    symmetric sum's lattice moment is not 1 (docs/THEORY.md section 7: 1.0105 in 2-D, 0.9935 in
    3-D at h = 1.3 dx on a perfect lattice), which gives the sign of the drift of h with depth,
    not its size. Measured (benchmarks/RESULTS.md session 20, sheet-pile slabs at dx 1 cm, t =
    0.3 s): dh/dy = -0.018 upstream and -0.009 downstream in 3-D, +0.002 and +0.007 in 2-D.
    The pore water's renormalised gradient carries the surface value into the soil unchanged.
    """
    w = frame.layers["water"]
    x, y = w["position"][:, 0], w["position"][:, 1]
    free = w["porosity"] >= 0.99 if "porosity" in w else np.ones(len(x), bool)
    head = w["pressure"] / (rho_w * g) + y
    out = []
    for k, (lo, hi) in enumerate((config.upstream, config.downstream)):
        sel = free & (x >= lo) & (x < hi)
        if k == 1 and y_min is not None:
            sel &= y > y_min
        if sel.any() and (sel & (y < y[sel].max() - 2.0 * dx)).any():
            sel &= y < y[sel].max() - 2.0 * dx  # below the surface band, where it is deep enough
        if not sel.any():
            out.append(float("nan"))
        elif at is not None and np.ptp(y[sel]) > 1.5 * dx:
            slope, icpt = np.polyfit(y[sel], head[sel], 1)
            out.append(float(icpt + slope * at))
        else:
            out.append(float(np.median(head[sel])))
    return out[0], out[1]
