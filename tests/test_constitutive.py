"""Constitutive law (Drucker-Prager, Bui et al. 2008): return mapping and objectivity.

Each check runs the @wp.func through a small kernel on the device fixture and
compares with a closed form written beside it.
"""

import math

import numpy as np
import pytest
import warp as wp

from warpsph import kernels_constitutive as kc


@wp.kernel
def _update(sig: wp.array(dtype=wp.mat33), ed: wp.array(dtype=wp.mat33), om: wp.array(dtype=wp.mat33), dt: float,
            law: kc.SoilLaw, steps: int, out: wp.array(dtype=wp.mat33), plastic: wp.array(dtype=float)):
    i = wp.tid()
    s = sig[i]
    ep = float(0.0)
    for _ in range(steps):
        trial = kc.jaumann_elastic_trial(s, ed[i], om[i], dt, law)
        s_new = kc.return_map(trial, law)
        ep += kc.plastic_increment(trial, s_new, law)
        s = s_new
    out[i] = s
    plastic[i] = ep


def _law(E=1e7, nu=0.3, c=0.0, phi=30.0, psi=0.0, law=kc.LAW_DRUCKER_PRAGER, cutoff=1):
    out = kc.SoilLaw()
    out.law = law
    out.bulk = E / (3 * (1 - 2 * nu))
    out.shear = E / (2 * (1 + nu))
    out.alpha_phi, out.k_c, out.alpha_psi = kc.drucker_prager_constants(c, phi, psi)
    out.tension_cutoff = cutoff
    return out


def _run(device, sig, ed, om, dt, law, steps=1):
    n = len(sig)
    arr = lambda a: wp.array(np.asarray(a, np.float32).reshape(n, 3, 3), dtype=wp.mat33, device=device)
    out = wp.zeros(n, dtype=wp.mat33, device=device)
    pl = wp.zeros(n, dtype=float, device=device)
    wp.launch(_update, dim=n, inputs=[arr(sig), arr(ed), arr(om), dt, law, steps], outputs=[out, pl], device=device)
    return out.numpy().astype(np.float64), pl.numpy()


def _yield(s, law):
    i1 = np.trace(s, axis1=1, axis2=2)
    dev = s - i1[:, None, None] / 3 * np.eye(3)
    return np.sqrt(0.5 * np.einsum("nij,nij->n", dev, dev)) + law.alpha_phi * i1 - law.k_c


def test_mohr_coulomb_match_constants():
    """alpha_phi = tan phi / sqrt(9 + 12 tan^2 phi), k_c = 3c / sqrt(...) (Bui et al. 2008, eq. 23)."""
    a, k, b = kc.drucker_prager_constants(10e3, 30.0, 10.0)
    t = math.tan(math.radians(30))
    assert a == pytest.approx(t / math.sqrt(9 + 12 * t * t), rel=1e-14)
    assert k == pytest.approx(3 * 10e3 / math.sqrt(9 + 12 * t * t), rel=1e-14)
    assert b == pytest.approx(math.tan(math.radians(10)) / math.sqrt(9 + 12 * math.tan(math.radians(10)) ** 2))


def test_small_strain_stays_elastic(device):
    """Inside the cone the update is Hooke: d sigma = dt (2G dev(eps_dot) + K tr(eps_dot) I)."""
    law = _law()
    rng = np.random.default_rng(1)
    n = 64
    sig = np.repeat((-1e5 * np.eye(3))[None], n, 0)  # 100 kPa isotropic compression, far inside the cone
    ed = rng.normal(0, 1e-4, (n, 3, 3))
    ed = 0.5 * (ed + ed.transpose(0, 2, 1))
    dt = 1e-3
    out, pl = _run(device, sig, ed, np.zeros_like(ed), dt, law)
    tr = np.trace(ed, axis1=1, axis2=2)
    ref = sig + dt * (2 * law.shear * (ed - tr[:, None, None] / 3 * np.eye(3)) + law.bulk * tr[:, None, None] * np.eye(3))
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-7 * 1e5 * 10)  # float32 on 1e5 Pa values
    assert np.all(pl == 0.0)


