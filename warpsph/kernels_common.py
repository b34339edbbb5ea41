"""Layer-independent kernels: cell-order permutation, the adaptive time step."""

from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def grid_permutation(grid: wp.uint64, perm: wp.array(dtype=wp.int32)):
    """perm[k] = index of the k-th particle in cell order."""
    k = wp.tid()
    perm[k] = wp.hash_grid_point_id(grid, k)


@wp.kernel
def gather_vec3(perm: wp.array(dtype=wp.int32), src: wp.array(dtype=wp.vec3), dst: wp.array(dtype=wp.vec3)):
    """dst[k] = src[perm[k]]."""
    k = wp.tid()
    dst[k] = src[perm[k]]


@wp.kernel
def gather_float(perm: wp.array(dtype=wp.int32), src: wp.array(dtype=float), dst: wp.array(dtype=float)):
    """dst[k] = src[perm[k]]."""
    k = wp.tid()
    dst[k] = src[perm[k]]


@wp.kernel
def gather_int(perm: wp.array(dtype=wp.int32), src: wp.array(dtype=wp.int32), dst: wp.array(dtype=wp.int32)):
    """dst[k] = src[perm[k]]."""
    k = wp.tid()
    dst[k] = src[perm[k]]


@wp.kernel
def gather_mat33(perm: wp.array(dtype=wp.int32), src: wp.array(dtype=wp.mat33), dst: wp.array(dtype=wp.mat33)):
    """dst[k] = src[perm[k]]."""
    k = wp.tid()
    dst[k] = src[perm[k]]


@wp.kernel
def advance_time(
    layer_count: int,
    limits: wp.array(dtype=float),
    stats: wp.array(dtype=float),
    fixed_dt: float,
    t_stop: wp.array(dtype=wp.float64),
    time: wp.array(dtype=wp.float64),
    dt: wp.array(dtype=wp.float32),
    time_out: wp.array(dtype=wp.float64),
    dt_out: wp.array(dtype=wp.float32),
):
    """t += dt of the step just taken; then the next dt as the smallest of, per layer,

        cfl h/(c0 + |v|max),  viscous_number h^2/nu,  force_number sqrt(h/|a|max)

    (limits[4k..4k+3] = cfl h, c0, viscous limit (0 = none), force_number^2 h;
    stats[3k], stats[3k+1] = max |v|, max |a| of the last kick), or ``fixed_dt``
    if > 0, clipped so that t does not pass t_stop (split in two equal steps if
    the remainder is under two steps). One thread.
    """
    t = time[0] + wp.float64(dt[0])
    step = float(1.0e30)
    for k in range(layer_count):
        vmax = stats[3 * k]
        amax = stats[3 * k + 1]
        step = wp.min(step, limits[4 * k] / (limits[4 * k + 1] + vmax))
        if limits[4 * k + 2] > 0.0:
            step = wp.min(step, limits[4 * k + 2])
        if amax > 0.0:
            step = wp.min(step, wp.sqrt(limits[4 * k + 3] / amax))
    if fixed_dt > 0.0:
        step = fixed_dt
    remain = float(t_stop[0] - t)
    if remain <= step:
        step = wp.max(remain, 0.0)
    elif remain < 2.0 * step:
        step = 0.5 * remain
    time_out[0] = t
    dt_out[0] = wp.float32(step)
