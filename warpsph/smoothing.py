"""Smoothing functions (SPH interpolation kernels).

Cubic B-spline of the source paper (eq. 3; Monaghan & Lattanzio 1985), support
radius 2h, S = r/h:

    W(r, h) = C_d / h^d * { 2/3 - S^2 + S^3/2     0 <= S < 1
                          { (2 - S)^3 / 6          1 <= S < 2
                          { 0                      S >= 2

with C_1 = 1, C_2 = 15/(7 pi), C_3 = 3/(2 pi), so that the integral of W over
R^d is 1 (paper eq. 2). The gradient is grad_a W_ab = x_ab * F(r, h) with

    F = (1/r) dW/dr = C_d / h^(d+2) * { -2 + 3 S / 2            0 <= S < 1
                                      { -(2 - S)^2 / (2 S)      1 <= S < 2

which is finite at r = 0 (no division by zero in a kernel).

The ``@wp.func`` versions take the normalisation ``norm = C_d`` and the
dimension; :func:`cubic_norm` gives ``C_d`` on the host. NumPy versions
(``*_np``) exist for tests and host-side post-processing.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

SUPPORT = 2.0
"""Support radius in units of h: W(r, h) = 0 for r >= 2h."""


def cubic_norm(dim: int) -> float:
    """C_d of the cubic B-spline (paper eq. 3) for dim = 1, 2 or 3."""
    if dim == 1:
        return 1.0
    if dim == 2:
        return 15.0 / (7.0 * math.pi)
    if dim == 3:
        return 3.0 / (2.0 * math.pi)
    raise ValueError(f"dim = {dim}: must be 1, 2 or 3")


@wp.func
def inv_h_pow(h: float, dim: int) -> float:
    """1 / h^dim for dim in {1, 2, 3}."""
    ih = 1.0 / h
    if dim == 1:
        return ih
    if dim == 2:
        return ih * ih
    return ih * ih * ih


@wp.func
def cubic_w(r: float, h: float, norm: float, dim: int) -> float:
    """Cubic B-spline W(r, h) (paper eq. 3); norm = C_d."""
    s = r / h
    f = float(0.0)
    if s < 1.0:
        f = 2.0 / 3.0 - s * s + 0.5 * s * s * s
    elif s < 2.0:
        t = 2.0 - s
        f = t * t * t / 6.0
    return norm * inv_h_pow(h, dim) * f


@wp.func
def cubic_f(r: float, h: float, norm: float, dim: int) -> float:
    """F(r, h) = (1/r) dW/dr of the cubic B-spline, so grad_a W_ab = x_ab * F."""
    s = r / h
    f = float(0.0)
    if s < 1.0:
        f = -2.0 + 1.5 * s
    elif s < 2.0:
        t = 2.0 - s
        f = -0.5 * t * t / s
    return norm * inv_h_pow(h, dim) * f / (h * h)


def cubic_w_np(r, h: float, dim: int):
    """NumPy cubic B-spline W(r, h); r may be an array."""
    s = np.asarray(r, dtype=np.float64) / h
    f = np.where(s < 1.0, 2.0 / 3.0 - s**2 + 0.5 * s**3,
                 np.where(s < 2.0, (2.0 - np.minimum(s, 2.0)) ** 3 / 6.0, 0.0))
    return cubic_norm(dim) / h**dim * f


def cubic_f_np(r, h: float, dim: int):
    """NumPy F(r, h) = (1/r) dW/dr."""
    s = np.asarray(r, dtype=np.float64) / h
    with np.errstate(divide="ignore", invalid="ignore"):
        outer = -0.5 * (2.0 - np.minimum(s, 2.0)) ** 2 / np.where(s > 0, s, 1.0)
    f = np.where(s < 1.0, -2.0 + 1.5 * s, np.where(s < 2.0, outer, 0.0))
    return cubic_norm(dim) / h ** (dim + 2) * f
