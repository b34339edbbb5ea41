"""Soil constitutive law: linear elasticity + perfectly plastic Drucker-Prager (``@wp.func``).

Convention: stress is tension-positive (sigma = -p I for a fluid), strain rate
eps_dot = (grad v + grad v^T)/2, spin omega = (grad v - grad v^T)/2.

Stress update per step (Bui, Fukagawa, Sako & Ohno 2008, eqs. 19-29), explicit:

1. Jaumann (objective) rate: sigma_dot = sigma omega^T + omega sigma^T... written
   sigma_dot = omega sigma - sigma omega + 2 G e_dot + K tr(eps_dot) I, with
   e_dot the deviatoric strain rate; trial sigma* = sigma + dt sigma_dot.
2. Drucker-Prager yield f = sqrt(J2) + alpha_phi I1 - k_c (I1 = tr sigma,
   J2 = s:s/2), matched to Mohr-Coulomb in plane strain:
       alpha_phi = tan(phi)/sqrt(9 + 12 tan^2 phi),  k_c = 3 c/sqrt(9 + 12 tan^2 phi).
   Non-associated plastic potential g = sqrt(J2) + alpha_psi I1 (alpha_psi from
   the dilatancy angle psi by the same formula). If f(sigma*) > 0 the return is
       dlambda = f*/(G + 9 K alpha_phi alpha_psi),
       s = s* (1 - G dlambda/sqrt(J2*)),  I1 = I1* - 9 K alpha_psi dlambda,
   which lands exactly on f = 0 (closed form for the cone); if the deviator
   would change sign the stress returns to the apex (s = 0, I1 = k_c/alpha_phi).
3. Tension cut-off (Bui et al. 2008, eq. 29): if I1 > k_c/alpha_phi, the
   hydrostatic part is moved to the apex: sigma_ii -= (I1 - k_c/alpha_phi)/3.

Law codes: 0 = linear elastic, 1 = elastic-perfectly plastic Drucker-Prager.
"""

from __future__ import annotations

import math

import warp as wp

wp.set_module_options({"enable_backward": False})

LAW_ELASTIC = 0
LAW_DRUCKER_PRAGER = 1


def drucker_prager_constants(cohesion: float, friction_deg: float, dilatancy_deg: float):
    """(alpha_phi, k_c, alpha_psi) of the plane-strain Mohr-Coulomb match (Bui et al. 2008, eq. 23)."""
    tp = math.tan(math.radians(friction_deg))
    tq = math.tan(math.radians(dilatancy_deg))
    alpha_phi = tp / math.sqrt(9.0 + 12.0 * tp * tp)
    k_c = 3.0 * cohesion / math.sqrt(9.0 + 12.0 * tp * tp)
    alpha_psi = tq / math.sqrt(9.0 + 12.0 * tq * tq)
    return alpha_phi, k_c, alpha_psi


@wp.struct
class SoilLaw:
    """Host-precomputed constants of the constitutive law."""

    law: int  # LAW_ELASTIC or LAW_DRUCKER_PRAGER
    bulk: float  # K = E / (3 (1 - 2 nu)) [Pa]
    shear: float  # G = E / (2 (1 + nu)) [Pa]
    alpha_phi: float
    k_c: float  # [Pa]
    alpha_psi: float
    tension_cutoff: int  # 1: apply the cut-off


@wp.func
def deviator(s: wp.mat33) -> wp.mat33:
    """s - tr(s)/3 I."""
    return s - (wp.trace(s) / 3.0) * wp.identity(n=3, dtype=float)


@wp.func
def jaumann_elastic_trial(sigma: wp.mat33, eps_dot: wp.mat33, omega: wp.mat33, dt: float, law: SoilLaw) -> wp.mat33:
    """sigma* = sigma + dt [omega sigma - sigma omega + 2 G dev(eps_dot) + K tr(eps_dot) I]."""
    rate = omega * sigma - sigma * omega + (2.0 * law.shear) * deviator(eps_dot)
    rate = rate + (law.bulk * wp.trace(eps_dot)) * wp.identity(n=3, dtype=float)
    return sigma + dt * rate


@wp.func
def drucker_prager_return(sigma: wp.mat33, law: SoilLaw) -> wp.vec2:
    """Plastic multiplier dlambda and yield value f of a trial stress (returned as vec2).

    Used by :func:`stress_update`; exposed for tests.
    """
    i1 = wp.trace(sigma)
    s = deviator(sigma)
    j2 = 0.5 * wp.ddot(s, s)
    f = wp.sqrt(j2) + law.alpha_phi * i1 - law.k_c
    dl = float(0.0)
    if f > 0.0:
        dl = f / (law.shear + 9.0 * law.bulk * law.alpha_phi * law.alpha_psi)
    return wp.vec2(dl, f)


@wp.func
def return_map(trial: wp.mat33, law: SoilLaw) -> wp.mat33:
    """Drucker-Prager return of a trial stress, then the tension cut-off (module docstring)."""
    if law.law == 0:
        return trial
    eye = wp.identity(n=3, dtype=float)
    out = trial
    rl = drucker_prager_return(trial, law)
    dl = rl[0]
    if dl > 0.0:
        i1 = wp.trace(trial)
        s = deviator(trial)
        rj = wp.sqrt(0.5 * wp.ddot(s, s))
        scale = float(0.0)
        if rj > 0.0:
            scale = 1.0 - law.shear * dl / rj
        if scale > 0.0:
            out = scale * s + ((i1 - 9.0 * law.bulk * law.alpha_psi * dl) / 3.0) * eye
        else:
            # the deviator would reverse: return to the apex of the cone
            apex = float(0.0)
            if law.alpha_phi > 0.0:
                apex = law.k_c / law.alpha_phi
            out = (apex / 3.0) * eye
    if law.tension_cutoff != 0 and law.alpha_phi > 0.0:
        apex = law.k_c / law.alpha_phi
        i1n = wp.trace(out)
        if i1n > apex:
            out = out - ((i1n - apex) / 3.0) * eye
    return out


@wp.func
def stress_update(sigma: wp.mat33, eps_dot: wp.mat33, omega: wp.mat33, dt: float, law: SoilLaw) -> wp.mat33:
    """New stress after one step: elastic Jaumann trial, then the return map."""
    return return_map(jaumann_elastic_trial(sigma, eps_dot, omega, dt, law), law)


@wp.func
def plastic_increment(trial: wp.mat33, sigma_new: wp.mat33, law: SoilLaw) -> float:
    """Equivalent plastic strain increment sqrt(2/3 de_p:de_p) with
    de_p = C^-1 : (trial - sigma_new) (the stress the return removed)."""
    d = trial - sigma_new
    dev = deviator(d) * (1.0 / (2.0 * law.shear))
    vol = wp.trace(d) / (9.0 * law.bulk)
    dep = dev + vol * wp.identity(n=3, dtype=float)
    return wp.sqrt(2.0 / 3.0 * wp.ddot(dep, dep))
