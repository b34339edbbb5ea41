"""Air escaping from a submerged soil layer (issue 5): the built-in scene ``air-escape`` and its
Darcy reference (tests/test_air_soil.py, benchmarks/air_escape.py).

Reference: a round inclusion of a light fluid a (air) of radius R in a saturated porous medium of
fluid w (water), both in Darcy flow through the same pores, no capillary pressure. With the
potentials Phi_f = p + rho_f g y and mobilities lambda_f = kappa/mu_f, q_f = -lambda_f grad Phi_f,
the flow outside is a dipole Phi_w = A cos(theta)/r and inside uniform, Phi_a = B r cos(theta);
p continuous and q.n = n U cos(theta) on r = R (the interface moving at U) give

    U = (k/n) (1 - rho_a/rho_w)/(1 + mu_a/mu_w),   k = kappa rho_w g/mu_w,

for every theta: the circle translates unchanged (the 2-D Darcy analogue of a Hele-Shaw bubble),
the air inside moves at U too. Far from walls; a wall at distance L changes U by O(R^2/L^2).
"""

from __future__ import annotations

import numpy as np

from .bubble import BubbleRise, track_air


def darcy_rise_speed(k: float, porosity: float, rho_w: float, rho_a: float, nu_w: float, nu_a: float) -> float:
    """U = (k/n) (1 - rho_a/rho_w)/(1 + mu_a/mu_w) [m/s] (module docstring), mu = rho nu."""
    return k / porosity * (1.0 - rho_a / rho_w) / (1.0 + rho_a * nu_a / (rho_w * nu_w))


def scene_rise_speed(scene) -> float:
    """darcy_rise_speed for a scene's soil, water and air (nu_w: the one k is defined with)."""
    from .solver_coupling import WATER_KINEMATIC_VISCOSITY

    return darcy_rise_speed(scene.soil.permeability, scene.soil.porosity, scene.water.density, scene.air.density,
                            WATER_KINEMATIC_VISCOSITY, scene.air.viscosity)


def air_escape(dx: float = 0.005, t_end: float = 1.0, samples: int = 20, device: str = "cpu",
               scene=None, progress=None) -> BubbleRise:
    """Run the built-in scene ``air-escape`` (or ``scene``) at spacing dx; sample the air's
    centroid height (mean of its particles: one lattice, equal volumes) and mean vertical
    velocity (BubbleRise; its ``summary`` compares with Hysing's bubble, not used here)."""
    from .config import rechecked
    from .scenes import builtin_scene
    from .simulation import Simulation

    sc = scene if scene is not None else builtin_scene("air-escape")
    sc.solver.dx = dx
    sc.solver.t_end = t_end
    return track_air(Simulation(rechecked(sc), device), t_end, samples, progress, from_start=True)


