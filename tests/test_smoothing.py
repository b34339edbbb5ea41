"""The cubic B-spline smoothing function (warpsph/smoothing.py) against its definition.

Reference (Monaghan & Lattanzio 1985; the source paper's eq. 3), S = r/h:

    W(r, h) = C_d / h^d * f(S),  f = 2/3 - S^2 + S^3/2   (0 <= S < 1)
                                   = (2 - S)^3 / 6        (1 <= S < 2)
                                   = 0                    (S >= 2)
    C_1 = 1, C_2 = 15/(7 pi), C_3 = 3/(2 pi);   F = (1/r) dW/dr.

Every check runs on both implementations: the NumPy one (``cubic_w_np``,
``cubic_f_np``, float64) and the ``@wp.func`` one (``cubic_w``, ``cubic_f``,
float32) through the small kernel below, on every device. Tolerances are in
units of the kernel's scale C_d/h^d (for W), C_d/h^(d+1) (for dW/dr) and
C_d/h^(d+2) (for F); float32 evaluation adds at most ~10 ulp of f's terms
(|f| <= 2/3, |dF| <= 2), i.e. ROUND_WP = 2e-6 in those units; float64 adds
ROUND_NP = 1e-12.
"""

import math

import numpy as np
import pytest
import warp as wp
from scipy import integrate

from warpsph.smoothing import SUPPORT, cubic_f, cubic_f_np, cubic_norm, cubic_w, cubic_w_np

wp.set_module_options({"enable_backward": False})

ROUND_NP = 1e-12
ROUND_WP = 2e-6
IMPLS = ["numpy"] + ["warp-cpu"] + (["warp-cuda:0"] if wp.is_cuda_available() else [])
DIMS = [1, 2, 3]
SOLID_ANGLE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}  # |S^(d-1)|: dV = omega_d r^(d-1) dr


@wp.kernel
def eval_cubic(r: wp.array(dtype=float), h: float, norm: float, dim: int,
               w: wp.array(dtype=float), f: wp.array(dtype=float)):
    i = wp.tid()
    w[i] = cubic_w(r[i], h, norm, dim)
    f[i] = cubic_f(r[i], h, norm, dim)


def evaluate(impl: str, r, h: float, dim: int):
    """(W, F) at distances r (any shape) as float64 arrays, with the chosen implementation."""
    r = np.asarray(r, dtype=np.float64)
    if impl == "numpy":
        return cubic_w_np(r, h, dim), cubic_f_np(r, h, dim)
    device = impl.split("-", 1)[1]
    ra = wp.array(r.ravel().astype(np.float32), dtype=float, device=device)
    w = wp.zeros(ra.shape[0], dtype=float, device=device)
    f = wp.zeros(ra.shape[0], dtype=float, device=device)
    wp.launch(eval_cubic, dim=ra.shape[0], inputs=[ra, float(h), cubic_norm(dim), dim], outputs=[w, f],
              device=device)
    return w.numpy().astype(np.float64).reshape(r.shape), f.numpy().astype(np.float64).reshape(r.shape)


def rounding(impl: str) -> float:
    return ROUND_NP if impl == "numpy" else ROUND_WP


def symmetric_lattice(h: float, m: int, dim: int):
    """Lattice points k*dx, dx = h/m, |k| <= 2m + 1 (covers the support 2h), as (coords list, r, dx)."""
    dx = h / m
    k = np.arange(-2 * m - 1, 2 * m + 2) * dx
    coords = np.meshgrid(*([k] * dim), indexing="ij")
    r = np.sqrt(sum(c**2 for c in coords))
    return coords, r, dx


