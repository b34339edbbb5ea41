"""Warp kernels of the water-air interface: the cross-phase sums of two fluid layers.

Each fluid layer runs its own passes (kernels_water) over its own particles; these add
what the other fluid contributes near their interface, in the volume form of Colagrossi &
Landrini (2003), which holds across a density jump (docs/THEORY.md section 11). Notation
as in kernels_water: a = this layer's particle, b = the other layer's, V_b = m_b/rho_b.
"""

from __future__ import annotations

import warp as wp

from .kernels_space import Plates, Space, image_shift, image_valid, kernel_f, pair_in_reach

wp.set_module_options({"enable_backward": False})


@wp.kernel
def interface_rate(
    space: Space,
    plates: Plates,
    grid_a: wp.uint64,
    x_a: wp.array(dtype=wp.vec3),
    v_a: wp.array(dtype=wp.vec3),
    rho_a: wp.array(dtype=float),
    h_a: wp.array(dtype=float),
    grid_b: wp.uint64,
    x_b: wp.array(dtype=wp.vec3),
    v_b: wp.array(dtype=wp.vec3),
    rho_b: wp.array(dtype=float),
    h_b: wp.array(dtype=float),
    m_b: wp.array(dtype=float),
    jump: float,
    drho_a: wp.array(dtype=float),
    n_out: wp.array(dtype=wp.vec3),
):
    """The other fluid's part of the continuity rate (Colagrossi & Landrini 2003, eq. 2.3):

        drho_a/dt += rho_a sum_b V_b (v_a - v_b) . grad_a W_ab

    (the water's own sum, m_b v_ab . grad W, is this form with rho_b = rho_a). Added in place.
    With surface tension (n_out not empty) the same sum gives the colour gradient at a, c = 0 in
    the water and 1 in the air (Morris 2000):

        n_a = sum_b V_b (c_b - c_a) grad_a W_ab = jump sum_(b in the other fluid) V_b grad_a W_ab

    (own-fluid neighbours have c_b = c_a), jump = c_b - c_a = +1 for the water, -1 for the air:
    n points from the water into the air, |n| ~ 1/(interface width) there and 0 away from it."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid_a, tid)
    xi = x_a[i]
    vi = v_a[i]
    hi = h_a[i]
    s = float(0.0)
    n = wp.vec3(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        for j in wp.hash_grid_query(grid_b, q, space.radius):
            d = q - x_b[j]
            r2 = wp.dot(d, d)
            hab = 0.5 * (hi + h_b[j])
            if not pair_in_reach(plates, q, x_b[j], r2, hab):
                continue
            gw = ((m_b[j] / rho_b[j]) * kernel_f(space, wp.sqrt(r2), hab)) * d  # V_b grad W
            s += wp.dot(vi - v_b[j], gw)
            n += gw
    drho_a[i] = drho_a[i] + rho_a[i] * s
    if n_out.shape[0] > 0:
        n_out[i] = jump * n


@wp.kernel
def interface_force(
    space: Space,
    plates: Plates,
    grid_a: wp.uint64,
    x_a: wp.array(dtype=wp.vec3),
    v_a: wp.array(dtype=wp.vec3),
    rho_a: wp.array(dtype=float),
    p_a: wp.array(dtype=float),
    h_a: wp.array(dtype=float),
    mu_a: float,
    grid_b: wp.uint64,
    x_b: wp.array(dtype=wp.vec3),
    v_b: wp.array(dtype=wp.vec3),
    rho_b: wp.array(dtype=float),
    p_b: wp.array(dtype=float),
    h_b: wp.array(dtype=float),
    m_b: wp.array(dtype=float),
    mu_b: float,
    n_a: wp.array(dtype=float),
    n_b: wp.array(dtype=float),
    acc_a: wp.array(dtype=wp.vec3),
    pore_grad_a: wp.array(dtype=wp.vec3),
):
    """The other fluid's pressure and viscous force on a (added in place):

        dv_a/dt += -(1/rho_a) sum_b V_b (n_a + n_b) p~_ab grad_a W_ab                 (Colagrossi & Landrini 2003)
                   + (1/rho_a) sum_b V_b 2 mu_ab x_ab.grad_a W_ab/(r^2+eta^2) v_ab  (Morris et al. 1997)

    p~_ab = (rho_b p_a + rho_a p_b)/(rho_a + rho_b) (Hu & Adams 2006): across a 1000:1 jump, the
    lighter phase's pressure, so the air does not feel the water's hydrostatic gradient within a
    kernel of the interface (docs/THEORY.md section 11). mu_ab = 2 mu_a mu_b/(mu_a + mu_b) (harmonic
    mean: the shear stress is continuous). m_a dv_a/dt from b is -V_a V_b (n_a + n_b) p~_ab grad_a W_ab,
    antisymmetric in a and b: the pair conserves momentum. n = 1 outside soil (2 p~_ab: the
    free-fluid form).

    In soil both fluids are pore fluids (docs/THEORY.md section 12): rho is the apparent density
    n rho_f, and in a scene with soil (pore_grad_a not empty) the pairs also carry the other fluid's
    part of the two porosity sums of water_momentum,

        dv_a/dt += (p_a/rho_a) sum_b V_b (n_b - n_a) grad_a W_ab,   G^p_a += sum_b V_b (p_a + p_b) grad_a W_ab.

    The pair's (n_a + n_b) makes the two pressure sums together -(2 n_a p/rho_a) sum_b V_b grad_a W_ab
    for a uniform p: no force where n varies and p does not, as in the fluids' own sums (with
    2 n_b p_b or 2 n_a p_a instead, a spurious -/+ p grad n remained, the soil lattice's porosity
    ripple acting on the light air). The second sum is its reaction on the soil
    (kernels_coupling.soil_coupling's buoyancy, a sum over fluid-fluid-soil triples, is the exact
    reaction for any symmetric set of pairs, these both ways included: docs/THEORY.md section 12), so
    the soil sees the whole pore-pressure gradient at a water-air interface in the pores, not the
    one-sided sum of a's own fluid (2 p_a/h too large there), and momentum stays exact."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid_a, tid)
    xi = x_a[i]
    vi = v_a[i]
    hi = h_a[i]
    pi = p_a[i]
    ni = n_a[i]
    rhoi = rho_a[i]
    coupled = pore_grad_a.shape[0] > 0
    gp = wp.vec3(0.0)
    mu = float(0.0)
    if mu_a + mu_b > 0.0:
        mu = 2.0 * mu_a * mu_b / (mu_a + mu_b)
    a = wp.vec3(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        for j in wp.hash_grid_query(grid_b, q, space.radius):
            d = q - x_b[j]
            r2 = wp.dot(d, d)
            hab = 0.5 * (hi + h_b[j])
            if not pair_in_reach(plates, q, x_b[j], r2, hab):
                continue
            f = kernel_f(space, wp.sqrt(r2), hab)
            rj = rho_b[j]
            vol = m_b[j] / rj
            pj = p_b[j]
            pab = (rj * pi + rhoi * pj) / (rhoi + rj)  # Hu & Adams (2006): the lighter phase's pressure
            xgw = r2 * f / (r2 + 0.01 * hab * hab)
            a += (-vol * (ni + n_b[j]) * pab * f) * d + (vol * 2.0 * mu * xgw) * (vi - v_b[j])
            if coupled:
                gp += (vol * (pi + pj) * f) * d
                a += (pi * vol * (n_b[j] - ni) * f) * d
    acc_a[i] = acc_a[i] + a / rho_a[i]
    if coupled:
        pore_grad_a[i] = pore_grad_a[i] + gp


@wp.func
def _unit_if_reliable(n: wp.vec3, threshold: float) -> wp.vec3:
    """n/|n| where |n| >= threshold, else the zero vector (Morris 2000: unreliable normals dropped)."""
    ln = wp.length(n)
    if ln < threshold:
        return wp.vec3(0.0)
    return n / ln


@wp.func
def _curvature_sums(space: Space, plates: Plates, q: wp.vec3, hi: float, nha: wp.vec3, grid: wp.uint64,
                    x: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float), h: wp.array(dtype=float),
                    m: wp.array(dtype=float), nrm: wp.array(dtype=wp.vec3), threshold: float) -> wp.vec2:
    """(sum V_b (n^_b - n^_a).grad W, sum V_b r^2 F) over one layer's neighbours with reliable normals."""
    num = float(0.0)
    den = float(0.0)
    for j in wp.hash_grid_query(grid, q, space.radius):
        d = q - x[j]
        r2 = wp.dot(d, d)
        hab = 0.5 * (hi + h[j])
        if not pair_in_reach(plates, q, x[j], r2, hab):
            continue
        nhb = _unit_if_reliable(nrm[j], threshold)
        if wp.length_sq(nhb) == 0.0:
            continue
        vf = m[j] / rho[j] * kernel_f(space, wp.sqrt(r2), hab)
        num += vf * wp.dot(nhb - nha, d)
        den += vf * r2
    return wp.vec2(num, den)


