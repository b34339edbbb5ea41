"""Warp kernels of the soil layer (elasto-plastic SPH; Bui et al. 2008).

Notation as in kernels_water: a = this particle, b = neighbour, grad_a W_ab =
x_ab F, V_b = m_b/rho_b. Stress sigma is tension-positive (mat33; plane strain
keeps sigma_zz through eps_dot_zz = 0). The step order is in warpsph.solver.
"""

from __future__ import annotations

import warp as wp

from .kernels_constitutive import SoilLaw, jaumann_elastic_trial, plastic_increment, return_map
from .kernels_space import (Plates, Space, Walls, image_shift, image_valid, kernel_f, kernel_w, pair_in_reach,
                            plate_side_sees, wall_in_reach, walls_near)

wp.set_module_options({"enable_backward": False})


@wp.struct
class SoilParams:
    """Soil constants passed to every soil kernel (host-precomputed)."""

    rho0: float  # particle reference density [kg/m^3]
    mass: float  # particle mass [kg]
    c0: float  # p-wave speed sqrt((K + 4G/3)/rho) [m/s]
    alpha: float  # Monaghan artificial viscosity
    art_eps: float  # artificial stress epsilon (0 = off)
    art_n: float  # artificial stress exponent n
    inv_w_dx: float  # 1 / W(dx, h0) for the artificial-stress factor f_ab = W_ab / W(dx)
    damping: float  # c_d = xi sqrt(E/(rho h^2)) [1/s]
    diffusion: float  # stress diffusion coefficient zeta (0 = off)
    k0_tensor: wp.mat33  # P + K0 (I - P), P = g g^T/|g|^2: geostatic stress per unit vertical stress
    gravity: wp.vec3
    geo_gravity: wp.vec3  # gravity times the buoyant fraction: the geostatic gradient of the (effective) stress is rho_s0 geo_gravity
    h0: float
    law: SoilLaw


@wp.kernel
def soil_rates_and_stress(
    space: Space,
    plates: Plates,
    soil: SoilParams,
    grid: wp.uint64,
    walls: Walls,
    dt_arr: wp.array(dtype=wp.float32),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    h: wp.array(dtype=float),
    sigma: wp.array(dtype=wp.mat33),
    eps_p: wp.array(dtype=float),
    sigma_diff: wp.array(dtype=wp.mat33),
    drho_out: wp.array(dtype=float),
    sigma_out: wp.array(dtype=wp.mat33),
    eps_p_out: wp.array(dtype=float),
    art_out: wp.array(dtype=wp.mat33),
):
    """Velocity gradient, density rate and the new stress, at x^(n+1) with v^(n+1/2):

        L_a = sum_b V_b (v_b - v_a) (x) grad_a W_ab  (+ walls with their ghost velocity)
        eps_dot = (L + L^T)/2,  omega = (L - L^T)/2                       (paper eq. 7)
        drho_a/dt = sum_b m_b v_ab . grad_a W_ab  (+ walls: rho0 V_w (v_a - u_w))    (eq. 4)
        sigma^(n+1) = return_map(sigma^n + dt (Jaumann rate + D_sigma))   (kernels_constitutive)

    (D_sigma: the stress diffusion rate from the last momentum pass, see soil_momentum)

    and the artificial stress R_a of Monaghan (2000): in the principal frame
    R_i = -eps sigma_i / rho^2 for tensile principal stresses sigma_i > 0, else 0.
    Each thread writes only its own particle, neighbours' stress is not read.
    """
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid, tid)
    xi = x[i]
    vi = v[i]
    hi = h[i]
    m = soil.mass
    L = wp.mat33(0.0)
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
            gw = kernel_f(space, wp.sqrt(r2), hab) * d
            L += (m / rho[j]) * wp.outer(v[j] - vi, gw)
            dr += m * wp.dot(vi - v[j], gw)
        if walls_near(walls, q):
            for w in wp.hash_grid_query(walls.grid, q, space.radius):
                d = q - walls.position[w]
                r2 = wp.dot(d, d)
                hab = 0.5 * (hi + soil.h0)
                if not wall_in_reach(plates, walls.side[w], xi, walls.position[w], r2, hab):
                    continue
                gw = kernel_f(space, wp.sqrt(r2), hab) * d
                L += walls.volume * wp.outer(walls.ghost_velocity[w] - vi, gw)
                dr += soil.rho0 * walls.volume * wp.dot(vi - walls.velocity[w], gw)
    eps_dot = 0.5 * (L + wp.transpose(L))
    omega = 0.5 * (L - wp.transpose(L))
    dt = float(dt_arr[0])
    trial = jaumann_elastic_trial(sigma[i], eps_dot, omega, dt, soil.law) + dt * sigma_diff[i]
    s_new = return_map(trial, soil.law)
    sigma_out[i] = s_new
    eps_p_out[i] = eps_p[i] + plastic_increment(trial, s_new, soil.law)
    drho_out[i] = dr
    if soil.art_eps > 0.0:
        # principal stresses and directions: s_new = Q diag(l) Q^T
        Q = wp.mat33(0.0)
        lam = wp.vec3(0.0)
        wp.eig3(s_new, Q, lam)
        r = wp.vec3(0.0)
        inv_r2 = 1.0 / (rho[i] * rho[i])
        for k in range(3):
            if lam[k] > 0.0:
                r[k] = -soil.art_eps * lam[k] * inv_r2
        art_out[i] = Q * wp.diag(r) * wp.transpose(Q)