def gauss_radial(h: float, dim: int, n: int = 8):
    """Gauss-Legendre nodes and weights (dV = omega_d r^(d-1) dr included) on [0, h] and [h, 2h].

    On each piece W r^(d-1) and r^2 F r^(d-1) are polynomials of degree <= 5,
    which an n-point rule integrates exactly for 2n - 1 >= 5: the only error is rounding.
    """
    x, wq = np.polynomial.legendre.leggauss(n)
    nodes, weights = [], []
    for a, b in ((0.0, h), (h, 2.0 * h)):
        r = 0.5 * (b - a) * x + 0.5 * (b + a)
        nodes.append(r)
        weights.append(0.5 * (b - a) * wq * SOLID_ANGLE[dim] * r ** (dim - 1))
    return np.concatenate(nodes), np.concatenate(weights)


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("impl", IMPLS[1:])
def test_warp_matches_numpy(impl, dim):
    """The @wp.func and NumPy versions agree pointwise on [0, 3h], joints included.

    Reference: the NumPy float64 formula; tolerance: float32 rounding ROUND_WP in
    kernel units (measured: <= 1.8e-7 for W, <= 6.3e-7 for F).
    """
    for h in (0.013, 1.0, 1.7):
        c = cubic_norm(dim)
        r = np.concatenate([np.linspace(0.0, 3.0 * h, 3001), h * np.array([1.0, 2.0, 1 - 1e-6, 1 + 1e-6])])
        r = r.astype(np.float32).astype(np.float64)  # the values the kernel sees
        w, f = evaluate(impl, r, h, dim)
        np.testing.assert_allclose(w, cubic_w_np(r, h, dim), rtol=0, atol=ROUND_WP * c / h**dim)
        np.testing.assert_allclose(f, cubic_f_np(r, h, dim), rtol=0, atol=ROUND_WP * c / h ** (dim + 2))


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("impl", IMPLS)
def test_normalisation_radial(impl, dim):
    """int_{R^d} W dV = 1 (paper eq. 2) and int x_k dW/dx_k dV = -1.

    The moment follows by parts: int x_k d_k W dV = -int W dV = -1 (no sum over k;
    W vanishes at 2h). In radial form x_k d_k W averages to (1/d) r dW/dr = (1/d) r^2 F.
    Gauss-Legendre on the two polynomial pieces is exact (see gauss_radial), so
    the tolerance is rounding alone: ROUND_NP (float64) or ROUND_WP (float32 values).
    """
    h = 0.7
    r, wt = gauss_radial(h, dim)
    w, f = evaluate(impl, r, h, dim)
    tol = 4 * rounding(impl)
    assert abs(np.sum(wt * w) - 1.0) < tol
    assert abs(np.sum(wt * r**2 * f) / dim + 1.0) < tol


@pytest.mark.parametrize("dim", DIMS)
def test_normalisation_quad(dim):
    """The same two integrals with adaptive scipy.integrate.quad (NumPy version).

    quad's Gauss-Kronrod rule is exact on each polynomial piece when told the
    joint at r = h (``points=[h]``); its own error estimate is ~1e-15, and we
    require |integral - 1| < 1e-12.
    """
    h = 1.3
    om = SOLID_ANGLE[dim]
    val, err = integrate.quad(lambda r: om * r ** (dim - 1) * cubic_w_np(r, h, dim), 0.0, 2.0 * h, points=[h])
    assert err < 1e-12
    assert abs(val - 1.0) < 1e-12
    mom, err = integrate.quad(lambda r: om * r ** (dim + 1) * cubic_f_np(r, h, dim) / dim, 0.0, 2.0 * h,
                              points=[h])
    assert err < 1e-12
    assert abs(mom + 1.0) < 1e-12


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("impl", IMPLS)
def test_lattice_moments(impl, dim):
    """On a fine symmetric lattice (dx = h/10): sum W dV ~ 1, sum grad W dV = 0, sum x_k d_k W dV ~ -1.

    grad W = x F is odd, so over a lattice symmetric about the origin its sum is
    zero up to rounding (relative to sum |x F| dV). The other two sums are
    lattice quadratures of smooth compact functions (W is C^2, x_k^2 F is C^1);
    computed once at h/dx = 10 their errors are <= 2.1e-7 (W) and <= 2.7e-6
    (moment) for d = 1..3; we require 1e-5, plus float32 rounding for Warp.
    """
    h = 0.9
    coords, r, dx = symmetric_lattice(h, 10, dim)
    w, f = evaluate(impl, r, h, dim)
    dv = dx**dim
    tol = 1e-5 + 10 * rounding(impl)
    assert abs(np.sum(w) * dv - 1.0) < tol
    for k in range(dim):
        grad = coords[k] * f
        scale = np.sum(np.abs(grad)) * dv
        assert abs(np.sum(grad) * dv) < 1e-12 * scale
        assert abs(np.sum(coords[k] * grad) * dv + 1.0) < tol


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("impl", IMPLS)
def test_sign_and_compact_support(impl, dim):
    """W >= 0 everywhere, F < 0 (W decreasing) on 0 <= r < 2h, and W = F = 0 exactly for r >= 2h."""
    h = 0.05
    r_in = np.linspace(0.0, 2.0 * h * (1 - 1e-3), 2001)
    r_out = np.concatenate([[SUPPORT * h], np.linspace(2.0 * h * (1 + 1e-6), 10.0 * h, 500)])
    w, f = evaluate(impl, r_in, h, dim)
    assert np.all(w > 0.0)
    assert np.all(f < 0.0)
    w, f = evaluate(impl, r_out, h, dim)
    assert np.all(w == 0.0)
    assert np.all(f == 0.0)


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("impl", IMPLS)
def test_continuity_at_joints(impl, dim):
    """W and dW/dr = r F are continuous at S = 1 and S = 2, with the values of the formula.

    Reference values: f(1) = 1/6, f'(1) = -1/2, f(2) = f'(2) = 0, i.e.
    W(h) = C/(6 h^d), dW/dr(h) = -C/(2 h^(d+1)), W(2h) = dW/dr(2h) = 0.
    Evaluating at S = 1 +- eps and 2 +- eps (eps = 1e-4) the one-sided values
    differ from these by at most eps * max|f'| = eps * 2/3 (for W) and
    eps * max|f''| = 2 eps (for dW/dr), plus rounding. A wrong constant in one
    piece (a jump) would exceed that by orders of magnitude.
    """
    h, eps = 0.4, 1e-4
    c = cubic_norm(dim)
    tw = eps * 2.0 / 3.0 + rounding(impl)
    td = eps * 2.0 + rounding(impl)
    for s_joint, f_ref, df_ref in ((1.0, 1.0 / 6.0, -0.5), (2.0, 0.0, 0.0)):
        r = h * np.array([s_joint - eps, s_joint + eps])
        w, f = evaluate(impl, r, h, dim)
        w_units = w * h**dim / c
        dw_units = r * f * h ** (dim + 1) / c
        assert np.all(np.abs(w_units - f_ref) < tw), (s_joint, w_units)
        assert np.all(np.abs(dw_units - df_ref) < td), (s_joint, dw_units)


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("impl", IMPLS)
def test_gradient_is_finite_difference(impl, dim):
    """r F(r) equals the central difference (W(r + d) - W(r - d)) / (2 d) of W.

    In units C/h^(d+1): truncation error <= (d/h)^2/6 * max|f'''| = (d/h)^2/2
    (|f'''| <= 3; W is C^2 with a bounded third derivative, so this holds across
    the joints too), rounding error <= round(W) / (d/h).
    float64: d = 1e-4 h -> 5e-9 + 1e-8, tolerance 1e-7.
    float32 (Warp): d = 1e-2 h -> 5e-5 + 2e-4, tolerance 3e-4 (measured 5.4e-5;
    |dW/dr| reaches 2/3 in these units, so a wrong factor in F fails).
    """
    h = 0.2
    c = cubic_norm(dim)
    d, tol = (1e-4 * h, 1e-7) if impl == "numpy" else (1e-2 * h, 3e-4)
    r = np.linspace(0.0, 2.2 * h, 221)
    _, f = evaluate(impl, r, h, dim)
    wp_, _ = evaluate(impl, r + d, h, dim)
    wm, _ = evaluate(impl, np.abs(r - d), h, dim)  # W is even in x: W(-r) = W(|r|)
    fd = (wp_ - wm) / (2 * d)
    err = np.abs(r * f - fd) * h ** (dim + 1) / c
    assert err.max() < tol, err.max()


