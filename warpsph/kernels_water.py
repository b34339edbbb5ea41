"""Warp kernels of the water layer (weakly compressible SPH).

Each kernel is one pass between barriers; inputs first, outputs last. The step
order is in :mod:`warpsph.solver`. Notation: a = this particle, b = neighbour,
x_ab = x_a - x_b, v_ab = v_a - v_b, grad_a W_ab = x_ab F(r, h) (see
:mod:`warpsph.smoothing`), h_ab = (h_a + h_b)/2, eta^2 = 0.01 h_ab^2.
"""

from __future__ import annotations

import warp as wp

from .kernels_space import (Plates, Space, Walls, image_shift, image_valid, kernel_f, kernel_w, pair_in_reach,
                            plate_blocks, plate_ghost_seen, plate_side_sees, wall_in_reach, walls_near, wrap_periodic)

wp.set_module_options({"enable_backward": False})


DIFFERENCE_RAMP = wp.constant(200.0)
"""With MaterialWater.pore_pressure_gradient = "difference" or "consistent", pore water takes the renormalised
difference form of the pressure gradient where its solid fraction 1 - n >= 1/DIFFERENCE_RAMP
(0.5 %), blended linearly to the symmetric form of free water (water_momentum). With 20 (5 %)
the symmetric sum's face error in the blend took 4.5 % of a Darcy column's head gradient at
k = 1e-4 m/s (1.5 % with 200; benchmarks/NOTES.md, session 7)."""


@wp.struct
class WaterParams:
    """Water constants passed to every water kernel (host-precomputed)."""

    rho0: float  # reference density [kg/m^3]
    c0: float  # numerical sound speed [m/s]
    gamma: float  # Tait exponent
    b: float  # Tait stiffness B = rho0 c0^2 / gamma [Pa]
    mass: float  # reference particle mass rho0 dx^d [kg] (particles carry their own: mass array)
    mu: float  # dynamic viscosity mu = rho0 nu [Pa s]
    alpha: float  # Monaghan artificial viscosity coefficient
    delta: float  # delta-SPH density diffusion coefficient
    gravity: wp.vec3  # body force per unit mass [m/s^2]
    h0: float  # initial smoothing length [m]
    h_factor: float  # h = h_factor (m/rho)^(1/d)
    h_max: float  # cap on h (grid radius / 2)
    variable_h: int  # 1: update h from mass and density
    difference_form: int  # pore water in soil: 0 symmetric, 1 difference, 2 consistent (water_momentum)
    rho_floor: float  # floor on the intrinsic density rho/n as a fraction of rho0 (0: none; air: none)


@wp.func
def tait_pressure(rho: float, wat: WaterParams) -> float:
    """Tait equation of state (Monaghan 1994; Batchelor 1967), also the air's adiabat:
    p = B ((rho/rho0)^gamma - 1), B = rho0 c0^2 / gamma."""
    return wat.b * (wp.pow(rho / wat.rho0, wat.gamma) - 1.0)


@wp.func
def tait_density(p: float, wat: WaterParams) -> float:
    """Inverse Tait equation rho = rho0 (p/B + 1)^(1/gamma), floored to keep it real."""
    return wat.rho0 * wp.pow(wp.max(p / wat.b + 1.0, 1.0e-6), 1.0 / wat.gamma)


@wp.func
def plate_crossed_normal(plates: Plates, xa: wp.vec3, xb: wp.vec3) -> wp.vec3:
    """Normal of the first plate the segment xa -> xb crosses, or the zero vector."""
    for k in range(plates.count):
        n = plates.normal[k]
        sa = wp.dot(xa - plates.p0[k], n)
        sb = wp.dot(xb - plates.p0[k], n)
        if sa * sb < 0.0:
            c = xa + (sa / (sa - sb)) * (xb - xa) - plates.p0[k]
            u = plates.u[k]
            a = wp.dot(c, u) / wp.dot(u, u)
            ok = a >= 0.0 and a <= 1.0
            if plates.planar == 0:
                v = plates.v[k]
                bb = wp.dot(c, v) / wp.dot(v, v)
                ok = ok and bb >= 0.0 and bb <= 1.0
            if ok:
                return n
    return wp.vec3(0.0)