@wp.kernel
def soil_density_update(
    dt_arr: wp.array(dtype=wp.float32),
    rho: wp.array(dtype=float),
    drho: wp.array(dtype=float),
    rho_out: wp.array(dtype=float),
):
    """rho^(n+1) = rho^n + dt drho/dt (after the rates pass, so that pass reads one rho)."""
    i = wp.tid()
    rho_out[i] = rho[i] + float(dt_arr[0]) * drho[i]


@wp.kernel
def soil_wall_ghosts(
    space: Space,
    plates: Plates,
    soil: SoilParams,
    grid: wp.uint64,
    wall_position: wp.array(dtype=wp.vec3),
    wall_normal: wp.array(dtype=wp.vec3),
    wall_mirror: wp.array(dtype=wp.mat33),
    wall_side: wp.array(dtype=wp.int32),
    wall_slip: wp.array(dtype=wp.int32),
    wall_velocity: wp.array(dtype=wp.vec3),
    x: wp.array(dtype=wp.vec3),
    v: wp.array(dtype=wp.vec3),
    rho: wp.array(dtype=float),
    h: wp.array(dtype=float),
    sigma: wp.array(dtype=wp.mat33),
    ghost_sigma: wp.array(dtype=wp.mat33),
    ghost_v: wp.array(dtype=wp.vec3),
    ghost_rho: wp.array(dtype=float),
):
    """Ghost stress, velocity and density of each wall particle from the soil it serves.

    The fluid rule of Adami et al. (2012) applied to the stress tensor:

        sigma~_w = sum_s sigma_s W_ws / sum W,   p_g = (g . sum_s rho_s x_ws W_ws) / sum W
        no-slip (rough):  sigma_w = sigma~_w - p_g K
        free-slip:        sigma_w = M sigma~_w M^T - p_g K,  M the ghost's reflection:
                          I - 2 n n^T behind a face, across both faces behind a box
                          corner (the wall carries no shear)
        v_w as for water (2 u_w - v~ or the normal mirror), rho_w = Shepard average,
        K = P + K0 (I - P) the geostatic stress per unit vertical stress (K = I for a fluid).

    The p_g K term continues a geostatic stress exactly across a floor, in both
    its vertical and its horizontal component (an isotropic p_g I, as for
    water, made the floor ghosts' sigma_xx (1 - K0) rho g dx too compressive,
    and stress diffusion then spread that into the whole column).
    """
    w = wp.tid()
    xw = wall_position[w]
    tag = wall_side[w]
    sw = float(0.0)
    ss = wp.mat33(0.0)
    sr = wp.vec3(0.0)
    sv = wp.vec3(0.0)
    srho = float(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xw, img)
        if not image_valid(shift):
            continue
        q = xw + shift
        for f in wp.hash_grid_query(grid, q, space.radius):
            d = q - x[f]
            r = wp.length(d)
            hab = 0.5 * (soil.h0 + h[f])
            if r < 2.0 * hab:
                if not plate_side_sees(plates, tag, x[f]):
                    continue
                wgt = kernel_w(space, r, hab)
                sw += wgt
                ss += wgt * sigma[f]
                sr += (rho[f] * wgt) * d
                sv += v[f] * wgt
                srho += rho[f] * wgt
    uw = wall_velocity[w]
    eye = wp.identity(n=3, dtype=float)
    sg = wp.mat33(0.0)
    vt = uw
    rg = soil.rho0
    n = wall_normal[w]
    if sw > 0.0:
        vt = sv / sw
        rg = srho / sw
        sg = ss / sw
        if wall_slip[w] != 0:
            M = wall_mirror[w]
            sg = M * sg * wp.transpose(M)
        sg = sg - (wp.dot(soil.geo_gravity, sr) / sw) * soil.k0_tensor
    vg = 2.0 * uw - vt
    if wall_slip[w] != 0:
        vg = vt + (2.0 * wp.dot(uw - vt, n)) * n
    ghost_sigma[w] = sg
    ghost_v[w] = vg
    ghost_rho[w] = rg


