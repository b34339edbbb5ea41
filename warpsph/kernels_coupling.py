"""Warp kernels of the soil-water coupling (METHOD.md section 4; docs/THEORY.md section 10).

Per unit mixture volume, with u = soil skeleton, w = pore water, n porosity,
p the pore pressure and R = n^2 gamma_w/k (v_w - v_s):

    soil:  div sigma' - (1-n) grad p + (1-n) rho_g g + R = (1-n) rho_g a_s
    water:          - n grad p      + n rho_w g     - R = n rho_w a_w

Discrete form (a = water, s = soil particle, V = m/rho, v_s = (1 - n0) m_s/rho_s0
the solid volume of a soil particle, constant since grains are incompressible):

    n_a      = 1 - c_a (sum_s v_s W_as + sum_w V_w (1 - n_w) W_aw)    (water_porosity;
             c_a = porosity_scale(S_a): 1/S_a inside soil, 1 across its surface)
    water:   -n grad p = -grad(n p) + p grad n, both in water_momentum: p_a G^n_a with
             G^n_a = sum_b V_b (n_b - n_a) grad_a W_ab, the porosity gradient the
             water's symmetric sum of n p holds; its reaction on the soil is
    soil:    f_s = -v_s sum_a V_a c_a W_as G^p_a  (= -(1 - n) grad p V_s) (soil_coupling)
             G^p_a = sum_b V_b (p_a + p_b) grad_a W_ab (water_momentum)
    drag:    f_a<-s = -m_a chi_a V_s W_as (v_a - v_s + dt (A_a - A_s)) = -f_s<-a

chi_a = beta_w/(1 + (beta_w S_a + beta_s) dt), beta_w = n g/k, beta_s = n^2 rho_w g/(k rho_d),
S_a = sum_s V_s W_as (+ the soil's wall particles; 1 inside soil, 0 -> 1 across a soil
face): the backward-Euler (implicit) drag of the two-phase pair over one step, A the
accelerations without drag (THEORY section 10). Steady Darcy flow is then exact
at any k dt, at the faces too (with S_a left out of chi the drag there was too weak by
1 + beta_w dt (1 - S_a), which at k = 1e-4 m/s took ~10 % of the column's resistance). The drag is a pair force, equal and opposite; the buoyancy is the exact
reaction of the water's p_a G^n_a (a sum over water-water-soil triples), so momentum is
conserved to round-off away from walls (THEORY section 10).
"""

from __future__ import annotations

import warp as wp

from .kernels_space import (Plates, Space, Walls, image_shift, image_valid, kernel_f, kernel_w, pair_in_reach,
                            plate_blocks, plate_ghost_seen, plate_side_sees, wall_in_reach, walls_near, wrap_periodic)
from .kernels_water import plate_crossed_normal

wp.set_module_options({"enable_backward": False})

G_STANDARD = 9.81
"""Gravity in the definition of the hydraulic conductivity k = kappa rho_w g/mu [m/s^2]."""


@wp.struct
class CouplingParams:
    """Constants of the soil-water coupling (host-precomputed)."""

    solid_volume: float  # v_s = (1 - n0) m_s / rho_s0, solid volume of one soil particle [m^d]
    soil_mass: float  # m_s [kg]
    rho_w: float  # the pore fluid's reference density (water, or air) [kg/m^3]
    rho_g: float  # grain density G_s rho_w [kg/m^3]
    k: float  # the soil's conductivity for this fluid (water: k; air: k_a, solver_coupling) [m/s]
    g: float  # G_STANDARD
    rigid: int  # 1: the soil does not move (beta_s = 0)
    n_min: float  # floor on the porosity at a water particle
    h0: float


@wp.func
def cross_in_reach(plates: Plates, xa: wp.vec3, xb: wp.vec3, r2: float, hab: float) -> bool:
    """Particles of two layers interact inside the support 2h (r = 0 included: the
    lattices coincide) unless a plate lies between them."""
    if r2 >= 4.0 * hab * hab:
        return False
    if plates.count > 0:
        return not plate_blocks(plates, xa, xb)
    return True


