"""Reference solver for steady seepage under a sheet pile, and Terzaghi's prism method.

Independent of the SPH code: a cell-centred finite-volume (5-point) solution of
Laplace's equation for the total head h = p/(rho_w g) + y - T in the soil layer
0 <= x <= W, 0 <= y <= T (impermeable base and side walls), cut by an impermeable
sheet pile on x = x_p from the surface y = T down to the tip y = T - D: a zero-thickness
slit (the closed forms below) or a block of the scene's thickness (the SPH scenes' plate).
The surface has h = H upstream (x < x_p) and h = 0 downstream (x > x_p). k is
uniform and drops out; fluxes are per unit k and per unit width out of plane.

Closed forms for an infinitely deep and wide layer (Harr 1962, "Groundwater and
Seepage"), with z = (x - x_p) + i (y - T) and w = sqrt(z^2 + D^2) (branch
Im w <= 0, w ~ z far away), which maps the slit half-plane onto the half-plane:

    h = (H / pi) * Re arccos(w / D)                         (:func:`infinite_depth_head`)

(on Im w = 0 it gives H for w < -D, 0 for w > D and no flux on |w| < D). Hence
tip head H/2; head on the downstream pile face h = (H/pi) arcsin(t/D) at depth t;
surface exit gradient i(s) = H / (pi sqrt(s^2 + D^2)) at distance s downstream,
H/(pi D) at the pile face; mean head on the base of Terzaghi's prism (depth D,
width D/2) 0.35396 H, so H_c = 2.825 D gamma'/gamma_w (Terzaghi 1943, "Theoretical
Soil Mechanics", quotes 0.354 H / 2.83).

Accuracy: the tip singularity (h - H/2 ~ r^(1/2)) makes the scheme about first order;
measured, the prism head converges with order 0.7-0.9 at D/10..D/80 and lies 2.6% low
at dx = D/10, the exit gradient is first order and 3.3% low at D/10 (tests/test_seepage_reference.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PRISM_HEAD_INFINITE = 0.35396  # mean h / H on the prism base, infinite depth (quadrature of the closed form)


def infinite_depth_head(x, y, x_p, T, D, H=1.0):
    """Closed-form head for a sheet pile in an infinitely deep half-space (Harr 1962), see module doc."""
    z = (np.asarray(x, float) - x_p) + 1j * (np.asarray(y, float) - T)
    w = np.sqrt(z * z + D * D)
    w = np.where(w.imag > 0, -w, w)
    return H / math.pi * np.real(np.arccos(w / D))


@dataclass
class SeepageField:
    """Cell-centred head h[j, i] at (x[i], y[j]) of a sheet-pile seepage problem."""

    x: np.ndarray
    y: np.ndarray
    h: np.ndarray
    W: float
    T: float
    x_p: float
    D: float
    H: float
    dx: float
    thickness: float = 0.0  # pile thickness [m] (0: the slit of the closed forms)

    @property
    def face(self) -> float:
        """x of the pile's downstream face."""
        return self.x_p + 0.5 * self.thickness

    @property
    def pile_column(self) -> int:
        """Index of the first cell column right (downstream) of the pile."""
        return int(round(self.face / self.dx))

    def head_at(self, xq, yq):
        """Bilinear interpolation of the cell values (linear extrapolation in the edge half-cells).

        Does not see the slit: within dx/2 of the pile above its tip it mixes both sides.
        """
        from scipy.interpolate import RegularGridInterpolator

        f = RegularGridInterpolator((self.y, self.x), self.h, bounds_error=False, fill_value=None)
        yq, xq = np.broadcast_arrays(np.asarray(yq, float), np.asarray(xq, float))
        return f(np.stack([yq.ravel(), xq.ravel()], axis=-1)).reshape(xq.shape)

    @property
    def tip_head(self) -> float:
        """Head at the pile tip (x_p, T - D): the mean of the four cells around it. Infinite depth: H/2."""
        return float(self.head_at(self.x_p, self.T - self.D))

    @property
    def exit_gradient(self) -> float:
        """Exit gradient -dh/dy at the surface next to the downstream pile face.

        i_E = (h_c - 0) / (dx/2), h_c = top cell of the first column right of the pile: the
        finite-volume gradient through the surface face x in [x_p, x_p + dx]. Infinite depth
        (Harr 1962): the mean of H/(pi sqrt(s^2 + D^2)) over that face, H/(pi dx) asinh(dx/D) ~ H/(pi D).
        """
        return float(self.h[-1, self.pile_column] / (0.5 * self.dx))

    def prism_excess_head(self, width=None) -> float:
        """Mean head h_a on the base of Terzaghi's prism: y = T - D, x in [face, face + width].

        width defaults to D/2 (Terzaghi 1943). The interpolant is piecewise linear along the line,
        so the trapezoid rule over the cell-centre break points is exact. Infinite depth: 0.354 H.
        """
        width = 0.5 * self.D if width is None else float(width)
        if not 0.0 < width <= self.W - self.face:
            raise ValueError(f"width must be in (0, W - face], got {width}")
        a, b = self.face, self.face + width
        xs = np.unique(np.concatenate([[a, b], self.x[(self.x > a) & (self.x < b)]]))
        hs = self.head_at(xs, np.full_like(xs, self.T - self.D))
        return float(np.sum(0.5 * (hs[1:] + hs[:-1]) * np.diff(xs)) / width)

    def surface_flux(self):
        """(q_in, q_out): flow per unit k through the upstream and downstream surface faces.

        Face flux 2 (h_b - h_c) (half-cell ghost formula times face length dx, divided by dx).
        """
        top, ip = self.h[-1], self.pile_column
        i_lo = int(round((self.x_p - 0.5 * self.thickness) / self.dx))
        return float(np.sum(2.0 * (self.H - top[:i_lo]))), float(np.sum(2.0 * top[ip:]))