def darcy_pocket_reference(width: float, soil_top: float, water_top: float, center, radius: float, k: float,
                           porosity: float, rho_w: float, rho_a: float, nu_w: float, nu_a: float,
                           cells: int = 40, g: float = 9.81) -> float:
    """The pocket's starting rise speed U [m/s] in its tank, by an independent finite-volume solve
    (scipy sparse) of steady two-fluid Darcy flow through the rigid soil [0, width] x [0, soil_top]:

        div q = 0,  q = -lambda (grad p + rho g e_y),  lambda = k/(rho_w g) (mu_w/mu),

    lambda and rho the air's inside the circle and the water's outside (p continuous: no capillary
    pressure), no flux through the floor and the sides, and p = rho_w g (water_top - soil_top) on the
    soil's top (free water above it: no resistance). U = mean q_y over the circle / n. ``cells`` per
    radius; Richardson-extrapolated from ``cells`` and 2 ``cells`` (the circle is staircased: first
    order). Far from walls this tends to darcy_rise_speed."""
    def solve(c_per_r: int) -> float:
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla

        h = radius / c_per_r
        nx, ny = int(round(width / h)), int(round(soil_top / h))
        xc = (np.arange(nx) + 0.5) * width / nx
        yc = (np.arange(ny) + 0.5) * soil_top / ny
        hx, hy = width / nx, soil_top / ny
        X, Y = np.meshgrid(xc, yc, indexing="ij")
        air = (X - center[0]) ** 2 + (Y - center[1]) ** 2 < radius**2
        lam_w = k / (rho_w * g)
        lam = np.where(air, lam_w * (rho_w * nu_w) / (rho_a * nu_a), lam_w)
        rho = np.where(air, rho_a, rho_w)
        idx = np.arange(nx * ny).reshape(nx, ny)
        rows, cols, vals, rhs = [], [], [], np.zeros(nx * ny)

        def faces(a, b, la, lb, ra, rb, d, grav):
            """Faces from cells a to cells b (index arrays; d: distance). The flux a -> b is
            q = c (p_a - p_b) - lam_f rho_f g grav, c = lam_f/d; each cell's outgoing fluxes sum to 0."""
            lf = 2.0 * la * lb / (la + lb)
            c = lf / d
            s = lf * 0.5 * (ra + rb) * g * grav
            rows.extend([a, a, b, b])
            cols.extend([a, b, b, a])
            vals.extend([c, -c, c, -c])
            np.add.at(rhs, a, s)
            np.add.at(rhs, b, -s)

        faces(idx[:-1].ravel(), idx[1:].ravel(), lam[:-1].ravel(), lam[1:].ravel(), rho[:-1].ravel(),
              rho[1:].ravel(), hx, 0.0)
        faces(idx[:, :-1].ravel(), idx[:, 1:].ravel(), lam[:, :-1].ravel(), lam[:, 1:].ravel(),
              rho[:, :-1].ravel(), rho[:, 1:].ravel(), hy, 1.0)
        p_top = rho_w * g * (water_top - soil_top)
        top = idx[:, -1]  # the top faces: p = p_top half a cell above the last centres
        c = lam[:, -1] / (0.5 * hy)
        rows.append(top)
        cols.append(top)
        vals.append(c)
        rhs[top] += c * p_top + lam[:, -1] * rho[:, -1] * g
        rows, cols, vals = (np.concatenate(v) for v in (rows, cols, vals))
        A = sp.csr_matrix((vals, (rows, cols)), shape=(nx * ny, nx * ny))
        p = spla.spsolve(A.tocsc(), rhs).reshape(nx, ny)
        # q_y at the faces between rows, averaged onto the cells inside the circle
        lf = 2.0 * lam[:, :-1] * lam[:, 1:] / (lam[:, :-1] + lam[:, 1:])
        rf = 0.5 * (rho[:, :-1] + rho[:, 1:])
        qf = -lf * ((p[:, 1:] - p[:, :-1]) / hy + rf * g)
        qc = np.zeros_like(p)
        qc[:, 1:-1] = 0.5 * (qf[:, :-1] + qf[:, 1:])
        return float(qc[air].mean() / porosity)

    coarse, fine = solve(cells), solve(2 * cells)
    return 2.0 * fine - coarse


def scene_pocket_reference(scene, cells: int = 20) -> float:
    """darcy_pocket_reference for the built-in ``air-escape`` geometry of ``scene`` (its soil block,
    its water block's top and its air block, taken round)."""
    from .solver_coupling import WATER_KINEMATIC_VISCOSITY

    soil = next(b for b in scene.block if b.layer == "soil")
    water = next(b for b in scene.block if b.layer == "water")
    air = next(b for b in scene.block if b.layer == "air")
    center = [(air.lo[0] + air.hi[0]) / 2, (air.lo[1] + air.hi[1]) / 2]
    radius = (air.hi[0] - air.lo[0]) / 2
    return darcy_pocket_reference(scene.domain.hi[0] - scene.domain.lo[0], soil.hi[1], water.hi[1], center, radius,
                                  scene.soil.permeability, scene.soil.porosity, scene.water.density,
                                  scene.air.density, WATER_KINEMATIC_VISCOSITY, scene.air.viscosity, cells)