@wp.func
def drag_chi(cp: CouplingParams, n: float, weight: float, dt: float) -> float:
    """chi = beta_w/(1 + (beta_w S + beta_s) dt): the implicit drag coefficient [1/s] of a
    water particle with porosity n and drag weight S = sum_s V_s W_as (water_porosity).

    The drag on the water is -chi S (v_a - v_s + dt (A_a - A_s)) (S the weighted mean
    over its soil neighbours), so with the soil at rest
    v^(n+1) = (v^n + dt A)/(1 + beta_w S dt): backward Euler for the drag coefficient
    beta_w S that the particle feels, exact in steady flow for any beta_w dt. The soil's
    share beta_s is not weighted by S: a soil particle at a submerged face has water all
    round it (its own water weight ~1), so the two shares beta_w S dt and beta_s dt of the
    relaxation, (beta_w S + beta_s) dt/(1 + (beta_w S + beta_s) dt), add to less than 1
    (no overshoot)."""
    bw = n * cp.g / cp.k
    bs = float(0.0)
    if cp.rigid == 0:
        bs = n * n * cp.rho_w * cp.g / (cp.k * cp.rho_g * wp.max(1.0 - n, 0.05))
    return bw / (1.0 + (bw * weight + bs) * dt)


@wp.kernel
def soil_wall_porosity(
    space: Space,
    plates: Plates,
    cp: CouplingParams,
    soil_grid: wp.uint64,
    wall_position: wp.array(dtype=wp.vec3),
    wall_side: wp.array(dtype=wp.int32),
    xs: wp.array(dtype=wp.vec3),
    rhos: wp.array(dtype=float),
    hs: wp.array(dtype=float),
    wall_n: wp.array(dtype=float),
):
    """Porosity at each wall particle, n_w = 1 - sum_s phi_s W_ws / sum_s W_ws with the
    solid fraction phi_s = v_s rho_s/m_s (Shepard average, as for ghost values); 1
    where no soil is in reach. Walls then count as soil in the water's porosity sum."""
    w = wp.tid()
    xw = wall_position[w]
    tag = wall_side[w]
    sw = float(0.0)
    sphi = float(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xw, img)
        if not image_valid(shift):
            continue
        q = xw + shift
        for s in wp.hash_grid_query(soil_grid, q, space.radius):
            d = q - xs[s]
            r = wp.length(d)
            hab = 0.5 * (cp.h0 + hs[s])
            if r < 2.0 * hab:
                if not plate_side_sees(plates, tag, xs[s]):
                    continue
                wgt = kernel_w(space, r, hab)
                sw += wgt
                sphi += wgt * cp.solid_volume * rhos[s] / cp.soil_mass
    nw = float(1.0)
    if sw > 0.0:
        nw = 1.0 - sphi / sw
    wall_n[w] = nw


SUPPORT_FULL = wp.constant(0.997)  # porosity_scale: S at and above which the solid fraction is support-normalised
SUPPORT_RAW = wp.constant(0.99)  # ... and below which it is the raw sum


@wp.func
def porosity_scale(weight: float) -> float:
    """c(S) = 1 + g(S) (1/S - 1), g = clamp((S - SUPPORT_RAW)/(SUPPORT_FULL - SUPPORT_RAW), 0, 1):
    the factor on the soil's kernel weights in the porosity, n_a = 1 - c_a phi_a (water_porosity),
    with S = S_a the drag weight. Inside soil (S >= 0.997; the lattice's S runs 0.99963-1.00107
    in 2-D and 0.9973-1.0008 in 3-D at h = 1.3 dx) c = 1/S, the Shepard (1968) normalisation, so
    n = 1 - phi/S is free of the lattice ripple of the raw sum; across the soil surface (S < 0.99)
    c = 1 and the raw sum keeps the surface's profile. The band is narrow so that c - 1 <= 0.003
    where the support is cut: a blend from 0.97 sharpened the faces' porosity profile and took 1.5 %
    off the air's flux through a periodic slab (0.964 q -> 0.949 q; 0.974 q with this band). The soil's buoyancy
    (soil_coupling) weights each water particle's G^p by the same c_a, which keeps the pair
    identity of docs/THEORY.md section 10 (momentum to round-off)."""
    g = wp.clamp((weight - SUPPORT_RAW) / (SUPPORT_FULL - SUPPORT_RAW), 0.0, 1.0)
    if g <= 0.0:
        return 1.0
    return 1.0 + g * (1.0 / weight - 1.0)


