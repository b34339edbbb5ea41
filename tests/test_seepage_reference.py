"""Checks of the finite-volume sheet-pile seepage reference (warpsph.seepage).

Closed forms (infinitely deep layer, Harr 1962): tip head H/2, exit gradient
H/(pi D) at the pile face, mean head on Terzaghi's prism base 0.354 H.

Measured with D = 1, H = 1 (pile in the middle of W = 40 D, T = 20 D):

    dx     tip head   exit gradient (closed form over the face)   prism head (0.35396)
    D/5    0.500000   0.29612 (0.31623, -6.4%)                     0.33968 (-4.0%)
    D/10   0.500000   0.30715 (0.31778, -3.3%)                     0.34481 (-2.6%)
    D/20   0.500000   0.31271 (0.31818, -1.7%)                     0.34867 (-1.5%)

Truncation to the finite layer is far below that: halving W and T (20 D x 10 D)
changes the prism head by 1e-5 at D/10, so the tolerances are set by dx (the
r^(1/2) singularity at the tip); errors fall with order ~1 (exit gradient 0.95-0.99,
prism head 0.6-0.9, rising with refinement).
"""

import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.integrate import quad

from warpsph.seepage import (PRISM_HEAD_INFINITE, critical_head_for_void_ratio, infinite_depth_head,
                             solve_sheet_pile, terzaghi_critical_head)


@lru_cache(maxsize=None)
def solve(*args, **kw):
    return solve_sheet_pile(*args, **kw)


def face_exit_gradient(dx, D=1.0):
    """Closed-form exit gradient H/(pi sqrt(s^2 + D^2)) averaged over the surface face s in [0, dx]."""
    return math.asinh(dx / D) / (math.pi * dx)


def order(a, b, c):
    return math.log2(abs(a - b) / abs(b - c))


def test_closed_form():
    D = 1.0
    assert infinite_depth_head(0.0, -D, 0.0, 0.0, D) == pytest.approx(0.5)
    t = np.linspace(0.05, 0.95, 7)
    assert np.allclose(infinite_depth_head(1e-12, -t, 0.0, 0.0, D), np.arcsin(t) / np.pi)
    assert np.allclose(infinite_depth_head(-1e-12, -t, 0.0, 0.0, D), 1 - np.arcsin(t) / np.pi)
    s, eps = 0.3, 1e-6
    exit_s = infinite_depth_head(s, -eps, 0.0, 0.0, D) / eps  # -dh/dy at the surface
    assert exit_s == pytest.approx(1 / (math.pi * math.hypot(s, D)), rel=1e-5)
    mean = quad(lambda x: float(infinite_depth_head(x, -D, 0.0, 0.0, D)), 0, D / 2)[0] / (D / 2)
    assert mean == pytest.approx(PRISM_HEAD_INFINITE, abs=1e-5)
    assert mean == pytest.approx(0.354, abs=5e-4)


def test_symmetry():
    f = solve(4.0, 2.0, 2.0, 1.0, H=2.0, dx=0.1)
    assert f.tip_head == pytest.approx(1.0, abs=1e-6)  # H/2
    assert np.abs(f.h + f.h[:, ::-1] - 2.0).max() < 1e-6  # h(x) + h(2 x_p - x) = H


def test_thick_pile():
    """A pile of the SPH scenes' thickness (a block of impermeable cells): the problem stays
    antisymmetric about a centred pile, h(x) + h(W - x) = H, with tip head H/2 and equal
    inflow and outflow (checks the blocked faces and the filled pile cells); it resists
    more than a slit (the path is longer), so the flow is smaller; a thickness that is
    not whole cells, or not inside the tank, is refused by name."""
    f = solve(0.4, 0.15, 0.2, 0.075, H=1.0, dx=0.00125, thickness=0.005)
    slit = solve(0.4, 0.15, 0.2, 0.075, H=1.0, dx=0.00125)
    assert np.abs(f.h + f.h[:, ::-1] - 1.0).max() < 1e-9
    assert f.tip_head == pytest.approx(0.5, abs=1e-9)
    q_in, q_out = f.surface_flux()
    assert abs(q_in - q_out) < 1e-8 * q_in
    assert q_in < slit.surface_flux()[0]
    assert f.face == pytest.approx(0.2025) and f.pile_column == 162
    for bad in (0.003, 0.5):
        with pytest.raises(ValueError, match="thickness"):
            solve_sheet_pile(0.4, 0.15, 0.2, 0.075, dx=0.00125, thickness=bad)


