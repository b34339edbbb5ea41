"""Host-side geometry: particle lattices, ghost-particle walls and thin plates (NumPy).

Particles sit on one global lattice of spacing dx, at ``(i + 1/2) dx`` from the
origin along each axis, so that a block [lo, hi] with faces on multiples of dx
holds whole cells and a wall face on a multiple of dx has its ghost layers at
dx/2, 3dx/2, ... behind it (the finite-difference ghost-cell picture of Adami et
al. 2012). Everything here runs once at build time.

Every wall particle carries a unit normal pointing into the fluid it serves and a
``side`` tag: -1 for an ordinary wall (seen by all fluid particles), or
``2 * plate + s`` (s = 0 for the side the plate normal points to, 1 for the
other) for the ghosts of a thin plate, which only the fluid on that side sees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def lattice(lo, hi, dx: float, dim: int) -> np.ndarray:
    """Lattice points (i + 1/2) dx inside the box [lo, hi]; shape (N, 3), z = 0 in 2-D."""
    axes = []
    for k in range(dim):
        i0 = int(np.ceil(lo[k] / dx - 0.5 - 1e-9))
        i1 = int(np.floor(hi[k] / dx - 0.5 + 1e-9))
        axes.append((np.arange(i0, i1 + 1) + 0.5) * dx)
    grids = np.meshgrid(*axes, indexing="ij")
    pts = np.zeros((grids[0].size, 3))
    for k in range(dim):
        pts[:, k] = grids[k].ravel()
    return pts


@dataclass
class WallParticles:
    """Ghost particles of one or more walls (host arrays)."""

    position: np.ndarray  # (M, 3)
    normal: np.ndarray  # (M, 3) unit, into the fluid
    side: np.ndarray  # (M,) int32: -1 ordinary, 2*plate + s for plate ghosts
    slip: np.ndarray  # (M,) int32: 0 no-slip, 1 free-slip
    velocity: np.ndarray  # (M, 3) prescribed wall velocity
    mirror: np.ndarray  # (M, 3, 3) reflection taking the fluid side's tensors to the ghost (free-slip)

    @staticmethod
    def empty() -> "WallParticles":
        return WallParticles(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int32),
                             np.zeros(0, np.int32), np.zeros((0, 3)), np.zeros((0, 3, 3)))

    @staticmethod
    def concat(parts: list["WallParticles"]) -> "WallParticles":
        if not parts:
            return WallParticles.empty()
        return WallParticles(*[np.concatenate([getattr(p, f) for p in parts]) for f in
                               ("position", "normal", "side", "slip", "velocity", "mirror")])

    def __len__(self):
        return len(self.position)


def plane_mirror(normal: np.ndarray) -> np.ndarray:
    """M = I - 2 n n^T for each unit normal (a flat wall's reflection), shape (M, 3, 3)."""
    n = np.asarray(normal, float)
    return np.eye(3)[None] - 2.0 * np.einsum("ni,nj->nij", n, n)


def box_mirror(pos: np.ndarray, lo, hi, dim: int) -> np.ndarray:
    """Reflections of box ghosts: across every axis on which the ghost lies outside the box.

    A ghost behind a face is reflected across that face; one diagonally behind a
    corner across both (the ghost-cell corner rule), which keeps normal
    stresses on their own axes (a single reflection across the diagonal normal
    would swap sigma_xx and sigma_yy).
    """
    out = np.repeat(np.eye(3)[None], len(pos), 0)
    for k in range(dim):
        beyond = (pos[:, k] < lo[k]) | (pos[:, k] > hi[k])
        out[beyond, k, k] = -1.0
    return out


def _normalise(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def box_wall(lo, hi, dx, dim, layers, open_sides=(), periodic=(False, False, False)):
    """Ghost particles around the box [lo, hi] (the fluid side), ``layers`` deep.

    Sides in ``open_sides`` ("x-", "y+", ...) and periodic axes get no wall; on
    an open side the neighbouring walls stop at the box face. Returns
    (positions, normals) with normals from each ghost to its nearest box point.
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    depth = layers * dx
    ext_lo, ext_hi = lo.copy(), hi.copy()
    for k in range(dim):
        if periodic[k]:
            continue
        if f"{'xyz'[k]}-" not in open_sides:
            ext_lo[k] -= depth
        if f"{'xyz'[k]}+" not in open_sides:
            ext_hi[k] += depth
    # Only the shell: one slab per closed side (cheap at millions of particles), corners de-duplicated
    slabs = []
    for k in range(dim):
        for end in ("-", "+"):
            if periodic[k] or f"{'xyz'[k]}{end}" in open_sides:
                continue
            s_lo, s_hi = ext_lo.copy(), ext_hi.copy()
            if end == "-":
                s_hi[k] = lo[k]
            else:
                s_lo[k] = hi[k]
            slabs.append(lattice(s_lo, s_hi, dx, dim))
    if not slabs:
        return np.zeros((0, 3)), np.zeros((0, 3))
    pts = np.concatenate(slabs)
    keys = np.round(pts / dx - 0.5).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    pts = pts[np.sort(first)]
    nearest = pts.copy()
    for k in range(dim):
        nearest[:, k] = np.clip(pts[:, k], lo[k], hi[k])
    normal = _normalise(nearest - pts)
    return pts, normal


def box_faces(lo, hi, dim, open_sides=(), periodic=(False, False, False), margin=0.0) -> list:
    """The closed faces of the box [lo, hi] as Plates (parallelograms), extended by
    ``margin`` beyond their edges so that corners are closed. Used as drift guards."""
    lo = np.append(np.asarray(lo, float), [0.0] * (3 - len(lo)))
    hi = np.append(np.asarray(hi, float), [0.0] * (3 - len(hi)))
    faces = []
    for k in range(dim):
        if periodic[k]:
            continue
        others = [a for a in range(dim) if a != k]
        for end, sign in ((lo[k], "-"), (hi[k], "+")):
            if f"{'xyz'[k]}{sign}" in open_sides:
                continue
            p0 = np.zeros(3)
            p0[k] = end
            u = np.zeros(3)
            v = np.array([0.0, 0.0, 1.0])
            a = others[0]
            p0[a] = lo[a] - margin
            u[a] = hi[a] - lo[a] + 2 * margin
            if dim == 3:
                b = others[1]
                p0[b] = lo[b] - margin
                v = np.zeros(3)
                v[b] = hi[b] - lo[b] + 2 * margin
            n = np.cross(u, v)
            faces.append(Plate(p0, u, v, n / np.linalg.norm(n), 0.0))
    return faces


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Distance from points p (N,2) to segment a-b, the parameter t and the closest point."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    c = a + t[:, None] * ab
    return np.linalg.norm(p - c, axis=1), t, c


def polyline_wall(points, dx, layers, fluid_side="left"):
    """2-D ghost particles within ``layers * dx`` behind a polyline.

    The fluid is on ``fluid_side`` of the direction of travel; ghosts fill the
    band on the other side. The side of a point is decided by the segment nearest
    to it (by the angle-weighted pseudo-normal at shared vertices), so corners
    are covered without gaps or double layers. Returns (positions, normals).
    """
    v = np.asarray(points, float)[:, :2]
    depth = layers * dx
    lo = v.min(axis=0) - depth - dx
    hi = v.max(axis=0) + depth + dx
    cand = lattice(lo, hi, dx, 2)[:, :2]
    sign = 1.0 if fluid_side == "left" else -1.0
    best_d = np.full(len(cand), np.inf)
    best_c = np.zeros_like(cand)
    best_s = np.zeros(len(cand))
    seg_normal = []
    for a, b in zip(v[:-1], v[1:]):
        t = b - a
        seg_normal.append(sign * np.array([-t[1], t[0]]) / np.linalg.norm(t))  # into the fluid
    for i, (a, b) in enumerate(zip(v[:-1], v[1:])):
        d, t, c = _segment_distance(cand, a, b)
        n = seg_normal[i].copy()
        # At a shared vertex use the pseudo-normal (mean of the two segment normals)
        at_start = (t <= 0.0) & (i > 0)
        at_end = (t >= 1.0) & (i < len(seg_normal) - 1)
        nn = np.repeat(n[None], len(cand), 0)
        if i > 0:
            nn[at_start] = seg_normal[i] + seg_normal[i - 1]
        if i < len(seg_normal) - 1:
            nn[at_end] = seg_normal[i] + seg_normal[i + 1]
        s = np.einsum("ij,ij->i", cand - c, nn)
        closer = d < best_d - 1e-12
        best_d[closer] = d[closer]
        best_c[closer] = c[closer]
        best_s[closer] = s[closer]
    keep = (best_s < 0.0) & (best_d < depth)
    pos = np.zeros((keep.sum(), 3))
    pos[:, :2] = cand[keep]
    normal = np.zeros_like(pos)
    normal[:, :2] = best_c[keep] - cand[keep]
    return pos, _normalise(normal)


@dataclass
class Plate:
    """A thin internal wall: the parallelogram p0 + a u + b v, a, b in [0, 1], of thickness t.

    In 2-D, v is the unit z vector and the b-range is ignored (an infinite extrusion).
    ``normal`` is the unit normal of the mid-surface; side 0 is where it points.
    """

    p0: np.ndarray
    u: np.ndarray
    v: np.ndarray
    normal: np.ndarray
    thickness: float

    @staticmethod
    def from_segment(p0, p1, thickness, dim, width_lo=0.0, width_hi=0.0):
        p0 = np.append(np.asarray(p0, float), [0.0] * (3 - len(p0)))
        p1 = np.append(np.asarray(p1, float), [0.0] * (3 - len(p1)))
        u = p1 - p0
        if dim == 2:
            v = np.array([0.0, 0.0, 1.0])
        else:
            # 3-D: the plate spans the z range [width_lo, width_hi]
            p0 = p0.copy()
            p0[2] = width_lo
            v = np.array([0.0, 0.0, width_hi - width_lo])
        n = np.cross(u, v)
        return Plate(p0, u, v, n / np.linalg.norm(n), float(thickness))

    def end_faces(self) -> list["Plate"]:
        """3-D: the four end faces of the solid, as zero-thickness plates (drift guards): at
        a = 0 and a = 1 (the tip and the far end) and at b = 0 and b = 1 (the side edges of
        a plate narrower than the domain)."""
        t = self.thickness * self.normal
        base = self.p0 - 0.5 * t
        faces = []
        for origin, u, v in ((base, t, self.v), (base + self.u, t, self.v),
                             (base, self.u, t), (base + self.v, self.u, t)):
            n = np.cross(u, v)
            faces.append(Plate(origin, u, v, n / np.linalg.norm(n), 0.0))
        return faces

    def coords(self, x: np.ndarray):
        """(s, a, b): signed distance from the mid-surface and the in-plane parameters."""
        d = x - self.p0
        s = d @ self.normal
        a = (d @ self.u) / (self.u @ self.u)
        b = (d @ self.v) / (self.v @ self.v)
        return s, a, b

    def solid(self, x: np.ndarray, dim: int, margin: float = 0.0) -> np.ndarray:
        """Points inside the plate's solid (|s| < t/2 + margin on the plate's extent)."""
        s, a, b = self.coords(x)
        inside = (np.abs(s) < 0.5 * self.thickness + margin) & (a >= 0.0) & (a <= 1.0)
        if dim == 3:
            inside &= (b >= 0.0) & (b <= 1.0)
        return inside

    def ghosts(self, dx: float, dim: int, layers: int, plate_index: int, beyond=(0.0, 0.0)):
        """Ghost particles for each side: ``layers`` deep behind each face (through the whole
        thickness of a thicker plate), over the plate's extent; in 3-D ``beyond`` [m] carries
        them past its b = 0 and b = 1 edges (into the wall behind a box face the plate stands on)."""
        lv = float(np.linalg.norm(self.v)) if dim == 3 else 1.0
        b0, b1 = -beyond[0] / lv, 1.0 + beyond[1] / lv
        corners = [self.p0 + self.v * bb + self.u * aa for aa in (0.0, 1.0) for bb in (b0, b1)]
        reach = 0.5 * self.thickness + max(layers * dx, self.thickness) + dx
        lo = np.min(corners, axis=0) - reach
        hi = np.max(corners, axis=0) + reach
        if dim == 2:
            lo[2], hi[2] = 0.0, 0.0
        cand = lattice(lo, hi, dx, dim)
        s, a, b = self.coords(cand)
        ok = (a >= 0.0) & (a <= 1.0 + 1e-9)
        if dim == 3:
            ok &= (b >= b0) & (b <= b1 + 1e-9)
        half = 0.5 * self.thickness
        deep = max(layers * dx, self.thickness)
        out = []
        for side, sgn in ((0, 1.0), (1, -1.0)):
            # Ghosts of side `side` sit behind its face s = sgn * half, `layers` deep, and through the
            # whole plate if it is thicker: a point below the tip (on that side) then sees the solid
            # filled across the tip face. With ghosts `layers` deep only, a plate thicker than that had
            # a hole behind the tip's middle that drew a water particle in (0.41 m/s within 5 ms,
            # upward-seepage at dx 2.5 mm: a 6-dx sheet); the deeper ghosts lie beyond the reach of
            # the points alongside the plate.
            depth = half - sgn * s  # distance behind the face, >0 inside
            sel = ok & (depth > 1e-6 * dx) & (depth < deep)  # (the tolerance: as ModelBuilder._side_box_ghosts')
            pos = cand[sel]
            normal = np.repeat((sgn * self.normal)[None], len(pos), 0)
            tag = np.full(len(pos), 2 * plate_index + side, np.int32)
            out.append((pos, normal, tag))
        return out
