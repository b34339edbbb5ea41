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

Wendland C2 (Wendland 1995; Dehnen & Aly 2012, table 1), the same support 2h,
q = r/h, u = 1 - q/2:

    W = A_d / h^d * u^4 (1 + 2 q)      (2-D, 3-D),   A_2 = 7/(4 pi), A_3 = 21/(16 pi)
    W = A_1 / h   * u^3 (1 + 3 q/2)    (1-D),        A_1 = 5/8
    F = (1/r) dW/dr = -5 A_d u^3 / h^(d+2)   (2-D, 3-D);   -3 A_1 u^2 / h^3 (1-D)

Its Fourier transform is positive, so it has no pairing (compressive) instability
(Dehnen & Aly 2012, section 3.3): the cubic B-spline's W'' < 0 for r < 2h/3 makes
a pair there attract under a positive pressure (Swegle, Hicks & Attaway 1995;
``benchmarks/pairing.py``). ``solver.kernel`` picks one for a run; every
neighbour loop calls ``kernel_w`` / ``kernel_f`` of :mod:`warpsph.kernels_space`,
which branch on ``Space.kind`` (:data:`KERNELS` order).

The ``@wp.func`` versions take the normalisation ``norm = C_d`` (``A_d``) and the
dimension; :func:`kernel_norm` gives it on the host. NumPy versions
(``*_np``) exist for tests and host-side post-processing.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from .config import KERNELS  # the names, kept in config (free of warp); Space.kind indexes them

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


def wendland_norm(dim: int) -> float:
    """A_d of the Wendland C2 function (support 2h) for dim = 1, 2 or 3."""
    if dim == 1:
        return 5.0 / 8.0
    if dim == 2:
        return 7.0 / (4.0 * math.pi)
    if dim == 3:
        return 21.0 / (16.0 * math.pi)
    raise ValueError(f"dim = {dim}: must be 1, 2 or 3")


def kernel_index(kernel: str) -> int:
    """Space.kind of a kernel name of :data:`KERNELS`."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel = {kernel!r}: must be one of {KERNELS}")
    return KERNELS.index(kernel)


def kernel_norm(kernel: str, dim: int) -> float:
    """The normalisation C_d (cubic) or A_d (Wendland C2) of a kernel name."""
    return (cubic_norm, wendland_norm)[kernel_index(kernel)](dim)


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


@wp.func
def wendland_w(r: float, h: float, norm: float, dim: int) -> float:
    """Wendland C2 W(r, h), support 2h (Dehnen & Aly 2012); norm = A_d."""
    q = r / h
    f = float(0.0)
    if q < 2.0:
        u = 1.0 - 0.5 * q
        if dim == 1:
            f = u * u * u * (1.0 + 1.5 * q)
        else:
            f = u * u * u * u * (1.0 + 2.0 * q)
    return norm * inv_h_pow(h, dim) * f


@wp.func
def wendland_f(r: float, h: float, norm: float, dim: int) -> float:
    """F(r, h) = (1/r) dW/dr of the Wendland C2 function, finite at r = 0."""
    q = r / h
    f = float(0.0)
    if q < 2.0:
        u = 1.0 - 0.5 * q
        if dim == 1:
            f = -3.0 * u * u
        else:
            f = -5.0 * u * u * u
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


def wendland_w_np(r, h: float, dim: int):
    """NumPy Wendland C2 W(r, h); r may be an array."""
    q = np.asarray(r, dtype=np.float64) / h
    u = np.maximum(1.0 - 0.5 * q, 0.0)
    f = u**3 * (1.0 + 1.5 * q) if dim == 1 else u**4 * (1.0 + 2.0 * q)
    return wendland_norm(dim) / h**dim * f


def wendland_f_np(r, h: float, dim: int):
    """NumPy F(r, h) = (1/r) dW/dr of the Wendland C2 function."""
    q = np.asarray(r, dtype=np.float64) / h
    u = np.maximum(1.0 - 0.5 * q, 0.0)
    f = -3.0 * u**2 if dim == 1 else -5.0 * u**3
    return wendland_norm(dim) / h ** (dim + 2) * f


def lattice_laplacian_gain(kernel: str, h_factor: float, dim: int = 2, eta2: float = 0.01) -> float:
    """Gain of the Morris viscous operator 2 sum_b V_b (x_ab . grad W_ab)/(r^2 + eta^2) u_ab on a
    full square (cubic) lattice of spacing 1: its value for u = y^2 over the exact Laplacian 2,

        G = -sum_b y_b^2 F(r_b) r_b^2 / (r_b^2 + eta2 h^2),   h = h_factor,

    with eta^2 = 0.01 h^2 as in the solver (kernels_water). A steady viscous flow then runs at
    1/G of its speed: the floor of the Poiseuille error at fixed h/dx (THEORY section 1; cubic,
    h = 1.3 dx: G = 0.9998; h = 1.6 dx: 0.9815; Wendland C2 at 1.3 / 1.6 dx: 0.963 / 0.983)."""
    if dim not in (2, 3):
        raise ValueError(f"dim = {dim}: must be 2 or 3")
    n = int(math.ceil(SUPPORT * h_factor)) + 1
    k = np.arange(-n, n + 1, dtype=np.float64)
    axes = np.meshgrid(*([k] * dim), indexing="ij")
    r2 = sum(a * a for a in axes)
    f = kernel_f_np(kernel, np.sqrt(r2), h_factor, dim)
    return float(-(axes[1] ** 2 * f * r2 / (r2 + eta2 * h_factor**2)).sum())


def kernel_w_np(kernel: str, r, h: float, dim: int):
    """NumPy W(r, h) of a kernel name of :data:`KERNELS`."""
    return (cubic_w_np, wendland_w_np)[kernel_index(kernel)](r, h, dim)


def kernel_f_np(kernel: str, r, h: float, dim: int):
    """NumPy F(r, h) = (1/r) dW/dr of a kernel name of :data:`KERNELS`."""
    return (cubic_f_np, wendland_f_np)[kernel_index(kernel)](r, h, dim)
