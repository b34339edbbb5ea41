"""Warp structs and functions shared by every neighbour loop.

- :class:`Space`: dimension, smoothing-function constants, the search radius
  and periodic images. A neighbour loop visits ``space.image_count`` images of
  the query point (1 without periodic axes); image k shifts the point by -L, 0
  or +L along each periodic axis and is skipped unless the point lies within
  one search radius of the matching boundary.
- :class:`Plates`: thin internal walls (sheet piles). A pair of particles whose
  connecting segment crosses a plate does not interact, and a plate's ghost
  particles are seen only by the fluid on their own side.
"""

from __future__ import annotations

import warp as wp

from .smoothing import cubic_f, cubic_w, wendland_f, wendland_w

wp.set_module_options({"enable_backward": False})


@wp.struct
class Space:
    """Geometry of the particle space, read by every neighbour loop."""

    dim: int  # 2 or 3
    kind: int  # smoothing function: index into smoothing.KERNELS (0 cubic B-spline, 1 Wendland C2)
    norm: float  # its normalisation C_d (smoothing.kernel_norm)
    radius: float  # neighbour search radius = support 2h (of the largest h) [m]
    lo: wp.vec3  # domain lower corner [m]
    length: wp.vec3  # domain extent along each axis [m]
    periodic: wp.vec3i  # 1 where the axis is periodic
    image_count: int  # 3^(number of periodic axes)


@wp.struct
class Plates:
    """Thin internal walls: parallelograms p0 + a u + b v, a, b in [0, 1]."""

    p0: wp.array(dtype=wp.vec3)
    u: wp.array(dtype=wp.vec3)
    v: wp.array(dtype=wp.vec3)
    normal: wp.array(dtype=wp.vec3)
    half: wp.array(dtype=float)  # half the thickness [m]
    count: int
    planar: int  # 1 in 2-D: the b-range is not checked


@wp.func
def kernel_w(space: Space, r: float, h: float) -> float:
    """W(r, h) of the run's smoothing function (smoothing.py: cubic B-spline or Wendland C2)."""
    if space.kind == 1:
        return wendland_w(r, h, space.norm, space.dim)
    return cubic_w(r, h, space.norm, space.dim)


@wp.func
def kernel_f(space: Space, r: float, h: float) -> float:
    """F(r, h) = (1/r) dW/dr of the run's smoothing function, so grad_a W_ab = x_ab F."""
    if space.kind == 1:
        return wendland_f(r, h, space.norm, space.dim)
    return cubic_f(r, h, space.norm, space.dim)


@wp.func
def image_shift(space: Space, p: wp.vec3, k: int) -> wp.vec3:
    """Shift of periodic image k of point p, or a huge vector if the image is not needed.

    k is read in base 3 over the periodic axes: digit 0 -> no shift, 1 -> +L
    (p near the low end), 2 -> -L (p near the high end).
    """
    shift = wp.vec3(0.0)
    needed = True
    code = k
    for axis in range(3):
        if space.periodic[axis] != 0:
            digit = code % 3
            code = code // 3
            if digit == 1:
                if p[axis] - space.lo[axis] > space.radius:
                    needed = False
                shift[axis] = space.length[axis]
            elif digit == 2:
                if space.lo[axis] + space.length[axis] - p[axis] > space.radius:
                    needed = False
                shift[axis] = -space.length[axis]
    if not needed:
        shift = wp.vec3(1.0e30)
    return shift


@wp.func
def image_valid(shift: wp.vec3) -> bool:
    """False for the marker that image_shift returns for an unneeded image."""
    return shift[0] < 1.0e29


@wp.func
def wrap_periodic(space: Space, p: wp.vec3) -> wp.vec3:
    """Bring p back into [lo, lo + L) along periodic axes."""
    q = p
    for axis in range(3):
        if space.periodic[axis] != 0:
            L = space.length[axis]
            rel = q[axis] - space.lo[axis]
            q[axis] = space.lo[axis] + rel - L * wp.floor(rel / L)
    return q


@wp.func
def plate_blocks(plates: Plates, xa: wp.vec3, xb: wp.vec3) -> bool:
    """True if the segment xa -> xb crosses one of the plates' mid-surfaces."""
    for k in range(plates.count):
        n = plates.normal[k]
        p0 = plates.p0[k]
        sa = wp.dot(xa - p0, n)
        sb = wp.dot(xb - p0, n)
        if sa * sb < 0.0:
            t = sa / (sa - sb)
            c = xa + t * (xb - xa) - p0
            u = plates.u[k]
            a = wp.dot(c, u) / wp.dot(u, u)
            if a >= 0.0 and a <= 1.0:
                if plates.planar != 0:
                    return True
                v = plates.v[k]
                b = wp.dot(c, v) / wp.dot(v, v)
                if b >= 0.0 and b <= 1.0:
                    return True
    return False


