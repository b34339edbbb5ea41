"""Reference solutions and error measures for the validation cases (host side, NumPy).

Used by the tests and by ``benchmarks/``; each function states its reference.
"""

from __future__ import annotations

import numpy as np

G = 9.81


def hydrostatic_pressure(y, depth: float, rho0: float = 1000.0, g: float = G):
    """p(y) = rho0 g (H - y) (VALIDATION.md case 1)."""
    return rho0 * g * (depth - np.asarray(y))


def relative_l2(value, reference) -> float:
    """||value - reference||_2 / ||reference||_2 over the particles."""
    value, reference = np.asarray(value, float), np.asarray(reference, float)
    return float(np.sqrt(np.mean((value - reference) ** 2) / np.mean(reference**2)))


def poiseuille_velocity(y, t: float, width: float = 1e-3, force: float = 2e-4, nu: float = 1e-6,
                        terms: int = 200):
    """Start-up Poiseuille flow between plates at y = 0 and y = L (Morris et al. 1997, eq. 21):

    u(y,t) = F/(2 nu) y (L - y)
             - sum_{n>=0} 4 F L^2/(nu pi^3 (2n+1)^3) sin((2n+1) pi y/L) exp(-(2n+1)^2 pi^2 nu t/L^2)
    """
    y = np.asarray(y, float)
    L = width
    u = force / (2 * nu) * y * (L - y)
    for n in range(terms):
        k = 2 * n + 1
        u -= 4 * force * L**2 / (nu * np.pi**3 * k**3) * np.sin(k * np.pi * y / L) * np.exp(
            -(k**2) * np.pi**2 * nu * t / L**2)
    return u


def poiseuille_errors(position, velocity, t: float, width=1e-3, force=2e-4, nu=1e-6):
    """(L2, Linf) errors of u_x against the series, relative to the steady peak F L^2/(8 nu).

    L2 is the RMS over particles divided by u_max; Linf the largest deviation / u_max.
    """
    u_ref = poiseuille_velocity(position[:, 1], t, width, force, nu)
    umax = force * width**2 / (8 * nu)
    err = velocity[:, 0] - u_ref
    return float(np.sqrt(np.mean(err**2)) / umax), float(np.abs(err).max() / umax)


def two_layer_poiseuille(y, height: float, interface: float, force: float, rho1: float, mu1: float,
                         rho2: float, mu2: float):
    """Steady velocity u(y) [m/s] of two fluid layers between no-slip plates at y = 0 and ``height``,
    fluid 1 (rho1, mu1) below the flat interface at y = ``interface``, fluid 2 above, both driven
    along the plates by the body force ``force`` per unit mass [m/s^2]:

        mu_k u_k'' = -rho_k f,   u_1(0) = u_2(H) = 0,   u_1 = u_2 and mu_1 u_1' = mu_2 u_2' at y = a

    (velocity and shear stress continuous), so u_1 = -rho1 f y^2/(2 mu1) + A1 y and
    u_2 = -rho2 f (y - H)^2/(2 mu2) + A2 (y - H), with A1, A2 from the two interface conditions."""
    a, H, f = interface, height, force
    lhs = np.array([[a, -(a - H)], [mu1, -mu2]])
    rhs = np.array([rho1 * f * a * a / (2 * mu1) - rho2 * f * (a - H) ** 2 / (2 * mu2), rho1 * f * a - rho2 * f * (a - H)])
    A1, A2 = np.linalg.solve(lhs, rhs)
    y = np.asarray(y, float)
    return np.where(y < a, -rho1 * f * y * y / (2 * mu1) + A1 * y, -rho2 * f * (y - H) ** 2 / (2 * mu2) + A2 * (y - H))


def dam_break_front(position, dx: float, min_neighbours: int = 2) -> float:
    """Leading-edge x of the water: dx/2 beyond the largest x of a particle with at
    least ``min_neighbours`` other particles within 1.5 dx (isolated spray is
    ignored; dx/2 is the particle's own extent, so the initial front is exact)."""
    from scipy.spatial import cKDTree

    x = np.asarray(position)[:, :2]
    counts = np.array([len(c) - 1 for c in cKDTree(x).query_ball_point(x, 1.5 * dx)])
    return float(x[counts >= min_neighbours, 0].max() + 0.5 * dx)


def dam_break_reference(path: str | None = None):
    """Koshizuka & Oka (1996) front data (T, Z): T = t sqrt(2g/L), Z = x/L."""
    if path is None:
        from importlib import resources

        path = resources.files("warpsph").joinpath("data/dam_break_front.csv")
    with open(path) as fh:
        rows = [line for line in fh if line.strip() and line.strip()[0].isdigit()]
    data = np.loadtxt(rows, delimiter=",")
    return data[:, 0], data[:, 1]


def kinetic_energy(velocity, mass: float) -> float:
    """E_k = sum 1/2 m |v|^2 [J] (per metre of depth in 2-D)."""
    return float(0.5 * mass * np.sum(np.asarray(velocity, float) ** 2))