# Poisson summation: S(x) = sum_b dx^2 W(x - x_b) = sum_k What(2 pi k / dx) e^{2 pi i k.x/dx},
# What(0) = 1, so |S - 1| <= sum_{k != 0} |What(2 pi k/dx)|, What the 2-D (Hankel) Fourier
# transform of W. Computed once for h = 1.3 dx (|k|_inf <= 40; the tail beyond adds < 1e-6):
# bound = 1.234e-3, and at a lattice node x = x_a the sum is exactly
# sum_{k != 0} What = -5.32e-5 (direct sum: -5.3231e-5).
LATTICE_SUM_BOUND = 1.234e-3
LATTICE_SUM_AT_NODE = -5.3231e-5


@pytest.mark.parametrize("impl", IMPLS)
def test_lattice_sum_2d(impl):
    """sum_b dx^2 W(x_a - x_b) on a 2-D lattice with h = 1.3 dx (the solver's h_factor).

    At lattice nodes: equal to 1 + LATTICE_SUM_AT_NODE to 1e-8 (float64) or
    1e-6 (float32 terms, ~30 terms each rounded to 1e-7 relative). At 121
    points across the cell: |S - 1| <= LATTICE_SUM_BOUND (Poisson bound above)
    plus rounding; with C_2 wrong by even 0.2 % this fails.
    """
    dx = 0.01
    h = 1.3 * dx
    k = np.arange(-4, 5) * dx
    gx, gy = np.meshgrid(k, k, indexing="ij")
    offsets = [(ox, oy) for ox in np.linspace(0.0, dx / 2, 11) for oy in np.linspace(0.0, dx / 2, 11)]
    r = np.stack([np.hypot(gx - ox, gy - oy) for ox, oy in offsets])
    w, _ = evaluate(impl, r, h, 2)
    sums = w.reshape(len(offsets), -1).sum(axis=1) * dx**2
    node_tol = 1e-8 if impl == "numpy" else 1e-6
    assert abs(sums[0] - 1.0 - LATTICE_SUM_AT_NODE) < node_tol
    assert np.max(np.abs(sums - 1.0)) <= LATTICE_SUM_BOUND + node_tol