@wp.func
def plate_side_sees(plates: Plates, side_tag: int, x: wp.vec3) -> bool:
    """Whether a fluid point x sees a wall particle with this side tag.

    Tag -1: an ordinary wall, always seen. Tag 2k + s: a ghost of plate k serving
    side s (0 = the side the normal points to, and the mid-surface itself), seen
    only from that side.
    """
    if side_tag < 0:
        return True
    k = side_tag // 2
    s = wp.dot(x - plates.p0[k], plates.normal[k])
    if side_tag % 2 == 0:
        return s >= 0.0  # a point on the mid-surface (below a plate's tip) belongs to side 0
    return s < 0.0


@wp.func
def pair_in_reach(plates: Plates, xa: wp.vec3, xb: wp.vec3, r2: float, hab: float) -> bool:
    """A distinct neighbour (r > 0) inside the support 2 h_ab and not behind a plate."""
    if r2 >= 4.0 * hab * hab or r2 == 0.0:
        return False
    if plates.count > 0:
        return not plate_blocks(plates, xa, xb)
    return True


@wp.func
def plate_ghost_seen(plates: Plates, side_tag: int, x: wp.vec3, xw: wp.vec3) -> bool:
    """Whether a point x sees the wall particle at xw with this side tag: its side
    (plate_side_sees) and, for a plate ghost past the plate's far face (outside the
    plate's thickness, in the other side's region), only through the plate. A thin
    plate's ghosts reach past its far face; a point below the tip would otherwise see
    them and the real particles there both (double support: the particle under the
    tip was pushed down ~1.7 mm in 0.3 s with no seepage). (A ghost's own Shepard
    sums over the soil or water still use plate_side_sees alone.)"""
    if side_tag < 0:
        return True
    if not plate_side_sees(plates, side_tag, x):
        return False
    k = side_tag // 2
    sw = wp.dot(xw - plates.p0[k], plates.normal[k])
    far = float(0.0)  # how far the ghost lies past the plate's far face (for x's side)
    if side_tag % 2 == 0:
        far = -sw - plates.half[k]
    else:
        far = sw - plates.half[k]
    if far > 1.0e-6 * plates.half[k]:
        if plates.planar == 0:  # 3-D: a ghost carried into the wall past the plate's edge (b outside [0, 1],
            v = plates.v[k]     # behind a box face, where no fluid lives) fills its side's corner: seen
            b = wp.dot(xw - plates.p0[k], v) / wp.dot(v, v)
            if b < 0.0 or b > 1.0:
                return True
        return plate_blocks(plates, x, xw)
    return True


@wp.func
def wall_in_reach(plates: Plates, side_tag: int, x: wp.vec3, xw: wp.vec3, r2: float, hab: float) -> bool:
    """A wall particle (at xw) inside the support 2 h_ab that the point x sees (plate_ghost_seen)."""
    if r2 >= 4.0 * hab * hab:
        return False
    return plate_ghost_seen(plates, side_tag, x, xw)


@wp.struct
class Walls:
    """Ghost particles as seen by one layer: geometry plus that layer's ghost values."""

    grid: wp.uint64
    count: int
    volume: float  # V_w = dx^d
    position: wp.array(dtype=wp.vec3)
    normal: wp.array(dtype=wp.vec3)
    side: wp.array(dtype=wp.int32)
    slip: wp.array(dtype=wp.int32)
    velocity: wp.array(dtype=wp.vec3)  # prescribed wall velocity
    pressure: wp.array(dtype=float)  # this layer's ghost pressure
    ghost_velocity: wp.array(dtype=wp.vec3)  # mirrored velocity for viscous terms
    density: wp.array(dtype=float)  # this layer's ghost density
    stress: wp.array(dtype=wp.mat33)  # this layer's ghost stress (soil; empty for fluids)
    porosity: wp.array(dtype=float)  # porosity n_w at each wall particle as water sees it (empty for soil)
    near: wp.array(dtype=wp.uint8)  # 1 for coarse cells within one search radius of a wall particle
    near_origin: wp.vec3  # lower corner of the coarse cell grid [m]
    near_dims: wp.vec3i  # coarse cells per axis
    near_cell: float  # coarse cell width = search radius [m]


@wp.func
def walls_near(walls: Walls, q: wp.vec3) -> bool:
    """Whether any wall particle may lie within one search radius of q.

    A static mask over coarse cells (built with the walls) lets particles far
    from every wall skip the wall-grid query; outside the mask's box: True.
    """
    if walls.count == 0:
        return False
    c = (q - walls.near_origin) / walls.near_cell
    ix = int(wp.floor(c[0]))
    iy = int(wp.floor(c[1]))
    iz = int(wp.floor(c[2]))
    d = walls.near_dims
    if ix < 0 or iy < 0 or iz < 0 or ix >= d[0] or iy >= d[1] or iz >= d[2]:
        return True
    return walls.near[(iz * d[1] + iy) * d[0] + ix] != wp.uint8(0)
