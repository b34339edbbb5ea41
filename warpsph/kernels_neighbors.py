"""Neighbour queries within a layer and across layers (destination points, source grid).

The same loop as the physics passes (periodic images, plate blocking, distance
test) in reusable form: a fixed-capacity neighbour list (for tests against an
O(N^2) brute force) and an SPH interpolation of a source layer's field at
destination points (cross-layer sums, probes).
"""

from __future__ import annotations

import warp as wp

from .kernels_space import Plates, Space, image_shift, image_valid, kernel_w, plate_blocks

wp.set_module_options({"enable_backward": False})


@wp.kernel
def neighbor_list(
    space: Space,
    plates: Plates,
    grid: wp.uint64,
    src_x: wp.array(dtype=wp.vec3),
    dst_x: wp.array(dtype=wp.vec3),
    radius: float,
    capacity: int,
    count: wp.array(dtype=wp.int32),
    neighbors: wp.array2d(dtype=wp.int32),
):
    """All source particles b with |x_a + shift - x_b| < radius (over periodic images),
    not separated by a plate, for each destination point a. Lists longer than
    ``capacity`` are truncated but ``count`` is the full count."""
    a = wp.tid()
    xa = dst_x[a]
    n = int(0)
    for img in range(space.image_count):
        shift = image_shift(space, xa, img)
        if not image_valid(shift):
            continue
        q = xa + shift
        for b in wp.hash_grid_query(grid, q, radius):
            if wp.length(q - src_x[b]) < radius:
                if plates.count > 0:
                    if plate_blocks(plates, q, src_x[b]):
                        continue
                if n < capacity:
                    neighbors[a, n] = b
                n += 1
    count[a] = n


@wp.kernel
def interpolate(
    space: Space,
    plates: Plates,
    grid: wp.uint64,
    src_x: wp.array(dtype=wp.vec3),
    src_volume: wp.array(dtype=float),
    src_value: wp.array(dtype=float),
    h: float,
    dst_x: wp.array(dtype=wp.vec3),
    value: wp.array(dtype=float),
    shepard: wp.array(dtype=float),
):
    """SPH interpolation of a source layer's field at destination points:

        value_a = sum_b V_b f_b W(x_a - x_b, h),   shepard_a = sum_b V_b W_ab

    (value/shepard is the Shepard-normalised estimate). The cross-layer sum that
    the coupling uses, e.g. soil porosity at water particles.
    """
    a = wp.tid()
    xa = dst_x[a]
    s = float(0.0)
    w = float(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xa, img)
        if not image_valid(shift):
            continue
        q = xa + shift
        for b in wp.hash_grid_query(grid, q, 2.0 * h):
            r = wp.length(q - src_x[b])
            if r < 2.0 * h:
                if plates.count > 0:
                    if plate_blocks(plates, q, src_x[b]):
                        continue
                k = src_volume[b] * kernel_w(space, r, h)
                s += k * src_value[b]
                w += k
    value[a] = s
    shepard[a] = w