@wp.kernel
def water_porosity(
    space: Space,
    plates: Plates,
    cp: CouplingParams,
    grid: wp.uint64,
    soil_grid: wp.uint64,
    walls: Walls,
    x: wp.array(dtype=wp.vec3),
    h: wp.array(dtype=float),
    xs: wp.array(dtype=wp.vec3),
    rhos: wp.array(dtype=float),
    hs: wp.array(dtype=float),
    n_out: wp.array(dtype=float),
    weight_out: wp.array(dtype=float),
):
    """Porosity and drag weight at each water particle from the soil layer:

        n_a = 1 - c(S_a) [sum_s v_s W_as + sum_w V_w (1 - n_w) W_aw]
        S_a = sum_s V_s W_as + sum_w V_w W_aw   (walls with n_w < 1; V_s = m_s/rho_s)

    (walls.porosity = n_w from soil_wall_porosity), n floored at n_min; n = 1, S = 0
    away from soil. c = porosity_scale: where the support is full (S_a >= 0.997) the solid
    fraction is normalised by it (Shepard 1968), blended into the raw sum (c = 1) as S_a
    falls to 0.99. On a lattice the raw sum ripples with the water particle's offset from
    the soil's particles (S = 0.99963-1.00107 in 2-D, 0.9973-1.0008 in 3-D at h = 1.3 dx),
    and pore water seeping past a rigid skeleton turned that into a drift of its pressure
    p = EOS(rho/n) (benchmarks/RESULTS.md session 21). S_a is the weight of the drag sums of water_drag and soil_coupling,
    which the implicit coefficient drag_chi needs. The porosity's gradient is taken where
    it is used, over the water particles (water_momentum).
    """
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    xi = x[i]
    hi = h[i]
    phi = float(0.0)
    wsum = float(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        for s in wp.hash_grid_query(soil_grid, q, space.radius):
            d = q - xs[s]
            r2 = wp.dot(d, d)
            hab = 0.5 * (hi + hs[s])
            if not cross_in_reach(plates, q, xs[s], r2, hab):
                continue
            wk = kernel_w(space, wp.sqrt(r2), hab)
            phi += cp.solid_volume * wk
            wsum += (cp.soil_mass / rhos[s]) * wk
        if walls_near(walls, q):
            for w in wp.hash_grid_query(walls.grid, q, space.radius):
                sol = 1.0 - walls.porosity[w]
                if sol <= 0.0:
                    continue
                d = q - walls.position[w]
                r2 = wp.dot(d, d)
                hab = 0.5 * (hi + cp.h0)
                if r2 >= 4.0 * hab * hab or not plate_ghost_seen(plates, walls.side[w], xi, walls.position[w]):
                    continue
                wk = walls.volume * kernel_w(space, wp.sqrt(r2), hab)
                phi += sol * wk
                wsum += wk
    n_out[i] = wp.max(1.0 - porosity_scale(wsum) * phi, cp.n_min)
    weight_out[i] = wsum


@wp.kernel
def soil_coupling(
    space: Space,
    plates: Plates,
    cp: CouplingParams,
    grid: wp.uint64,
    water_grid: wp.uint64,
    water_walls: Walls,
    dt_arr: wp.array(dtype=wp.float32),
    xs: wp.array(dtype=wp.vec3),
    vs: wp.array(dtype=wp.vec3),
    rhos: wp.array(dtype=float),
    hs: wp.array(dtype=float),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    pore_grad: wp.array(dtype=wp.vec3),
    h: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    n: wp.array(dtype=float),
    weight: wp.array(dtype=float),
    acc: wp.array(dtype=wp.vec3),
    acc_s: wp.array(dtype=wp.vec3),
    drag_out: wp.array(dtype=wp.vec3),
):
    """Pore pressure and drag on each soil particle s from the water layer:

        buoyancy:  A_s += -(v_s/m_s) (1 + S_w/S_a) sum_a V_a c_a W_as G^p_a,   S_a = sum_a V_a W_as
        drag:      D_s  = (1/rho_s) sum_a m_a chi_a W_as (v_a - v_s + dt (A_a - A_s))

    G^p_a = sum_b V_b (p_a + p_b) grad_a W_ab (~ grad p) from water_momentum: the
    buoyancy is the exact reaction of the water's p_a G^n_a term (docs/THEORY.md
    section 10) with the water's porosity weights c_a W_as (c_a = porosity_scale of its
    drag weight), -v_s grad p = -(1 - n) V_s grad p. Water wall ghosts (weight
    S_w = sum_w V_w W_ws) take the mean G^p of the water around s (factor
    1 + S_w/S_a; 1 away from walls, so momentum stays exact there). A_s (in
    acc_s, updated in place) is the soil's acceleration without drag, A_a the
    water's. The drag goes to drag_out and is added after water_drag has read A_s.
    """
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    xi = xs[i]
    hi = hs[i]
    dt = float(dt_arr[0])
    buoy = wp.vec3(0.0)
    sa = float(0.0)
    sw = float(0.0)
    s0 = float(0.0)
    s1 = wp.vec3(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        for a in wp.hash_grid_query(water_grid, q, space.radius):
            d = q - x[a]  # x_s - x_a
            r2 = wp.dot(d, d)
            hab = 0.5 * (hi + h[a])
            if not cross_in_reach(plates, q, x[a], r2, hab):
                continue
            ma = mass[a]
            wgt = kernel_w(space, wp.sqrt(r2), hab)
            va = (ma / rho[a]) * wgt
            sa += va
            buoy += (va * porosity_scale(weight[a])) * pore_grad[a]
            c = ma * drag_chi(cp, n[a], weight[a], dt) * wgt
            s0 += c
            s1 += c * (v[a] + dt * acc[a])
        if walls_near(water_walls, q):
            for w in wp.hash_grid_query(water_walls.grid, q, space.radius):
                d = q - water_walls.position[w]
                r2 = wp.dot(d, d)
                hab = 0.5 * (hi + cp.h0)
                xw = water_walls.position[w]
                if r2 >= 4.0 * hab * hab or not plate_ghost_seen(plates, water_walls.side[w], xi, xw):
                    continue
                sw += water_walls.volume * kernel_w(space, wp.sqrt(r2), hab)
    if sw > 0.0 and sa > 0.0:
        buoy = buoy * (1.0 + sw / sa)
    As = acc_s[i] - buoy * (cp.solid_volume / cp.soil_mass)
    acc_s[i] = As
    drag_out[i] = (s1 - s0 * (vs[i] + dt * As)) * (1.0 / rhos[i])


@wp.kernel
def water_drag(
    space: Space,
    plates: Plates,
    cp: CouplingParams,
    grid: wp.uint64,
    soil_grid: wp.uint64,
    walls: Walls,
    dt_arr: wp.array(dtype=wp.float32),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    h: wp.array(dtype=float),
    n: wp.array(dtype=float),
    weight: wp.array(dtype=float),
    xs: wp.array(dtype=wp.vec3),
    vs: wp.array(dtype=wp.vec3),
    rhos: wp.array(dtype=float),
    hs: wp.array(dtype=float),
    acc_s: wp.array(dtype=wp.vec3),
    acc: wp.array(dtype=wp.vec3),
):
    """Drag on each water particle a from the soil (the reaction of soil_coupling's):

        A_a += -chi_a [sum_s V_s W_as (v_a - v_s + dt (A_a - A_s)) + sum_w V_w W_aw (v_a - u_w + dt A_a)]

    over soil particles and the wall particles that stand for soil (n_w < 1; their
    soil does not move), so that the drag stays whole next to a wall; updated in place.
    """
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    xi = x[i]
    hi = h[i]
    dt = float(dt_arr[0])
    ai = acc[i]
    ui = v[i] + dt * ai
    s = wp.vec3(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        for b in wp.hash_grid_query(soil_grid, q, space.radius):
            d = q - xs[b]
            r2 = wp.dot(d, d)
            hab = 0.5 * (hi + hs[b])
            if not cross_in_reach(plates, q, xs[b], r2, hab):
                continue
            wgt = (cp.soil_mass / rhos[b]) * kernel_w(space, wp.sqrt(r2), hab)
            s += wgt * (ui - vs[b] - dt * acc_s[b])
        if walls_near(walls, q):
            for w in wp.hash_grid_query(walls.grid, q, space.radius):
                if walls.porosity[w] >= 1.0:
                    continue
                d = q - walls.position[w]
                r2 = wp.dot(d, d)
                hab = 0.5 * (hi + cp.h0)
                if r2 >= 4.0 * hab * hab or not plate_ghost_seen(plates, walls.side[w], xi, walls.position[w]):
                    continue
                s += (walls.volume * kernel_w(space, wp.sqrt(r2), hab)) * (ui - walls.velocity[w])
    acc[i] = ai - drag_chi(cp, n[i], weight[i], dt) * s


@wp.kernel
def add_drag(drag: wp.array(dtype=wp.vec3), acc: wp.array(dtype=wp.vec3)):
    """acc += drag (after water_drag has read the soil's acceleration without it)."""
    i = wp.tid()
    acc[i] = acc[i] + drag[i]


@wp.kernel
def scale_by_porosity(n: wp.array(dtype=float), mass: wp.array(dtype=float), rho: wp.array(dtype=float)):
    """m *= n, rho *= n: a water particle in soil holds the pore water of its volume."""
    i = wp.tid()
    mass[i] = mass[i] * n[i]
    rho[i] = rho[i] * n[i]


@wp.kernel
def pore_water_shift(
    space: Space,
    plates: Plates,
    walls: Walls,
    grid: wp.uint64,
    coef: float,
    dx: float,
    dt_arr: wp.array(dtype=wp.float32),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    h: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    poro: wp.array(dtype=float),
    shift_out: wp.array(dtype=wp.vec3),
):
    """Particle shift of pore water (water.pore_shifting = A > 0; docs/THEORY.md section 10,
    "Pore-water shifting"): dr_a = -A h_a |v_a| dt grad C_a, grad C_a = sum_b V_b grad_a W_ab over
    water and wall ghosts (Xu, Stansby & Laurence 2009, J. Comput. Phys. 228, 6703; Lind et al.
    2012, J. Comput. Phys. 231, 1499), for water in soil (n_a < 0.99) only, at most 0.02 dx a
    step. grad C vanishes on a regular arrangement with a full support (ghosts fill it at walls),
    and the shift with |v|: water at rest is not moved. Where the support is cut (a free surface,
    air), grad C is the surface's normal, not disorder, and the shift would push water out through
    it: the shift is scaled by clamp((C_a - 0.90)/0.07, 0, 1), C_a = sum_b V_b W_ab (self, water,
    wall ghosts), so a surface row (C ~ 0.6-0.8) is not moved and a full support (C ~ 1) fully."""
    i = wp.tid()
    shift_out[i] = wp.vec3(0.0)
    if poro[i] > 0.99:
        return
    xi = x[i]
    hi = h[i]
    gc = wp.vec3(0.0)
    cs = (mass[i] / rho[i]) * kernel_w(space, 0.0, hi)
    for img in range(space.image_count):
        sh = image_shift(space, xi, img)
        if not image_valid(sh):
            continue
        q = xi + sh
        for j in wp.hash_grid_query(grid, q, space.radius):
            d = q - x[j]
            r2 = wp.dot(d, d)
            hab = 0.5 * (hi + h[j])
            if j == i or not pair_in_reach(plates, q, x[j], r2, hab):
                continue
            vj = mass[j] / rho[j]
            gc += vj * kernel_f(space, wp.sqrt(r2), hab) * d
            cs += vj * kernel_w(space, wp.sqrt(r2), hab)
        if walls_near(walls, q):
            for w in wp.hash_grid_query(walls.grid, q, space.radius):
                d = q - walls.position[w]
                r2 = wp.dot(d, d)
                if not wall_in_reach(plates, walls.side[w], xi, walls.position[w], r2, hi):
                    continue
                gc += walls.volume * kernel_f(space, wp.sqrt(r2), hi) * d
                cs += walls.volume * kernel_w(space, wp.sqrt(r2), hi)
    full = wp.clamp((cs - 0.90) / 0.07, 0.0, 1.0)  # 0 where the support is cut (free surface, air)
    dr = (-coef * full * hi * wp.length(v[i]) * float(dt_arr[0])) * gc
    lr = wp.length(dr)
    if lr > 0.02 * dx:
        dr = dr * (0.02 * dx / lr)
    shift_out[i] = dr


@wp.kernel
def apply_shift(space: Space, guards: Plates, shift: wp.array(dtype=wp.vec3), x: wp.array(dtype=wp.vec3),
                res: wp.array(dtype=wp.vec3)):
    """x_a += dr_a, unless the move crosses a wall face (the drift's guard), summed with the drift's
    compensation (kernels_water.water_kick_drift; Kahan 1965, Dekker 1971): d = dr_a + r_a,
    x_a' = fl(x_a + d), r_a' = d - (x_a' - x_a). The remainder r is the drift's own, so a shift below half
    an ulp of the position is carried to the next drift instead of lost: slow pore water (k = 1e-5 m/s,
    |v| ~ 1e-5 m/s) shifts by ~1e-12 m a step, 1e-4 of an ulp at 0.1 m (benchmarks/RESULTS.md, session
    26: shifting on and off were bit-identical there). A cancelled move leaves x and r as they were."""
    i = wp.tid()
    d = shift[i] + res[i]
    xn = x[i] + d
    if guards.count > 0:
        if wp.length_sq(plate_crossed_normal(guards, x[i], xn)) > 0.0:
            return
    res[i] = d - (xn - x[i])
    x[i] = wrap_periodic(space, xn)