def failure_line(initial_position, speed, dx: float, fraction: float = 0.1, top: float | None = None):
    """Angle (deg from horizontal) and top intersection of the failure line of a collapsing column.

    The moving wedge is where the speed exceeds ``fraction`` of the largest;
    in each lattice row its left edge is a point of the failure line, and a
    least-squares line through those points (rows above 10 % of the height)
    gives the angle and where it meets the top y = ``top`` (default: the
    highest row). Measured early, while the wedge slides as one body.
    Returns (angle_deg, x_at_top, points).
    """
    x0 = np.asarray(initial_position)[:, :2]
    s = np.asarray(speed)
    moving = s > fraction * s.max()
    rows = np.round(x0[:, 1] / dx - 0.5).astype(int)
    pts = []
    for k in np.unique(rows):
        row = rows == k
        if moving[row].any() and not moving[row].all():
            pts.append((x0[row & moving, 0].min(), x0[row, 1].mean()))
    pts = np.array(pts)
    if len(pts) < 2:
        raise ValueError(f"failure_line: {len(pts)} lattice rows are partly moving (fraction = {fraction}); "
                         "a line needs 2 (too early, or nothing moved)")
    ymax = x0[:, 1].max() + 0.5 * dx if top is None else top
    sel = pts[:, 1] > 0.1 * ymax
    slope, icpt = np.polyfit(pts[sel, 0], pts[sel, 1], 1)
    return float(np.degrees(np.arctan(abs(slope)))), float((ymax - icpt) / slope), pts


def submerged_errors(frame, scene, water_top: float, soil_top: float, g: float = 9.81) -> dict:
    """Profile errors of submerged soil at rest (VALIDATION.md case 7).

    Pore pressure p = rho_w g (water_top - y) over the water particles more than
    3 dx below the free surface; effective vertical stress sigma'_yy = -gamma' (soil_top - y),
    gamma' = (G_s - 1)/(1 + e) rho_w g, over soil particles more than 2 dx below the
    soil surface (tension-positive). RMS errors relative to rho_w g water_top and
    gamma' soil_top.
    """
    dx = scene.solver.dx
    rho_w = scene.water.density
    w, s = frame.layers["water"], frame.layers["soil"]
    y = w["position"][:, 1]
    deep = y < water_top - 3 * dx
    p_ref = rho_w * g * (water_top - y)
    err_p = np.sqrt(np.mean((w["pressure"][deep] - p_ref[deep]) ** 2)) / (rho_w * g * water_top)
    soil = scene.soil
    gamma_b = (soil.specific_gravity - 1.0) / (1.0 + soil.void_ratio) * rho_w * g
    ys = s["position"][:, 1]
    inner = ys < soil_top - 2 * dx
    sv_ref = -gamma_b * (soil_top - ys)
    err_s = np.sqrt(np.mean((s["stress"][inner, 4] - sv_ref[inner]) ** 2)) / (gamma_b * soil_top)
    return {"pore_pressure": float(err_p), "effective_stress": float(err_s),
            "max_displacement": float(np.abs(s["displacement"]).max())}


def darcy_column_errors(frame, scene, g: float = 9.81) -> dict:
    """Darcy column between reservoirs (VALIDATION.md case 8, scene darcy-reservoirs).

    In the pore water of the column (the soil block, more than 2 dx from its ends):
    q = mean n v_y (the Darcy flux), the head h = p/(rho_w g) + y, its fitted gradient
    i_col and the RMS departure of h from that line relative to dh; dh = mean head of
    the free water 1-4 dx below the column minus that 1-8 dx above it. The discharge
    through the column, as the free water carries it: q_above and q_below, the mean v_y
    of those two bands (n = 1 there; unlike q, it counts mass that crosses the column
    by density diffusion rather than with the particles). Returns q, q_above, q_below,
    q_ref = k dh/L, i_col, i_total = dh/L and head_nonlinearity."""
    soil = [b for b in scene.block if b.layer == "soil"][0]
    (x0, y0), (x1, y1) = soil.lo, soil.hi
    dx, rho = scene.solver.dx, scene.water.density
    w = frame.layers["water"]
    x, y = w["position"][:, 0], w["position"][:, 1]
    h = w["pressure"] / (rho * g) + y
    inx = (x > x0) & (x < x1)
    col = inx & (y > y0 + 2 * dx) & (y < y1 - 2 * dx)
    below = inx & (y > y0 - 4 * dx) & (y < y0 - dx)
    above = inx & (y > y1 + dx) & (y < y1 + 8 * dx)
    slope, c = np.polyfit(y[col], h[col], 1)
    dh = float(h[below].mean() - h[above].mean())
    q = float(np.mean(w["darcy_flux"][col, 1]))
    vy = w["velocity"][:, 1]
    lin = float(np.sqrt(np.mean((h[col] - (slope * y[col] + c)) ** 2)) / dh)
    return dict(q=q, q_above=float(vy[above].mean()), q_below=float(vy[below].mean()),
                q_ref=scene.soil.permeability * dh / (y1 - y0), i_col=float(-slope),
                i_total=dh / (y1 - y0), head_nonlinearity=lin)


