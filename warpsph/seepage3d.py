"""Reference solver for steady 3-D seepage round a sheet pile of finite width.

The 3-D counterpart of :mod:`warpsph.seepage`, independent of the SPH code: a cell-centred
finite-volume (7-point) solution of Laplace's equation for the total head h in the soil
block 0 <= x <= W, 0 <= y <= T, 0 <= z <= L (impermeable base and side walls). The pile
is the impermeable block |x - x_p| <= t/2, T - D <= y <= T, z0 <= z <= z1; above the
ground it spans the whole depth (it separates the reservoirs), so the surface strip under
it, |x - x_p| <= t/2 outside [z0, z1], is impermeable too. The surface has h = H upstream
(x < x_p - t/2) and h = 0 downstream (x > x_p + t/2). k is uniform and drops out.

With z0 = 0, z1 = L the problem is the 2-D one at every z, and the solution equals
:func:`warpsph.seepage.solve_sheet_pile`'s to the solver's tolerance (tests/test_seepage3d.py).
With the ends open, water passes round them as well as under the tip.

Terzaghi's prism method on this field (:meth:`SeepageField3D.prism_excess_head`): the
mean head on the base y = T - D of the prism next to the downstream face,
face <= x <= face + D/2, over the pile's width z0 <= z <= z1; H_c = gamma' D / (gamma_w h_a/H).
This applies the 2-D prism balance to each section of the pile's width (the prism's end
faces carry no shear, as its sides carry none in 2-D): an approximation for a pile whose
width is comparable to D, stated as such where it is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .seepage import _cells


@dataclass
class SeepageField3D:
    """Cell-centred head h[k, j, i] at (x[i], y[j], z[k])."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    h: np.ndarray
    W: float
    T: float
    x_p: float
    D: float
    H: float
    dx: float
    thickness: float
    width: tuple[float, float]

    @property
    def face(self) -> float:
        """x of the pile's downstream face."""
        return self.x_p + 0.5 * self.thickness

    def head_at(self, xq, yq, zq):
        """Trilinear interpolation of the cell values (linear extrapolation in the edge half-cells)."""
        from scipy.interpolate import RegularGridInterpolator  # noqa: PLC0415

        f = RegularGridInterpolator((self.z, self.y, self.x), self.h, bounds_error=False, fill_value=None)
        zq, yq, xq = np.broadcast_arrays(np.asarray(zq, float), np.asarray(yq, float), np.asarray(xq, float))
        return f(np.stack([zq.ravel(), yq.ravel(), xq.ravel()], axis=-1)).reshape(xq.shape)

    def prism_excess_head(self, width=None) -> float:
        """Mean head h_a on the prism's base, y = T - D, face <= x <= face + width (default
        D/2), z over the pile's width: the trapezoid rule in x and z over the ends and the
        cell-centre break points between them, as in 2-D (SeepageField.prism_excess_head),
        so a full-width pile gives the 2-D value."""
        width = 0.5 * self.D if width is None else float(width)
        if not 0.0 < width <= self.W - self.face:
            raise ValueError(f"width must be in (0, W - face], got {width}")
        a, b = self.face, self.face + width
        xs = np.unique(np.concatenate([[a, b], self.x[(self.x > a) & (self.x < b)]]))
        z0, z1 = self.width
        zs = np.unique(np.concatenate([[z0, z1], self.z[(self.z > z0) & (self.z < z1)]]))
        zz, xx = np.meshgrid(zs, xs, indexing="ij")
        hs = self.head_at(xx, np.full_like(xx, self.T - self.D), zz)
        return float(np.trapezoid(np.trapezoid(hs, xs, axis=1), zs) / (width * (z1 - z0)))

    def surface_flux(self) -> tuple[float, float]:
        """(q_in, q_out): flow per unit k through the upstream and downstream surface faces
        (half-cell ghost conductance 2 per face, times the face area dx^2 over dx: 2 dx)."""
        top = self.h[:, -1, :]
        i_lo = int(round((self.x_p - 0.5 * self.thickness) / self.dx))
        i_hi = int(round(self.face / self.dx))
        return (float(np.sum(2.0 * (self.H - top[:, :i_lo])) * self.dx),
                float(np.sum(2.0 * top[:, i_hi:]) * self.dx))