def test_return_lands_on_the_yield_surface(device):
    """After a large shear step: f(sigma) = 0 (to float32 round-off of |sigma|) and never > 0."""
    for c, psi in ((0.0, 0.0), (20e3, 0.0), (20e3, 10.0)):
        law = _law(c=c, psi=psi)
        rng = np.random.default_rng(2)
        n = 256
        sig = np.repeat((-5e4 * np.eye(3))[None], n, 0)
        ed = rng.normal(0, 1.0, (n, 3, 3))
        ed = 0.5 * (ed + ed.transpose(0, 2, 1))
        out, pl = _run(device, sig, ed, np.zeros_like(ed), 1e-2, law)
        f = _yield(out, law)
        scale = np.abs(out).max(axis=(1, 2)) + law.k_c
        assert np.all(f <= 1e-5 * scale), f.max()
        plastic = pl > 0
        assert plastic.sum() > n // 2  # most of these trial states were outside the cone
        assert np.all(np.abs(f[plastic]) <= 1e-5 * scale[plastic])


def test_return_follows_the_flow_rule(device):
    """Non-associated flow: the stress removed is dlambda C:(s/(2 sqrt J2) + alpha_psi I), i.e.
    its deviator is parallel to the trial deviator and its trace is 9 K alpha_psi dlambda."""
    law = _law(c=10e3, phi=35.0, psi=8.0, cutoff=0)
    sig = np.zeros((1, 3, 3))
    trial = np.array([[-1e5, 4e4, 0.0], [4e4, -3e4, 0.0], [0.0, 0.0, -5e4]])
    # reach the trial stress in one elastic step from zero: eps_dot = C^-1 trial / dt
    dt = 1.0
    tr = np.trace(trial)
    ed = (trial - tr / 3 * np.eye(3)) / (2 * law.shear) + tr / (9 * law.bulk) * np.eye(3)
    out, _ = _run(device, sig, ed[None], np.zeros((1, 3, 3)), dt, law)
    d = trial - out[0]
    s_t = trial - tr / 3 * np.eye(3)
    f_t = _yield(trial[None], law)[0]
    dl = f_t / (law.shear + 9 * law.bulk * law.alpha_phi * law.alpha_psi)
    ref = dl * (law.shear * s_t / math.sqrt(0.5 * np.sum(s_t * s_t)) + 3 * law.bulk * law.alpha_psi * np.eye(3))
    np.testing.assert_allclose(d, ref, rtol=2e-4, atol=2e-4 * np.abs(trial).max())


def test_tension_cutoff(device):
    """Cohesionless soil cannot carry tension: any trial with I1 > 0 ends at the apex, sigma = 0."""
    law = _law(c=0.0)
    sig = np.zeros((1, 3, 3))
    ed = (1e-3 * np.eye(3))[None]
    out, _ = _run(device, sig, ed, np.zeros((1, 3, 3)), 1.0, law)
    np.testing.assert_allclose(out[0], 0.0, atol=1e-6)


def test_rigid_rotation_is_objective(device):
    """A stressed body spun rigidly (eps_dot = 0, spin W): sigma(t) = R sigma0 R^T, invariants kept.

    Explicit Jaumann update over N steps of angle Omega dt: the deviator turns at
    2 Omega in stress space, so each forward step scales |s|^2 by 1 + (2 Omega dt)^2:
    J2 grows by at most 4 N (Omega dt)^2 = 6.3e-3 over a quarter turn at Omega dt = 1e-3.
    """
    law = _law(law=kc.LAW_ELASTIC)
    s0 = np.array([[-2e5, 3e4, 0.0], [3e4, -1e5, 0.0], [0.0, 0.0, -9e4]])
    omega_rate = 1.0  # rad/s
    dt = 1e-3
    steps = int(round((math.pi / 2) / (omega_rate * dt)))
    W = np.array([[0.0, -omega_rate, 0.0], [omega_rate, 0.0, 0.0], [0.0, 0.0, 0.0]])
    out, _ = _run(device, s0[None], np.zeros((1, 3, 3)), W[None], dt, law, steps=steps)
    th = omega_rate * dt * steps
    R = np.array([[math.cos(th), -math.sin(th), 0], [math.sin(th), math.cos(th), 0], [0, 0, 1]])
    ref = R @ s0 @ R.T
    tol = 2 * steps * (omega_rate * dt) ** 2 * np.abs(s0).max()
    np.testing.assert_allclose(out[0], ref, atol=tol)
    assert abs(np.trace(out[0]) - np.trace(s0)) < 1e-5 * abs(np.trace(s0))
    j2 = lambda s: 0.5 * np.sum((s - np.trace(s) / 3 * np.eye(3)) ** 2)
    assert abs(j2(out[0]) - j2(s0)) < 4 * steps * (omega_rate * dt) ** 2 * j2(s0)