def tait_internal_energy(density, water) -> np.ndarray:
    """Internal energy per unit mass of the Tait EOS p = B((rho/rho0)^gamma - 1) [J/kg]:

        e(rho) = int_rho0^rho p/r^2 dr = B/rho0 [((rho/rho0)^(gamma-1) - 1)/(gamma - 1) + rho0/rho - 1],

    B = rho0 c0^2/gamma; e >= 0 with its minimum 0 at rho0 (``water``: a MaterialWater)."""
    b = water.density * water.sound_speed**2 / water.gamma
    r = np.asarray(density, float) / water.density
    return b / water.density * ((r ** (water.gamma - 1.0) - 1.0) / (water.gamma - 1.0) + 1.0 / r - 1.0)


def elastic_strain_energy(stress, volume, material) -> float:
    """Linear elastic strain energy sum_a V_a (p_a^2/(2K) + s_a:s_a/(4G)) [J] (per metre of
    depth in 2-D) of stresses (N, 3, 3) or (N, 9), p = tr(sigma)/3, s = sigma - p I
    (``material``: a MaterialSoil with bulk_modulus and shear_modulus)."""
    s = np.asarray(stress, float).reshape(-1, 3, 3)
    p = np.trace(s, axis1=1, axis2=2) / 3.0
    dev = s - p[:, None, None] * np.eye(3)
    w = p**2 / (2.0 * material.bulk_modulus) + np.einsum("nij,nij->n", dev, dev) / (4.0 * material.shear_modulus)
    return float(np.sum(np.asarray(volume, float) * w))


def min_spacing(position, dim: int = 2) -> float:
    """Smallest distance between two particles [m] (k-d tree with scipy, else brute force)."""
    x = np.asarray(position, float)[:, :dim]
    try:
        from scipy.spatial import cKDTree  # noqa: PLC0415
    except ImportError:  # pragma: no cover - O(N^2) in row blocks
        best = np.inf
        for i in range(0, len(x), 512):
            d = np.sqrt(((x[i:i + 512, None] - x[None]) ** 2).sum(-1))
            d[np.arange(len(d)), i + np.arange(len(d))] = np.inf
            best = min(best, float(d.min()))
        return best
    d, _ = cKDTree(x).query(x, k=2)
    return float(d[:, 1].min())


def added_mass_coefficient(width: float, height: float, center, radius: float, h: float,
                           container: float | None = None) -> float:
    """Added-mass coefficient C_a = m_a/(rho pi R^2) of a circle of ``radius`` at ``center`` moving
    vertically in still fluid (2-D potential flow), inside the closed box [0, width] x [0, height]
    or, with ``container`` = R2, inside a circle of radius R2 about the same centre.

    The stream function psi is -(x - x_c) U on the body (U = 1), 0 on the walls, harmonic between
    (5-point Laplacian on nodes of spacing h; the body and walls are staircased, so the error is
    first order in h); m_a = rho int |grad psi|^2 dA. Closed form for the concentric container:
    C_a = (R2^2 + R^2)/(R2^2 - R^2). (scipy: an independent reference for the rising air pocket.)"""
    import scipy.sparse as sp  # noqa: PLC0415
    import scipy.sparse.linalg as spl  # noqa: PLC0415

    nx, ny = int(round(width / h)) + 1, int(round(height / h)) + 1
    X, Y = np.meshgrid(np.linspace(0.0, width, nx), np.linspace(0.0, height, ny), indexing="ij")
    r2 = (X - center[0]) ** 2 + (Y - center[1]) ** 2
    body = r2 <= radius * radius
    wall = np.zeros_like(body)
    wall[0, :] = wall[-1, :] = wall[:, 0] = wall[:, -1] = True
    if container is not None:
        wall |= r2 >= container * container
    value = np.where(body, -(X - center[0]), 0.0)
    free = ~(body | wall)
    index = -np.ones(free.shape, int)
    index[free] = np.arange(int(free.sum()))
    I, J = np.nonzero(free)
    k = index[I, J]
    rows, cols, data = [k], [k], [np.full(len(k), -4.0)]
    rhs = np.zeros(len(k))
    for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        nb = index[I + di, J + dj]
        ok = nb >= 0
        rows.append(k[ok])
        cols.append(nb[ok])
        data.append(np.ones(int(ok.sum())))
        np.add.at(rhs, k[~ok], -value[I[~ok] + di, J[~ok] + dj])
    A = sp.csc_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(len(k),) * 2)
    psi = value.copy()
    psi[free] = spl.spsolve(A, rhs)
    energy = 0.0
    for axis in (0, 1):  # edges of the grid with at least one end outside the body
        grad = np.diff(psi, axis=axis) / h
        a, b = (body[1:, :], body[:-1, :]) if axis == 0 else (body[:, 1:], body[:, :-1])
        out = (wall[1:, :] & wall[:-1, :]) if axis == 0 else (wall[:, 1:] & wall[:, :-1])
        energy += float((grad[~(a & b) & ~out] ** 2).sum()) * h * h
    return energy / (np.pi * radius * radius)