def make_soil_momentum(dim3: bool, diffusion: bool = True):
    """soil_momentum specialised at compile time. dim3 = False drops the z parts of the stress
    diffusion's gradient correction (G2, gz), zero in 2-D, from the code, so the 2-D kernel spills fewer
    registers on a GPU (sm_90: 32 against 200 bytes). diffusion = False drops the stress diffusion
    (zeta = 0, as in the piping scenes): its five 3x3 sums no longer hold registers where it is off at
    run time (benchmarks/registers.py). The arithmetic of what remains is unchanged."""
    name = "soil_momentum" + ("_3d" if dim3 else "") + ("" if diffusion else "_plain")

    @wp.kernel(name=name)
    def _soil_momentum(
        space: Space,
        plates: Plates,
        soil: SoilParams,
        grid: wp.uint64,
        walls: Walls,
        damping_on: wp.array(dtype=float),
        x: wp.array(dtype=wp.vec3),
        v: wp.array(dtype=wp.vec3),
        rho: wp.array(dtype=float),
        h: wp.array(dtype=float),
        sigma: wp.array(dtype=wp.mat33),
        art: wp.array(dtype=wp.mat33),
        gx: wp.array(dtype=wp.mat33),
        gy: wp.array(dtype=wp.mat33),
        gz: wp.array(dtype=wp.mat33),
        acc_out: wp.array(dtype=wp.vec3),
        sigma_diff_out: wp.array(dtype=wp.mat33),
        gx_out: wp.array(dtype=wp.mat33),
        gy_out: wp.array(dtype=wp.mat33),
        gz_out: wp.array(dtype=wp.mat33),
    ):
        """Momentum of soil (paper eq. 6, tension-positive):

          dv_a/dt = sum_b m_b (sigma_a/rho_a^2 + sigma_b/rho_b^2 - Pi_ab I + f_ab^n (R_a + R_b)) grad_a W_ab
                    + g - c_d v_a

        Pi_ab: Monaghan artificial viscosity (as for water, with the p-wave speed);
        f_ab = W_ab / W(dx, h) and R the artificial stress (Monaghan 2000; Gray,
        Monaghan & Swift 2001); c_d = xi sqrt(E/(rho h^2)) the local damping of the
        geostatic stage (Bui & Fukagawa 2013), on while damping_on[0] = 1. Wall
        neighbours carry the ghost stress, density and velocity (m_w = rho_w V_w).

        Stress diffusion (optional, zeta > 0), the delta-SPH operator of Antuono et
        al. (2010) applied to the stress, with the geostatic difference removed as
        Fourtakas et al. (2019) do for density:

          D_sigma,a = zeta h_ab c0 sum_b 2 [dtau_ab - (G_a + G_b).x_ab / 2] x_ab.grad W/(r^2 + eta^2) V_b,
          dtau_ab = (sigma_a - sigma_b) + rho_a (g.x_ab) K,   K = P + K0 (I - P),
          G_a = L_a^-1 sum_b V_b (-dtau_ab) grad_a W_ab,  L_a = -sum_b V_b x_ab (x) grad_a W_ab

        (G: renormalised gradient of sigma - sigma_geostatic, written to g*_out and read,
        one step later, from g*). The bracket vanishes for a geostatic field and, with
        the gradient term, for any linear or quadratic stress field, so the operator
        is of order h^3 grad^4 on smooth fields: it leaves the (non-geostatic)
        equilibrium of a seepage problem alone, where the first-order form of Molteni &
        Colagrossi (2009), zeta h c0 lap(sigma), relaxes it and the soil creeps
        (measured: docs/THEORY.md section 8). It still damps the odd-even
        (checkerboard) stress mode in full, whose SPH gradient is zero. Written here,
        where neighbour stresses are read, and applied in the next rates pass. Wall
        ghosts take part (their stress continues the field); where the support is
        truncated (Shepard sum < 0.95, a free surface) the term is left out: there the
        one-sided sum acts as a first derivative and drifts the lateral stress, which no
        force restores. Near a pile tip it made the soil creep (~2 mm/s): the piping scenes
        set zeta = 0 (benchmarks/RESULTS.md, 2026-12-15).
        """
        tid = wp.tid()
        i = wp.hash_grid_point_id(grid, tid)
        xi = x[i]
        vi = v[i]
        rhoi = rho[i]
        hi = h[i]
        si = sigma[i] * (1.0 / (rhoi * rhoi))
        ri = art[i]
        m = soil.mass
        use_art = soil.art_eps > 0.0
        a = wp.vec3(0.0)
        sd = wp.mat33(0.0)
        shep = (m / rhoi) * kernel_w(space, 0.0, hi)  # the particle's own share
        zeta = soil.diffusion * soil.c0
        sig_a = sigma[i]
        G0 = wp.mat33(0.0)
        G1 = wp.mat33(0.0)
        G2 = wp.mat33(0.0)
        Lm = wp.mat33(0.0)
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
                r = wp.sqrt(r2)
                gw = kernel_f(space, r, hab) * d
                T = si + sigma[j] * (1.0 / (rhoj * rhoj))
                vab = vi - v[j]
                vr = wp.dot(vab, d)
                if vr < 0.0 and soil.alpha > 0.0:
                    mu_ab = hab * vr / (r2 + 0.01 * hab * hab)
                    T = T + (soil.alpha * soil.c0 * mu_ab / (0.5 * (rhoi + rhoj))) * wp.identity(n=3, dtype=float)
                if use_art:
                    fab = wp.pow(kernel_w(space, r, hab) * soil.inv_w_dx, soil.art_n)
                    T = T + fab * (ri + art[j])
                a += m * (T * gw)
                if wp.static(diffusion):  # dropped from the code of the _plain variants
                    if zeta > 0.0:
                        xgw = wp.dot(d, gw) / (r2 + 0.01 * hab * hab)
                        geo = (rhoi * wp.dot(soil.geo_gravity, d)) * soil.k0_tensor
                        dtau = sig_a - sigma[j] + geo
                        corr = 0.5 * ((gx[i] + gx[j]) * d[0] + (gy[i] + gy[j]) * d[1])
                        if wp.static(dim3):
                            corr += 0.5 * (gz[i] + gz[j]) * d[2]
                        vb = m / rhoj
                        sd += (zeta * hab * 2.0 * xgw * vb) * (dtau - corr)
                        shep += vb * kernel_w(space, r, hab)
                        G0 -= (vb * gw[0]) * dtau
                        G1 -= (vb * gw[1]) * dtau
                        if wp.static(dim3):
                            G2 -= (vb * gw[2]) * dtau
                        Lm -= vb * wp.outer(d, gw)
            if walls_near(walls, q):
                for w in wp.hash_grid_query(walls.grid, q, space.radius):
                    d = q - walls.position[w]
                    r2 = wp.dot(d, d)
                    hab = 0.5 * (hi + soil.h0)
                    if not wall_in_reach(plates, walls.side[w], xi, walls.position[w], r2, hab):
                        continue
                    rhow = walls.density[w]
                    gw = kernel_f(space, wp.sqrt(r2), hab) * d
                    T = si + walls.stress[w] * (1.0 / (rhow * rhow))
                    vab = vi - walls.ghost_velocity[w]
                    vr = wp.dot(vab, d)
                    if vr < 0.0 and soil.alpha > 0.0:
                        mu_ab = hab * vr / (r2 + 0.01 * hab * hab)
                        T = T + (soil.alpha * soil.c0 * mu_ab / (0.5 * (rhoi + rhow))) * wp.identity(n=3, dtype=float)
                    a += (rhow * walls.volume) * (T * gw)
                    if wp.static(diffusion):  # dropped from the code of the _plain variants
                        if zeta > 0.0:
                            r = wp.sqrt(r2)
                            xgw = wp.dot(d, gw) / (r2 + 0.01 * hab * hab)
                            geo = (rhoi * wp.dot(soil.geo_gravity, d)) * soil.k0_tensor
                            dtau = sig_a - walls.stress[w] + geo
                            corr = gx[i] * d[0] + gy[i] * d[1]  # a ghost carries the particle's gradient
                            if wp.static(dim3):
                                corr += gz[i] * d[2]
                            vw = walls.volume
                            sd += (zeta * hab * 2.0 * xgw * vw) * (dtau - corr)
                            shep += vw * kernel_w(space, r, hab)
                            G0 -= (vw * gw[0]) * dtau
                            G1 -= (vw * gw[1]) * dtau
                            if wp.static(dim3):
                                G2 -= (vw * gw[2]) * dtau
                            Lm -= vw * wp.outer(d, gw)
        acc_out[i] = a + soil.gravity - (soil.damping * damping_on[0]) * vi
        if shep < 0.95:
            sd = wp.mat33(0.0)  # truncated support (free surface): the one-sided sum would bias sigma
        sigma_diff_out[i] = sd
        if wp.static(diffusion):  # dropped from the code of the _plain variants
            if zeta > 0.0:
                if space.dim == 2:
                    Lm[2, 2] = 1.0
                inv = wp.identity(n=3, dtype=float)
                if wp.abs(wp.determinant(Lm)) > 1.0e-3:
                    inv = wp.inverse(Lm)
                # G_k = sum_l (L^-1)_lk G_l: grad_k of tau from the renormalised kernel gradient L^-1 grad W
                gx_out[i] = inv[0, 0] * G0 + inv[1, 0] * G1 + inv[2, 0] * G2
                gy_out[i] = inv[0, 1] * G0 + inv[1, 1] * G1 + inv[2, 1] * G2
                if space.dim == 3:  # (in 2-D the z gradient stays zero and is not read)
                    gz_out[i] = inv[0, 2] * G0 + inv[1, 2] * G1 + inv[2, 2] * G2

    return _soil_momentum


soil_momentum = make_soil_momentum(False)
soil_momentum_3d = make_soil_momentum(True)
soil_momentum_plain = make_soil_momentum(False, diffusion=False)
soil_momentum_3d_plain = make_soil_momentum(True, diffusion=False)