def test_large_domain_matches_infinite_depth():
    coarse, fine = solve(40.0, 20.0, 20.0, 1.0, dx=0.2), solve(40.0, 20.0, 20.0, 1.0, dx=0.1)
    for f in (coarse, fine):
        assert f.tip_head == pytest.approx(0.5, abs=1e-6)
    errs = [f.prism_excess_head() / PRISM_HEAD_INFINITE - 1 for f in (coarse, fine)]
    assert -0.045 < errs[0] < errs[1] < 0 and errs[1] > -0.03  # -4.0%, -2.6%
    ex = [f.exit_gradient / face_exit_gradient(f.dx) - 1 for f in (coarse, fine)]
    assert -0.07 < ex[0] < ex[1] < 0 and ex[1] > -0.04  # -6.4%, -3.3%
    assert ex[0] / ex[1] > 1.8  # first order
    assert face_exit_gradient(0.1) == pytest.approx(1 / math.pi, rel=2e-3)  # H/(pi D) at the face
    # field near the pile (6 D x 3 D): mean |error| 0.0024 and 0.0012
    mean_err = []
    for f in (coarse, fine):
        X, Y = np.meshgrid(f.x, f.y)
        near = (abs(X - 20.0) < 3.0) & (Y > 17.0)
        mean_err.append(np.abs(f.h - infinite_depth_head(X, Y, 20.0, 20.0, 1.0))[near].mean())
    assert mean_err[1] < 0.0015 and mean_err[0] / mean_err[1] > 1.8
    # truncation: half the domain changes the prism head by ~1e-5
    half = solve(20.0, 10.0, 10.0, 1.0, dx=0.1)
    assert abs(half.prism_excess_head() - fine.prism_excess_head()) < 1e-4
    # Terzaghi's H_c/D = 2.92, 2.75, 2.46 (e = 0.6, 0.7, 0.9): measured 2.99, 2.81, 2.52 at D/10
    for e, hc in ((0.6, 2.92), (0.7, 2.75), (0.9, 2.46)):
        assert critical_head_for_void_ratio(fine, 1.0, e) == pytest.approx(hc, rel=0.03)


def test_grid_convergence():
    fields = [solve(10.0, 5.0, 3.0, 1.0, dx=1.0 / n) for n in (10, 20, 40)]
    tip = [f.tip_head for f in fields]  # 0.472741, 0.472717, 0.472704
    prism = [f.prism_excess_head() for f in fields]  # 0.31901, 0.32282, 0.32519
    exit_ = [f.exit_gradient for f in fields]  # 0.28192, 0.28742, 0.29019
    assert abs(tip[2] - tip[1]) < 2e-5 and abs(prism[2] - prism[1]) < 3e-3 and abs(exit_[2] - exit_[1]) < 3.5e-3
    assert order(*tip) > 0.8  # 0.90
    assert order(*prism) > 0.6  # 0.69 (0.87 at D/20, D/40, D/80)
    assert order(*exit_) > 0.95  # 0.99


def test_finite_tank():
    f = solve(0.8, 0.3, 0.4, 0.1, dx=0.005)
    assert f.h.shape == (60, 160) and np.isfinite(f.h).all()
    assert f.tip_head == pytest.approx(0.5, abs=1e-6)
    assert 0.3 < f.prism_excess_head() < 0.5 and 0 < f.exit_gradient < 5  # 0.3450, 3.073 per m
    q_in, q_out = f.surface_flux()
    assert q_in > 0 and abs(q_in - q_out) < 1e-8 * q_in  # 0.61733
    assert terzaghi_critical_head(f, 0.1, 9810.0) == pytest.approx(0.1 / f.prism_excess_head())
    g = solve(0.8, 0.3, 0.4, 0.1, H=0.25, dx=0.005)  # linear in H
    assert g.prism_excess_head() == pytest.approx(0.25 * f.prism_excess_head())
    assert terzaghi_critical_head(g, 0.1, 9810.0) == pytest.approx(terzaghi_critical_head(f, 0.1, 9810.0))


@pytest.mark.parametrize("kw, name", [
    (dict(D=0.3), "D"), (dict(D=0.4), "D"), (dict(x_p=0.0), "x_p"), (dict(x_p=0.8), "x_p"),
    (dict(x_p=0.4025), "x_p"), (dict(W=0.8025), "W"), (dict(T=0.3025), "T"), (dict(D=0.1025), "D"),
    (dict(dx=0.0), "dx"), (dict(W=-1.0), "W"),
])
def test_bad_arguments(kw, name):
    args = dict(W=0.8, T=0.3, x_p=0.4, D=0.1, dx=0.005) | kw
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        solve_sheet_pile(**args)


def test_bad_terzaghi_arguments():
    f = solve(0.8, 0.3, 0.4, 0.1, dx=0.005)
    with pytest.raises(ValueError, match=r"\bD\b"):
        terzaghi_critical_head(f, 0.2, 9810.0)
    with pytest.raises(ValueError, match=r"\bwidth\b"):
        f.prism_excess_head(width=1.0)