@wp.kernel
def water_kick_drift(
    space: Space,
    guards: Plates,
    dt_arr: wp.array(dtype=wp.float32),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    acc: wp.array(dtype=wp.vec3),
    res: wp.array(dtype=wp.vec3),
    x_out: wp.array(dtype=wp.vec3),
    v_out: wp.array(dtype=wp.vec3),
    res_out: wp.array(dtype=wp.vec3),
):
    """Half kick and drift of velocity Verlet:
    v^(n+1/2) = v^n + dt/2 a^n,  x^(n+1) = x^n + dt v^(n+1/2).

    The drift is summed with compensation (Kahan 1965; Dekker's 1971 Fast2Sum):
    d = dt v^(n+1/2) + r^n, x^(n+1) = fl(x^n + d), r^(n+1) = d - (x^(n+1) - x^n),
    where x^(n+1) - x^n is exact in float32 (|d| << |x|). Without it a move below
    half an ulp of the position is lost every step: at y = 0.2 m (ulp 1.5e-8 m) and
    dt = 2.5e-5 s, every speed below 3e-4 m/s, which freezes creeping soil
    (docs/THEORY.md §6, "Positions in float32").

    A move that would cross a wall face (a box side, a polyline segment or a
    plate's mid-surface) is cancelled and the velocity reflected across it: a
    guard, since the ghost pressure normally keeps particles off the walls, but
    a fast impact into a corner can push one through.
    """
    i = wp.tid()
    dt = float(dt_arr[0])
    vh = v[i] + (0.5 * dt) * acc[i]
    d = dt * vh + res[i]
    xn = x[i] + d
    r = d - (xn - x[i])
    if guards.count > 0:
        n = plate_crossed_normal(guards, x[i], xn)
        if wp.length_sq(n) > 0.0:
            xn = x[i]
            vh = vh - (2.0 * wp.dot(vh, n)) * n
            r = wp.vec3(0.0)
    x_out[i] = wrap_periodic(space, xn)
    v_out[i] = vh
    res_out[i] = r


@wp.func
def smoothing_length(space: Space, wat: WaterParams, m: float, rho: float) -> float:
    """h = h_factor (m/rho)^(1/d), capped at h_max (paper section 2.3)."""
    vol = m / rho
    hd = wp.sqrt(vol)
    if space.dim == 3:
        hd = wp.pow(vol, 1.0 / 3.0)
    return wp.min(wat.h_factor * hd, wat.h_max)


@wp.func
def moment_matrix(mom: wp.mat33, dim: int) -> wp.mat33:
    """The moment matrix M = sum_b V_b x_ba (x) grad_a W_ab (identity on a full support),
    with its unused z row set to 1 in 2-D."""
    m = mom
    if dim == 2:
        m[2, 2] = 1.0
    return m


@wp.func
def moment_solve(mom: wp.mat33, g: wp.vec3, dim: int, fallback: wp.vec3) -> wp.vec3:
    """M^-1 g for a renormalised gradient (Randles & Libersky 1996), M = moment_matrix(mom);
    ``fallback`` where |det M| <= 0.05 (a splash, a particle nearly alone)."""
    m = moment_matrix(mom, dim)
    if wp.abs(wp.determinant(m)) > 0.05:
        return wp.inverse(m) * g
    return fallback


SUPPORT_DET_LO = wp.constant(0.7)
SUPPORT_DET_HI = wp.constant(0.9)


