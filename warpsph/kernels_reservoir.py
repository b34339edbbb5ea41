"""Warp kernels of the head-controlled reservoirs (warpsph.reservoir).

Water that rises above the prescribed level over the downstream reservoir is
taken off its surface and put back on the upstream reservoir's surface: a
closed loop with a fixed particle count, so the mass ledger is exact (the
moved mass is counted on the device). The upstream surface is read per lattice
column: columns along x in 2-D; in 3-D an (x, z) grid of columns, column
c = cx + nx cz, over the domain's z-range (nz = 1 in 2-D).
"""

from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})

FREE_WATER = wp.constant(0.99)
"""Porosity above which a water particle counts as free water (not pore water)."""


@wp.struct
class ReservoirParams:
    """Where water is taken from and put to, and the level schedule."""

    up_lo: float  # upstream reservoir x-range [m]
    up_hi: float
    down_lo: float  # downstream reservoir x-range [m]
    down_hi: float
    level: float  # downstream level at t = 0 [m]
    level_end: float  # downstream level at t >= ramp_time [m]
    ramp_time: float  # [s]; 0 = constant level
    dx: float
    nx: int  # lattice columns along x across the upstream reservoir
    nz: int  # lattice columns along z (3-D; 1 in 2-D)
    z_lo: float  # the domain's lower z [m] (3-D)
    columns: int  # nx * nz
    rho0: float  # free-water density [kg/m^3]


@wp.func
def downstream_level(res: ReservoirParams, t: float) -> float:
    """level + (level_end - level) min(t/ramp_time, 1)."""
    s = float(1.0)
    if res.ramp_time > 0.0:
        s = wp.min(t / res.ramp_time, 1.0)
    return res.level + (res.level_end - res.level) * s


@wp.func
def up_column(res: ReservoirParams, p: wp.vec3) -> int:
    """Lattice column of the upstream reservoir that point p falls in: cx + nx cz."""
    cx = wp.clamp(int(wp.floor((p[0] - res.up_lo) / res.dx)), 0, res.nx - 1)
    cz = int(0)
    if res.nz > 1:
        cz = wp.clamp(int(wp.floor((p[2] - res.z_lo) / res.dx)), 0, res.nz - 1)
    return cx + res.nx * cz


@wp.kernel
def reservoir_top(res: ReservoirParams, x: wp.array(dtype=wp.vec3), n: wp.array(dtype=float),
                  top: wp.array(dtype=float)):
    """top[c] = highest free-water particle (n >= FREE_WATER) in column c of the upstream reservoir."""
    i = wp.tid()
    p = x[i]
    if p[0] >= res.up_lo and p[0] < res.up_hi and n[i] >= FREE_WATER:
        wp.atomic_max(top, up_column(res, p), p[1])


@wp.kernel
def reservoir_order(res: ReservoirParams, top: wp.array(dtype=float), cursor: wp.array(dtype=wp.int32),
                    order: wp.array(dtype=wp.int32)):
    """order[r] = the upstream column of rank r by surface height, lowest first (empty columns
    first; ties from the cursor on, round-robin): moved water fills the troughs, which damps
    the reservoir's sloshing instead of pumping it (suspected: the earlier fixed left-to-right
    sweep forced the basin's sloshing; three ramps splashed water out of the tank above
    H = 0.24 m with it, one rerun with this order did not: benchmarks/RESULTS.md)."""
    c = wp.tid()
    tc = top[c]
    pc = (c - cursor[0] + res.columns) % res.columns
    rank = int(0)
    for k in range(res.columns):
        tk = top[k]
        pk = (k - cursor[0] + res.columns) % res.columns
        if tk < tc or (tk == tc and pk < pc):
            rank += 1
    order[rank] = c


@wp.kernel
def reservoir_transfer(
    res: ReservoirParams,
    time: wp.array(dtype=wp.float64),
    top: wp.array(dtype=float),
    n: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    order: wp.array(dtype=wp.int32),
    counter: wp.array(dtype=wp.int32),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    p: wp.array(dtype=float),
    acc: wp.array(dtype=wp.vec3),
    x_res: wp.array(dtype=wp.vec3),
    rho_res: wp.array(dtype=float),
    moved: wp.array(dtype=wp.float64),
):
    """Free water above the downstream level goes to the lowest upstream columns (``order``,
    from reservoir_order; a second row over them when more particles move than there are
    columns), one dx above the surface there (at the column's x, and z in 3-D), at rest, at the free-surface density rho0 and
    p = 0, with the drift's and the density update's remainders (sub-ulp parts of the old position and
    density, kernels_water) cleared. moved[0] += its mass."""
    i = wp.tid()
    xi = x[i]
    lvl = downstream_level(res, float(time[0]))
    if xi[0] < res.down_lo or xi[0] >= res.down_hi or xi[1] <= lvl or n[i] < FREE_WATER:
        return
    slot = wp.atomic_add(counter, 0, 1)
    col = order[slot % res.columns]  # the lowest columns first
    row = slot // res.columns
    cx = col % res.nx
    cz = col // res.nx
    xi[0] = res.up_lo + (float(cx) + 0.5) * res.dx
    if res.nz > 1:
        xi[2] = res.z_lo + (float(cz) + 0.5) * res.dx
    # the highest of this column and its neighbours (2 in 2-D, 8 in 3-D): no overlap with a diagonal neighbour
    y0 = top[col]
    for dz in range(-1, 2):
        for dcx in range(-1, 2):
            jx = cx + dcx
            jz = cz + dz
            if jx >= 0 and jx < res.nx and jz >= 0 and jz < res.nz:
                y0 = wp.max(y0, top[jx + res.nx * jz])
    if y0 < -1.0e29:  # an empty column (no free water over it): start at the downstream level
        y0 = lvl
    xi[1] = y0 + float(row + 1) * res.dx  # on this column's own surface: no drop from a wave crest
    x[i] = xi
    v[i] = wp.vec3(0.0)
    acc[i] = wp.vec3(0.0)
    rho[i] = res.rho0
    p[i] = 0.0
    x_res[i] = wp.vec3(0.0)
    rho_res[i] = 0.0
    wp.atomic_add(moved, 0, wp.float64(mass[i]))


@wp.kernel
def reservoir_advance_cursor(res: ReservoirParams, counter: wp.array(dtype=wp.int32),
                             cursor: wp.array(dtype=wp.int32)):
    """cursor = (cursor + particles moved by this transfer) mod columns (one thread): where
    the next transfer starts among columns of equal height."""
    cursor[0] = (cursor[0] + counter[0]) % res.columns