def solve_sheet_pile_3d(W, T, x_p, D, L, width, H=1.0, dx=None, thickness=0.005, rtol=1e-10) -> SeepageField3D:
    """Solve steady seepage round the pile (module doc) by conjugate gradients; dx defaults
    to D/10. ``width`` = (z0, z1), the pile's z-range in the ground. The pile's faces, tip,
    ends and the block's sizes must lie on cell faces. Cells inside the pile are not unknowns
    (h = 0 there, decoupled; for interpolation they are filled from the nearest side)."""
    from scipy.sparse import coo_matrix  # noqa: PLC0415
    from scipy.sparse.linalg import cg  # noqa: PLC0415

    z0, z1 = width
    if not (0.0 <= z0 < z1 <= L):
        raise ValueError(f"width must satisfy 0 <= z0 < z1 <= L={L}, got {width}")
    if not D < T:
        raise ValueError(f"D must be < T={T}, got {D}")
    if not 0.0 < thickness < min(x_p, W - x_p):
        raise ValueError(f"thickness must be in (0, {min(x_p, W - x_p)}), got {thickness}")
    dx = D / 10.0 if dx is None else dx
    nx, ny, nz = _cells(W, dx, "W"), _cells(T, dx, "T"), _cells(L, dx, "L")
    nd = _cells(D, dx, "D")
    i_lo, i_hi = _cells(x_p - 0.5 * thickness, dx, "x_p - thickness/2"), _cells(x_p + 0.5 * thickness, dx,
                                                                             "x_p + thickness/2")
    k_lo, k_hi = _cells(z0, dx, "z0"), _cells(z1, dx, "z1")
    n = nx * ny * nz
    idx = np.arange(n).reshape(nz, ny, nx)
    pile = np.zeros((nz, ny, nx), bool)
    pile[k_lo:k_hi, ny - nd:, i_lo:i_hi] = True
    a_all, b_all = [], []
    for axis in range(3):  # faces between neighbouring cells, open unless either side is pile
        sl_a = [slice(None)] * 3
        sl_b = [slice(None)] * 3
        sl_a[axis], sl_b[axis] = slice(None, -1), slice(1, None)
        ok = ~(pile[tuple(sl_a)] | pile[tuple(sl_b)])
        a_all.append(idx[tuple(sl_a)][ok])
        b_all.append(idx[tuple(sl_b)][ok])
    a, b = np.concatenate(a_all), np.concatenate(b_all)
    c = np.ones(len(a))
    diag = np.bincount(a, c, n) + np.bincount(b, c, n)
    rhs = np.zeros(n)
    diag[idx[:, -1, :i_lo].ravel()] += 2.0  # surface faces, half-cell ghost conductance
    diag[idx[:, -1, i_hi:].ravel()] += 2.0
    rhs[idx[:, -1, :i_lo].ravel()] = 2.0 * H
    diag[idx[pile]] = 1.0  # pile cells: h = 0, decoupled
    rows = np.concatenate([a, b, np.arange(n)])
    cols = np.concatenate([b, a, np.arange(n)])
    A = coo_matrix((np.concatenate([-c, -c, diag]), (rows, cols)), shape=(n, n)).tocsr()
    pre = coo_matrix((1.0 / diag, (np.arange(n), np.arange(n))), shape=(n, n)).tocsr()  # Jacobi
    h, info = cg(A, rhs, rtol=rtol, maxiter=20 * (nx + ny + nz) ** 2, M=pre)
    if info != 0:
        raise RuntimeError(f"seepage3d: conjugate gradients did not converge (info = {info})")
    h = h.reshape(nz, ny, nx)
    mid = (i_lo + i_hi) // 2  # fill the pile cells from their side, for head_at near the faces
    rows_p = slice(ny - nd, ny)
    h[k_lo:k_hi, rows_p, i_lo:mid] = h[k_lo:k_hi, rows_p, i_lo - 1:i_lo]
    h[k_lo:k_hi, rows_p, mid:i_hi] = h[k_lo:k_hi, rows_p, i_hi:i_hi + 1]
    x, y, z = ((np.arange(m) + 0.5) * dx for m in (nx, ny, nz))
    return SeepageField3D(x, y, z, h, float(W), float(T), float(x_p), float(D), float(H), float(dx),
                          float(thickness), (float(z0), float(z1)))