@wp.func
def support_weight(mom: wp.mat33, dim: int) -> float:
    """0 -> 1 as |det M| (M = moment_matrix(mom), 1 on a full support) rises from
    SUPPORT_DET_LO to SUPPORT_DET_HI: 0 at a free surface (half a support: det M ~ 0.5), 1 in
    the bulk and next to walls (their ghosts fill the support). The difference form of grad p
    is tapered off with it: at a free surface it is unstable (dx = 1 cm, 2 dx of water over
    sand: 7 m/s within 0.025 s, particles out of the box at 0.1 s)."""
    det = wp.abs(wp.determinant(moment_matrix(mom, dim)))
    return wp.clamp((det - SUPPORT_DET_LO) / (SUPPORT_DET_HI - SUPPORT_DET_LO), 0.0, 1.0)


@wp.kernel
def water_density_gradient(
    space: Space,
    plates: Plates,
    wat: WaterParams,
    grid: wp.uint64,
    x: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    h: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    poro: wp.array(dtype=float),
    grad_out: wp.array(dtype=wp.vec3),
):
    """Renormalised gradient of the intrinsic density rho* = rho/n over water pairs
    (Antuono et al. 2010, Comput. Phys. Commun. 181, 532; Randles & Libersky 1996):

        G_a = M_a^-1 sum_b V_b (rho*_b - rho*_a) grad_a W_ab,  M_a = sum_b V_b x_ba (x) grad_a W_ab,

    exact for a linear field whatever the kernel's truncation (free surface, walls,
    plates). The density diffusion of water_continuity subtracts the linear part
    (G_a + G_b)/2 . x_ab, so a seepage pressure gradient is not diffused into a
    spurious mass flux. Where M_a is near singular (|det| < 0.05: a splash, a
    particle alone) G_a falls back to the hydrostatic rho0 g/c0^2."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    xi = x[i]
    hi = h[i]
    rsi = rho[i] / poro[i]
    mom = wp.mat33(0.0)
    g = wp.vec3(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        for j in wp.hash_grid_query(grid, q, space.radius):
            d = q - x[j]
            r2 = wp.dot(d, d)
            hab = 0.5 * (hi + h[j])
            if r2 <= 0.0 or not pair_in_reach(plates, q, x[j], r2, hab):
                continue
            fv = kernel_f(space, wp.sqrt(r2), hab) * mass[j] / rho[j]
            mom -= fv * wp.outer(d, d)
            g += (fv * (rho[j] / poro[j] - rsi)) * d
    grad_out[i] = moment_solve(mom, g, space.dim, (wat.rho0 / (wat.c0 * wat.c0)) * wat.gravity)


@wp.kernel
def water_continuity(
    space: Space,
    plates: Plates,
    wat: WaterParams,
    grid: wp.uint64,
    walls: Walls,
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    h: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    poro: wp.array(dtype=float),
    rho_grad: wp.array(dtype=wp.vec3),
    drho_out: wp.array(dtype=float),
):
    """Rate of the apparent density rho = n rho_w by continuity (paper eq. 4) at
    x^(n+1) with v^(n+1/2) (n: porosity at the particle, 1 outside soil):

        drho_a/dt = sum_b m_b v_ab . grad_a W_ab + sum_w m_w (v_a - u_w) . grad_a W_aw

    (m_w = n_w rho0 V_w, u_w the prescribed wall velocity), plus the delta-SPH
    diffusion of Molteni & Colagrossi (2009) over water pairs, acting on the
    intrinsic density rho* = rho/n (so that the jump of rho at a soil surface is
    not smoothed away), with the linear part of rho* removed:

        + n_a delta h_ab c0 sum_b 2 [(rho*_a - rho*_b) - G_ab.x_ab] x_ab.grad_a W_ab/(r^2+eta^2) m_b/rho_b

    G_ab = rho0 g/c0^2, the hydrostatic gradient (Fourtakas et al. 2019), or, when
    rho_grad is given (diffusion_correction = "renormalized"), (G_a + G_b)/2 from
    water_density_gradient (Antuono et al. 2010): in seepage the pore pressure is not
    hydrostatic, and the hydrostatic form diffuses its gradient into a mass flux
    n delta h/c0 grad p that runs beside the Darcy flux (docs/THEORY.md section 10).
    """
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    xi = x[i]
    vi = v[i]
    rhoi = rho[i]
    hi = h[i]
    ni = poro[i]
    rsi = rhoi / ni
    diff = wat.delta * wat.c0
    hyd = (wat.rho0 / (wat.c0 * wat.c0)) * wat.gravity
    renorm = rho_grad.shape[0] > 0
    gi = hyd
    if renorm:
        gi = rho_grad[i]
    dr = float(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        for j in wp.hash_grid_query(grid, q, space.radius):
            d = q - x[j]
            r2 = wp.dot(d, d)
            hab = 0.5 * (hi + h[j])
            if not pair_in_reach(plates, q, x[j], r2, hab):
                continue
            f = kernel_f(space, wp.sqrt(r2), hab)
            mj = mass[j]
            dr += mj * wp.dot(vi - v[j], f * d)
            if diff > 0.0:
                rhoj = rho[j]
                xgw = r2 * f / (r2 + 0.01 * hab * hab)
                gab = hyd
                if renorm:
                    gab = 0.5 * (gi + rho_grad[j])
                dr += ni * diff * hab * 2.0 * ((rsi - rhoj / poro[j]) - wp.dot(gab, d)) * xgw * mj / rhoj
        if walls_near(walls, q):
            for w in wp.hash_grid_query(walls.grid, q, space.radius):
                d = q - walls.position[w]
                r2 = wp.dot(d, d)
                hab = 0.5 * (hi + wat.h0)
                if not wall_in_reach(plates, walls.side[w], xi, walls.position[w], r2, hab):
                    continue
                f = kernel_f(space, wp.sqrt(r2), hab)
                dr += walls.porosity[w] * wat.rho0 * walls.volume * wp.dot(vi - walls.velocity[w], f * d)
    drho_out[i] = dr


@wp.kernel
def water_density_update(
    space: Space,
    wat: WaterParams,
    dt_arr: wp.array(dtype=wp.float32),
    rho: wp.array(dtype=float),
    drho: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    poro: wp.array(dtype=float),
    res: wp.array(dtype=float),
    rho_out: wp.array(dtype=float),
    p_out: wp.array(dtype=float),
    h_out: wp.array(dtype=float),
):
    """rho^(n+1) = rho^n + dt drho/dt, summed with compensation, floored at rho_floor rho0 n
    (water: spray that has lost its neighbours, whose continuity density would fall towards 0
    and its tension p/rho^2 grow without bound; docs/THEORY.md section 2), the pore pressure
    p = EOS(rho^(n+1)/n) of the intrinsic density and, if variable, h from m/rho.

    Compensated (Kahan 1965; Dekker 1971, Fast2Sum, exact for |d| <= |rho|), like the drift:
        d = dt drho/dt + r^n,  rho^(n+1) = fl(rho^n + d),  r^(n+1) = d - (rho^(n+1) - rho^n)
    so an increment below half an ulp of rho (3.05e-5 kg/m^3 at 1000) is kept in r instead of
    lost: in slow steady flow the density otherwise freezes (Poiseuille at n = 40: 99.6-100 %
    of the increments lost, the L2 error stuck 16 % above float64's; docs/THEORY.md section 6).
    The floor clears r."""
    i = wp.tid()
    r0 = rho[i]
    d = float(dt_arr[0]) * drho[i] + res[i]
    r = r0 + d
    rest = d - (r - r0)
    floor = wat.rho_floor * wat.rho0 * poro[i]
    if r < floor:
        r = floor
        rest = 0.0
    res[i] = rest
    rho_out[i] = r
    p_out[i] = tait_pressure(r / poro[i], wat)
    if wat.variable_h != 0:
        h_out[i] = smoothing_length(space, wat, mass[i], r)


@wp.kernel
def water_density_summation(
    space: Space,
    plates: Plates,
    wat: WaterParams,
    grid: wp.uint64,
    walls: Walls,
    x: wp.array(dtype=wp.vec3),
    h: wp.array(dtype=float),
    mass: wp.array(dtype=float),
    poro: wp.array(dtype=float),
    rho_out: wp.array(dtype=float),
    p_out: wp.array(dtype=float),
    h_out: wp.array(dtype=float),
):
    """Density by summation rho_a = sum_b m_b W_ab + sum_w n_w rho0 V_w W_aw (walls
    count as fluid at the reference density), then p = EOS(rho/n). For confined
    flows only: at a free surface the sum is truncated."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    xi = x[i]
    hi = h[i]
    s = float(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        for j in wp.hash_grid_query(grid, q, space.radius):
            d = q - x[j]
            r = wp.length(d)
            hab = 0.5 * (hi + h[j])
            if r < 2.0 * hab:
                if plates.count > 0:
                    if plate_blocks(plates, q, x[j]):
                        continue
                s += mass[j] * kernel_w(space, r, hab)
        if walls_near(walls, q):
            for w in wp.hash_grid_query(walls.grid, q, space.radius):
                d = q - walls.position[w]
                r = wp.length(d)
                hab = 0.5 * (hi + wat.h0)
                if r < 2.0 * hab:
                    if plate_ghost_seen(plates, walls.side[w], xi, walls.position[w]):
                        s += walls.porosity[w] * wat.rho0 * walls.volume * kernel_w(space, r, hab)
    rho_out[i] = s
    p_out[i] = tait_pressure(s / poro[i], wat)
    if wat.variable_h != 0:
        h_out[i] = smoothing_length(space, wat, mass[i], s)


@wp.kernel
def water_wall_ghosts(
    space: Space,
    plates: Plates,
    wat: WaterParams,
    grid: wp.uint64,
    wall_position: wp.array(dtype=wp.vec3),
    wall_normal: wp.array(dtype=wp.vec3),
    wall_side: wp.array(dtype=wp.int32),
    wall_slip: wp.array(dtype=wp.int32),
    wall_velocity: wp.array(dtype=wp.vec3),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    p: wp.array(dtype=float),
    h: wp.array(dtype=float),
    poro: wp.array(dtype=float),
    wall_n: wp.array(dtype=float),
    ghost_p: wp.array(dtype=float),
    ghost_v: wp.array(dtype=wp.vec3),
    ghost_rho: wp.array(dtype=float),
):
    """Ghost values of each wall particle w from the fluid it serves
    (Adami, Hu & Adams 2012, eqs. 22 and 27), like finite-difference ghost cells:

        p_w = max([sum_f p_f W_wf + (g - a_w) . sum_f rho_f x_wf W_wf] / sum_f W_wf, 0)
        v~_w = sum_f v_f W_wf / sum_f W_wf
        no-slip:   v_w = 2 u_w - v~_w
        free-slip: v_w = v~_w + 2 ((u_w - v~_w) . n) n   (normal part mirrored only)
        rho_w = rho0 (p_w/B + 1)^(1/gamma)

    u_w is the prescribed wall velocity; walls do not accelerate (a_w = 0). Only
    fluid on the ghost's own side of a plate contributes. In soil, rho_f in the
    pressure extrapolation is the intrinsic density rho_f/n_f (the pore pressure
    gradient is rho_w g), and the ghost stores the apparent values n_w p_w and
    n_w rho_w that the momentum sum reads (n_w: porosity at the wall particle).
    """
    w = wp.tid()
    xw = wall_position[w]
    tag = wall_side[w]
    sw = float(0.0)
    sp = float(0.0)
    sr = wp.vec3(0.0)
    sv = wp.vec3(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xw, img)
        if not image_valid(shift):
            continue
        q = xw + shift
        for f in wp.hash_grid_query(grid, q, space.radius):
            d = q - x[f]
            r = wp.length(d)
            hab = 0.5 * (wat.h0 + h[f])
            if r < 2.0 * hab:
                if not plate_side_sees(plates, tag, x[f]):
                    continue
                wgt = kernel_w(space, r, hab)
                sw += wgt
                sp += p[f] * wgt
                sr += (rho[f] / poro[f] * wgt) * d
                sv += v[f] * wgt
    uw = wall_velocity[w]
    pw = float(0.0)
    vt = uw
    if sw > 0.0:
        pw = wp.max((sp + wp.dot(wat.gravity, sr)) / sw, 0.0)
        vt = sv / sw
    vg = 2.0 * uw - vt
    if wall_slip[w] != 0:
        n = wall_normal[w]
        vg = vt + (2.0 * wp.dot(uw - vt, n)) * n
    nw = wall_n[w]
    ghost_p[w] = nw * pw
    ghost_v[w] = vg
    ghost_rho[w] = nw * tait_density(pw, wat)


def make_water_momentum(with_soil: bool):
    """water_momentum specialised at compile time: with_soil = False drops the coupling sums (G^n, G^p and
    the difference form's moment matrix) from the code, not only from the run, so that a scene without soil
    does not pay their registers (sm_90: 94 against 162, which halved the water-only pass's occupancy); the
    arithmetic of what remains is unchanged."""

    @wp.kernel(name="water_momentum_soil" if with_soil else "water_momentum")
    def _water_momentum(
        space: Space,
        plates: Plates,
        wat: WaterParams,
        grid: wp.uint64,
        walls: Walls,
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        rho: wp.array(dtype=float),
        p: wp.array(dtype=float),
        h: wp.array(dtype=float),
        mass: wp.array(dtype=float),
        poro: wp.array(dtype=float),
        acc_out: wp.array(dtype=wp.vec3),
        pore_grad_out: wp.array(dtype=wp.vec3),
    ):
        """Momentum of water (paper eq. 5), one pass over water and wall neighbours,
        with rho the apparent density n rho_w and P = n p the apparent pressure
        (n = 1 outside soil):

          dv_a/dt = - sum_b m_b (P_a/rho_a^2 + P_b/rho_b^2) grad_a W_ab + (p_a/rho_a) G^n_a
                    + sum_b m_b (mu_a + mu_b)/(rho_a rho_b) x_ab.grad_a W_ab/(r^2+eta^2) v_ab   (Morris et al. 1997)
                    - sum_b m_b Pi_ab grad_a W_ab                                               (Monaghan 1992)
                    + g,
          Pi_ab = -alpha c0 mu_ab / rho_ab,  mu_ab = h_ab v_ab.x_ab/(r^2+eta^2) if v_ab.x_ab < 0.

        The first two terms are -grad(n p)/rho + p grad(n)/rho = -n grad(p)/rho, the
        pore-water pressure force per unit mixture volume of METHOD.md section 4
        (docs/THEORY.md section 10). G^n_a = sum_b V_b (n_b - n_a) grad_a W_ab is the
        porosity gradient sampled at the water particles, the one the symmetric sum
        holds, so that the two cancel exactly and leave -n_a sum_b V_b (p_a + p_b)
        grad_a W_ab: no force proportional to p where n jumps. Its reaction acts on
        the soil through pore_grad_out_a = G^p_a = sum_b V_b (p_a + p_b) grad_a W_ab
        (kernels_coupling.soil_coupling).

        Option (pore_pressure_gradient = "difference", difference_form = 1): in soil the
        symmetric sum equals the consistent gradient only on a regular lattice; it also
        holds 2 p_a E_a, E_a = sum_b V_b grad_a W_ab. In free water that force keeps the
        particles ordered; in soil the drag pins the water to the skeleton, so as water
        seeps through the porosity change at a soil surface E_a grows, and 2 p_a E_a (p
        the full hydrostatic pore pressure) acts as a head drop at the faces (Darcy
        column at k = 1e-3: 17 % of the head after 1 s, 32 % after 3 s). With the option the water in
        soil takes the renormalised difference form (Randles & Libersky 1996)

          G^c_a = M_a^-1 sum_b V_b (p_b - p_a) grad_a W_ab,   M_a = sum_b V_b x_ba (x) grad_a W_ab

        (water and walls, p_w = P_w/n_w; the plain difference form if |det M_a| < 0.05),
        exact for a linear p on any arrangement: the pressure part A^p_a of the sum above
        (with p_a G^n_a) is replaced by -n_a G^c_a/rho_a with weight
        s_a = min(1, DIFFERENCE_RAMP (1 - n_a)) support_weight(M_a) (1 where the solid fraction is
        0.5 % or more and the support full, 0 in free water and at a free surface, which keep the
        symmetric form). The change
        D_a = s_a (-n_a G^c_a/rho_a - A^p_a) is a force m_a D_a on the water that the soil
        takes back, spread over the soil around a by v_s W_as/(1 - n_a), so that momentum
        stays exact: pore_grad_out_a = G^p_a + rho_a D_a/(1 - n_a).

        Option "consistent" (difference_form = 2): the water as above, but the soil's
        buoyancy takes the same blend of gradients, pore_grad_out_a = G^p_a + s_a (G^c_a - G^p_a),
        and D_a has no reaction. D_a is then -(2 n_a p_a/rho_a) E_a plus the difference of two
        consistent gradient estimates: a particle-disorder force on neither layer. Momentum is
        conserved to the truncation error of G^c (not to round-off).

        Wall neighbours use the ghost values
        (apparent pressure P_w = n_w p_w and density, mirrored velocity, porosity
        n_w, m_w = rho_w V_w). Pairs separated by a plate do not interact. In a
        scene without soil (pore_grad_out of length 0) neither is computed: n = 1, G^n = 0.
        """
        tid = wp.tid()
        i = wp.hash_grid_point_id(grid, tid)
        xi = x[i]
        vi = v[i]
        rhoi = rho[i]
        hi = h[i]
        ni = poro[i]
        pi = p[i]
        pri = ni * pi / (rhoi * rhoi)
        a = wp.vec3(0.0)
        gn = wp.vec3(0.0)  # G^n: porosity gradient sampled at the water particles
        gp = wp.vec3(0.0)  # G^p: pore-pressure gradient, for the soil's buoyancy
        coupled = wp.static(with_soil) and pore_grad_out.shape[0] > 0  # a compile-time False without soil
        corr = coupled and wat.difference_form != 0 and ni < 1.0
        mom = wp.mat33(0.0)  # moment matrix sum_b V_b x_ba (x) grad_a W_ab (corrected difference form)
        gd = wp.vec3(0.0)  # sum_b V_b (p_b - p_a) grad_a W_ab
        ap = wp.vec3(0.0)  # the symmetric sum's pressure part
        for img in range(space.image_count):
            shift = image_shift(space, xi, img)
            if not image_valid(shift):
                continue
            q = xi + shift
            for j in wp.hash_grid_query(grid, q, space.radius):
                d = q - x[j]
                r2 = wp.dot(d, d)
                hab = 0.5 * (hi + h[j])
                if not pair_in_reach(plates, q, x[j], r2, hab):
                    continue
                rhoj = rho[j]
                m = mass[j]
                f = kernel_f(space, wp.sqrt(r2), hab)
                gw = f * d
                vab = vi - v[j]
                eta = 0.01 * hab * hab
                xgw = r2 * f / (r2 + eta)  # x_ab . grad W / (r^2 + eta^2)
                coef_p = -m * (pri + poro[j] * p[j] / (rhoj * rhoj))  # the pressure part
                coef = coef_p
                coef_v = m * 2.0 * wat.mu / (rhoi * rhoj) * xgw
                vr = wp.dot(vab, d)
                if vr < 0.0 and wat.alpha > 0.0:
                    mu_ab = hab * vr / (r2 + eta)
                    coef += m * wat.alpha * wat.c0 * mu_ab / (0.5 * (rhoi + rhoj))
                a += coef * gw + coef_v * vab
                if coupled:
                    vol = m / rhoj
                    gn += (vol * (poro[j] - ni)) * gw
                    gp += (vol * (pi + p[j])) * gw
                    if corr:
                        mom -= (vol * f) * wp.outer(d, d)
                        gd += (vol * (p[j] - pi)) * gw
                        ap += coef_p * gw
            if walls_near(walls, q):
                for w in wp.hash_grid_query(walls.grid, q, space.radius):
                    d = q - walls.position[w]
                    r2 = wp.dot(d, d)
                    hab = 0.5 * (hi + wat.h0)
                    if not wall_in_reach(plates, walls.side[w], xi, walls.position[w], r2, hab):
                        continue
                    rhow = walls.density[w]
                    mw = rhow * walls.volume
                    f = kernel_f(space, wp.sqrt(r2), hab)
                    gw = f * d
                    eta = 0.01 * hab * hab
                    xgw = r2 * f / (r2 + eta)
                    vab = vi - walls.ghost_velocity[w]
                    coef_p = -mw * (pri + walls.pressure[w] / (rhow * rhow))
                    coef = coef_p
                    coef_v = mw * 2.0 * wat.mu / (rhoi * rhow) * xgw
                    vr = wp.dot(vab, d)
                    if vr < 0.0 and wat.alpha > 0.0:
                        mu_ab = hab * vr / (r2 + eta)
                        coef += mw * wat.alpha * wat.c0 * mu_ab / (0.5 * (rhoi + rhow))
                    a += coef * gw + coef_v * vab
                    if coupled:
                        nw = walls.porosity[w]
                        gn += (walls.volume * (nw - ni)) * gw
                        gp += (walls.volume * (pi + walls.pressure[w] / nw)) * gw
                        if corr:
                            mom -= (walls.volume * f) * wp.outer(d, d)
                            gd += (walls.volume * (walls.pressure[w] / nw - pi)) * gw
                            ap += coef_p * gw
        a += (pi / rhoi) * gn + wat.gravity
        if corr:
            gc = moment_solve(mom, gd, space.dim, gd)
            wd = wp.min(1.0, DIFFERENCE_RAMP * (1.0 - ni)) * support_weight(mom, space.dim)
            delta = wd * ((-ni / rhoi) * gc - (ap + (pi / rhoi) * gn))
            a += delta
            if wat.difference_form == 1:
                gp += delta * (rhoi / (1.0 - ni))
            else:  # consistent: the soil's buoyancy from the same gradient, no reaction of the dropped 2 p_a E_a
                gp += wd * (gc - gp)
        acc_out[i] = a
        if coupled:
            pore_grad_out[i] = gp

    return _water_momentum


water_momentum = make_water_momentum(False)
"""Momentum of water without soil (pore_grad_out of length 0; see make_water_momentum)."""
water_momentum_soil = make_water_momentum(True)
"""Momentum of pore water: the coupling sums included (pore_grad_out of the water's length)."""


@wp.kernel
def water_kick(
    space: Space,
    dt_arr: wp.array(dtype=wp.float32),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    acc: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    stats_offset: int,
    v_out: wp.array(dtype=wp.vec3),
    stats: wp.array(dtype=float),
):
    """Second half kick v^(n+1) = v^(n+1/2) + dt/2 a^(n+1); records max |v| and
    max |a| in stats[offset], stats[offset + 1] for the time step, and a guard
    flag in stats[offset + 2]: 1 for a non-finite value, 2 for a particle more
    than one search radius outside the domain (the larger wins)."""
    i = wp.tid()
    vn = v[i] + (0.5 * float(dt_arr[0])) * acc[i]
    v_out[i] = vn
    sv = wp.length(vn)
    sa = wp.length(acc[i])
    if sv > stats[stats_offset]:
        wp.atomic_max(stats, stats_offset, sv)
    if sa > stats[stats_offset + 1]:
        wp.atomic_max(stats, stats_offset + 1, sa)
    if not (wp.isfinite(sv) and wp.isfinite(sa) and wp.isfinite(rho[i])):
        wp.atomic_max(stats, stats_offset + 2, 1.0)
    xi = x[i]
    for k in range(space.dim):
        if xi[k] < space.lo[k] - space.radius or xi[k] > space.lo[k] + space.length[k] + space.radius:
            wp.atomic_max(stats, stats_offset + 2, 2.0)