@wp.kernel
def surface_tension(
    space: Space,
    plates: Plates,
    sigma: float,
    grid_a: wp.uint64,
    x_a: wp.array(dtype=wp.vec3),
    rho_a: wp.array(dtype=float),
    h_a: wp.array(dtype=float),
    m_a: wp.array(dtype=float),
    n_a: wp.array(dtype=wp.vec3),
    grid_b: wp.uint64,
    x_b: wp.array(dtype=wp.vec3),
    rho_b: wp.array(dtype=float),
    h_b: wp.array(dtype=float),
    m_b: wp.array(dtype=float),
    n_b: wp.array(dtype=wp.vec3),
    acc_a: wp.array(dtype=wp.vec3),
):
    """Continuum surface force (Brackbill, Kothe & Zemach 1992; SPH form of Morris 2000), added in place:

        dv_a/dt += (sigma/rho_a) kappa_a n_a,   kappa_a = -div(n^)_a,
        div(n^)_a = d sum_b V_b (n^_b - n^_a).grad_a W_ab / (-sum_b V_b r_ab^2 F_ab)

    over both fluids' neighbours whose normal is reliable (|n| >= 0.01/h; n^ = n/|n|), the sum in
    the denominator renormalising the divergence over that truncated set (it is -d for a whole
    support). Only particles with a reliable normal feel the force. It concentrates on the
    interface the pressure jump sigma kappa of Young-Laplace (into the air for a bubble)."""
    tid = wp.tid()
    i = wp.hash_grid_point_id(grid_a, tid)
    hi = h_a[i]
    threshold = 0.01 / hi
    nha = _unit_if_reliable(n_a[i], threshold)
    if wp.length_sq(nha) == 0.0:
        return
    xi = x_a[i]
    s = wp.vec2(0.0)
    for img in range(space.image_count):
        shift = image_shift(space, xi, img)
        if not image_valid(shift):
            continue
        q = xi + shift
        s += _curvature_sums(space, plates, q, hi, nha, grid_a, x_a, rho_a, h_a, m_a, n_a, threshold)
        s += _curvature_sums(space, plates, q, hi, nha, grid_b, x_b, rho_b, h_b, m_b, n_b, threshold)
    if s[1] >= 0.0:
        return
    div = float(space.dim) * s[0] / (-s[1])
    acc_a[i] = acc_a[i] + (-sigma * div / rho_a[i]) * n_a[i]