def _cells(value, dx, name):
    n = value / dx
    if abs(n - round(n)) > 1e-6 * max(1.0, abs(n)):
        raise ValueError(f"{name}={value} is not a whole number of cells of dx={dx}")
    return int(round(n))


def solve_sheet_pile(W, T, x_p, D, H=1.0, dx=None, thickness=0.0) -> SeepageField:
    """Solve steady seepage under the sheet pile (see module doc); dx defaults to D/10.

    thickness > 0: the pile is the impermeable block x_p -/+ thickness/2, T - D <= y <= T
    (its faces must lie on cell faces); 0 (default) is the zero-thickness slit of the
    closed forms. Cells inside the pile are not unknowns; they are filled, for
    interpolation only, with the value of the nearest soil cell of their side."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    for name, v in (("W", W), ("T", T), ("D", D)):
        if not v > 0:
            raise ValueError(f"{name} must be > 0, got {v}")
    if not 0 < x_p < W:
        raise ValueError(f"x_p must be inside (0, W={W}), got {x_p}")
    if not D < T:
        raise ValueError(f"D must be < T={T} (the pile tip must be inside the layer), got {D}")
    dx = D / 10.0 if dx is None else dx
    if not dx > 0:
        raise ValueError(f"dx must be > 0, got {dx}")
    if not 0.0 <= thickness < min(x_p, W - x_p):
        raise ValueError(f"thickness must be in [0, {min(x_p, W - x_p)}), got {thickness}")
    nx, ny = _cells(W, dx, "W"), _cells(T, dx, "T")
    nd = _cells(D, dx, "D")
    i_lo = _cells(x_p - 0.5 * thickness, dx, "x_p - thickness/2")
    i_hi = _cells(x_p + 0.5 * thickness, dx, "x_p + thickness/2")

    idx = np.arange(nx * ny).reshape(ny, nx)
    cx = np.ones((ny, nx - 1))  # face between columns i and i+1
    cx[ny - nd:, i_lo - 1:i_hi] = 0.0  # the pile's faces (and inside it): rows with centres above the tip
    cy = np.ones((ny - 1, nx))  # face between rows j and j+1
    cy[ny - nd - 1:, i_lo:i_hi] = 0.0  # the pile's bottom and inside
    a, b = [idx[:, :-1].ravel(), idx[:-1, :].ravel()], [idx[:, 1:].ravel(), idx[1:, :].ravel()]
    c = [cx.ravel(), cy.ravel()]
    a, b, c = np.concatenate(a), np.concatenate(b), np.concatenate(c)
    diag = np.bincount(a, c, nx * ny) + np.bincount(b, c, nx * ny)
    rhs = np.zeros(nx * ny)
    diag[idx[-1, :i_lo]] += 2.0  # surface faces, half-cell ghost conductance
    diag[idx[-1, i_hi:]] += 2.0
    rhs[idx[-1, :i_lo]] = 2.0 * H
    diag[idx[ny - nd:, i_lo:i_hi].ravel()] = 1.0  # pile cells: h = 0, decoupled
    rows = np.concatenate([a, b, np.arange(nx * ny)])
    cols = np.concatenate([b, a, np.arange(nx * ny)])
    A = coo_matrix((np.concatenate([-c, -c, diag]), (rows, cols)), shape=(nx * ny,) * 2).tocsr()
    h = spsolve(A, rhs).reshape(ny, nx)
    if i_hi > i_lo:  # fill the pile cells from their side, for head_at near the faces
        mid = (i_lo + i_hi) // 2
        h[ny - nd:, i_lo:mid] = h[ny - nd:, i_lo - 1:i_lo]
        h[ny - nd:, mid:i_hi] = h[ny - nd:, i_hi:i_hi + 1]
    x, y = (np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dx
    return SeepageField(x, y, h, float(W), float(T), float(x_p), float(D), float(H), float(dx), float(thickness))


def terzaghi_critical_head(field, D, gamma_sub, gamma_w=9810.0) -> float:
    """Critical head difference H_c by Terzaghi's (1943) prism method.

    The prism of depth D and width D/2 next to the downstream pile face heaves when the
    uplift on its base equals its buoyant weight: gamma_w h_a = gamma_sub D, with
    h_a = H prism_excess_head/H_field (the field may be solved for any H; it scales
    linearly). Hence H_c = gamma_sub D / (gamma_w * prism_excess_head / H_field).
    Infinite depth: H_c = 2.83 D gamma_sub/gamma_w.
    """
    if not math.isclose(D, field.D, rel_tol=1e-9):
        raise ValueError(f"D={D} differs from the field's embedment depth {field.D}")
    return gamma_sub * D / (gamma_w * field.prism_excess_head() / field.H)


def critical_head_for_void_ratio(field, D, e, Gs=2.65) -> float:
    """Terzaghi critical head with gamma_sub/gamma_w = (Gs - 1)/(1 + e)."""
    if not e > 0:
        raise ValueError(f"e must be > 0, got {e}")
    return terzaghi_critical_head(field, D, (Gs - 1.0) / (1.0 + e), 1.0)
