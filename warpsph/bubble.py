"""A round air pocket released in a closed water tank (issue 5): its set-up, its rise, and the
potential-flow reference for its starting acceleration (tests/test_air.py, benchmarks/air_pocket.py).

Potential flow: a massless 2-D body starts at a = g (1 - eps)/(eps + C_a), eps = rho_a/rho_w, with
C_a the added-mass coefficient of the circle in its tank (analysis.added_mass_coefficient,
Richardson-extrapolated from h = R/50 and R/100). The rise is the air centroid's, fitted with
y0 + a t^2/2 over ``t_end`` (0.05 s: about three acoustic crossings of the tank at c_w = 25 m/s,
and a rise of ~0.2 R, the pocket still round).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

G = 9.81


@dataclass
class PocketRise:
    accel: float  # fitted starting acceleration [m/s^2]
    reference: float  # potential flow [m/s^2]
    added_mass: float  # C_a of the circle in the tank
    particles: int
    steps: int
    state: object  # the final State (for further checks)


def pocket_reference(width: float, height: float, center, radius: float, eps: float) -> tuple[float, float]:
    """(a, C_a): potential flow's starting acceleration [m/s^2] of a massless circle in the box."""
    from .analysis import added_mass_coefficient

    coarse, fine = (added_mass_coefficient(width, height, center, radius, h) for h in (radius / 50, radius / 100))
    c_a = 2 * fine - coarse
    return G * (1 - eps) / (eps + c_a), c_a


def pocket_rise(dx: float = 0.01, radius: float = 0.05, width: float = 0.3, height: float = 0.4,
                depth: float = 0.15, t_end: float = 0.05, samples: int = 10, device: str = "cpu",
                water=None, air=None) -> PocketRise:
    """Release a round air pocket (centre ``depth`` above the floor) in a closed tank of water
    (free-slip walls), both fluids hydrostatic; fit its centroid's rise with a t^2/2."""
    from .builder import ModelBuilder, tait_density_np
    from .config import MaterialAir, MaterialWater, SolverConfig
    from .geometry import lattice
    from .solver import Solver

    water = water or MaterialWater(sound_speed=25.0, artificial_viscosity=0.02, density_diffusion=0.1)
    air = air or MaterialAir(artificial_viscosity=0.02)
    b = ModelBuilder(2, dx, [0, 0], [width, height], gravity=[0.0, -G])
    b.add_water(water)
    b.add_air(air)
    x = lattice([0, 0], [width, height], dx, 2)
    inside = np.linalg.norm(x[:, :2] - [width / 2, depth], axis=1) < radius
    rho_w = water.density
    b.add_particles("water", x[~inside][:, :2], density=tait_density_np(rho_w * G * (height - x[~inside, 1]), water))
    b.add_particles("air", x[inside][:, :2],
                    density=tait_density_np(np.full(int(inside.sum()), rho_w * G * (height - depth)), air))
    b.add_wall_box([0, 0], [width, height], slip="free-slip")
    model = b.finalize(device)
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, -G]))
    state = model.state()
    solver.initialize(state)
    y0 = float(state.layers["air"].particle_position.numpy()[:, 1].mean())
    times, rise = [], []
    for k in range(1, samples + 1):
        t = t_end * k / samples
        solver.set_stop_time(state, t)
        while state.time_host() < t - 1e-12:
            solver.step(state, state)
        times.append(t)
        rise.append(float(state.layers["air"].particle_position.numpy()[:, 1].mean()) - y0)
    half_t2 = 0.5 * np.asarray(times) ** 2
    accel = float(np.dot(rise, half_t2) / np.dot(half_t2, half_t2))
    ref, c_a = pocket_reference(width, height, (width / 2, depth), radius, air.density / rho_w)
    return PocketRise(accel=accel, reference=ref, added_mass=c_a, particles=model.particle_count,
                      steps=state.step, state=state)


# Hysing et al. (2009), Int. J. Numer. Meth. Fluids 60:1259-1288, test case 1: a bubble of radius
# 0.25 centred at (0.5, 0.5) in a 1 x 2 box, rho 1000 / 100, mu 10 / 1, g = 0.98, sigma = 24.5
# (Re = 35, Eo = 10); no-slip top and bottom, free-slip sides; tracked to t = 3. Reference values
# (their converged TP2D solution, as commonly quoted; the paper's tables were not available here to
# check): largest rise velocity 0.2417 at t = 0.9239 (0.921-0.924 as quoted for their three codes; the test's
# 0.1 s window covers the spread), centroid height at t = 3 1.0813, smallest circularity 0.9013 at t = 1.9041.
HYSING1 = dict(rho_w=1000.0, rho_a=100.0, mu_w=10.0, mu_a=1.0, g=0.98, sigma=24.5, radius=0.25,
               center=(0.5, 0.5), width=1.0, height=2.0, t_end=3.0, v_max=0.2417, t_v_max=0.9239, y_end=1.0813,
               c_min=0.9013, t_c_min=1.9041)


def bubble_shape(x_light, x_heavy, dx: float) -> dict:
    """Shape of a 2-D bubble from its particles: circularity, area, perimeter and extent (Hysing et al. 2009).

    The colour c(x) = sum_light W / sum_all W (a Shepard sum with the cubic B-spline of length
    h = 2 dx, dx the particle spacing) is sampled on a grid of h/4 and the bubble is the largest
    closed region of c > 1/2 (contourpy's marching squares). With h = 1.3 dx the staircase of a
    lattice disc reads 0.990 at R = 10 dx and 0.987 at 20 dx; with 2 dx 0.997 at both, and ellipses
    up to 2.1:1 within 0.4 % of Ramanujan's perimeter at R = 20 dx (+0.6 % for 2.1:1 at R = 10 dx,
    whose ends are rounded off by the 4 dx support; tests/test_bubble_shape.py). Circularity = pi d_a / P_b, with d_a the diameter of the
    circle of the region's area and P_b its perimeter: 1 for a circle, smaller as it deforms (Hysing's
    benchmark quantity, their minimum 0.9013 at t = 1.9041 for test case 1)."""
    import contourpy  # noqa: PLC0415 (matplotlib's dependency)
    from scipy.spatial import cKDTree  # noqa: PLC0415

    from .smoothing import cubic_w_np

    light = np.asarray(x_light, float)[:, :2]
    heavy = np.asarray(x_heavy, float)[:, :2]
    if len(light) == 0:
        raise ValueError("bubble_shape: no region of colour > 1/2 (no light particles)")
    h = 2.0 * dx
    g = 0.25 * h
    lo, hi = light.min(0) - 3 * h, light.max(0) + 3 * h
    xs, ys = np.arange(lo[0], hi[0] + g, g), np.arange(lo[1], hi[1] + g, g)
    X, Y = np.meshgrid(xs, ys)
    nodes = cKDTree(np.c_[X.ravel(), Y.ravel()])

    def weight_sum(points):
        d = nodes.sparse_distance_matrix(cKDTree(points), 2 * h, output_type="coo_matrix")
        return np.bincount(d.row, weights=cubic_w_np(d.data, h, 2), minlength=X.size)

    wl = weight_sum(light)
    total = wl + weight_sum(heavy)
    colour = np.where(total > 0, wl / np.where(total > 0, total, 1.0), 0.0).reshape(X.shape)
    loops = [ln for ln in contourpy.contour_generator(xs, ys, colour).lines(0.5) if len(ln) > 3]
    if not loops:
        raise ValueError("bubble_shape: no region of colour > 1/2 (the light particles are too scattered)")
    areas = [0.5 * abs(np.dot(ln[:, 0], np.roll(ln[:, 1], 1)) - np.dot(ln[:, 1], np.roll(ln[:, 0], 1)))
             for ln in loops]
    k = int(np.argmax(areas))
    ln, area = loops[k], areas[k]
    perimeter = float(np.linalg.norm(np.diff(np.vstack([ln, ln[:1]]), axis=0), axis=1).sum())
    return dict(circularity=float(2 * np.sqrt(np.pi * area) / perimeter), area=float(area), perimeter=perimeter,
                x_min=float(ln[:, 0].min()), x_max=float(ln[:, 0].max()), y_min=float(ln[:, 1].min()),
                y_max=float(ln[:, 1].max()), loops=len(loops))


def hysing_curves():
    """Hysing et al. (2009) case 1 reference curves read off their figures (warpsph/data/hysing_case1.csv):
    (t_y, y_c, t_v, v_c), 11 points each from t = 0.25 to 2.75."""
    from importlib import resources

    with resources.files("warpsph").joinpath("data/hysing_case1.csv").open() as fh:
        data = np.loadtxt([ln for ln in fh if ln.strip() and ln.strip()[0].isdigit()], delimiter=",")
    return data[:, 0], data[:, 1], data[:, 2], data[:, 3]


@dataclass
class BubbleRise:
    times: np.ndarray  # [s]
    centroid: np.ndarray  # y of the air's centroid (the area-weighted mean of its particles) [m]
    velocity: np.ndarray  # mean vertical velocity of the air particles [m/s]
    particles: int
    steps: int
    wall: float  # [s] of the run (the shape measure excluded)
    circularity: np.ndarray | None = None  # bubble_shape's, at each sample (track_air with shape=True)
    spacing: np.ndarray | None = None  # the air particles' median nearest-neighbour distance / dx (same)

    def summary(self) -> dict:
        k = int(np.argmax(self.velocity))
        ref = HYSING1
        out = dict(v_max=float(self.velocity[k]), t_v_max=float(self.times[k]), y_end=float(self.centroid[-1]),
                   v_max_error=float(self.velocity[k] / ref["v_max"] - 1.0),
                   y_end_error=float((self.centroid[-1] - ref["y_end"]) / (ref["y_end"] - ref["center"][1])),
                   particles=self.particles, steps=self.steps, wall=self.wall)
        t_y, y_c, t_v, v_c = hysing_curves()
        in_run = t_y <= self.times[-1] + 1e-9
        if in_run.any():  # the curves' errors: largest centroid lag, rms of the relative velocity error
            dy = np.interp(t_y[in_run], self.times, self.centroid) - y_c[in_run]
            dv = np.interp(t_v[in_run], self.times, self.velocity) / v_c[in_run] - 1.0
            out.update(y_curve_max=float(dy[np.argmax(np.abs(dy))]), v_curve_rms=float(np.sqrt(np.mean(dv * dv))),
                       v_curve_late=float(np.mean(dv[t_v[in_run] > 2.0])) if (t_v[in_run] > 2.0).any() else None)
        if self.circularity is not None:
            j = int(np.argmin(self.circularity))
            out.update(c_min=float(self.circularity[j]), t_c_min=float(self.times[j]),
                       c_end=float(self.circularity[-1]), c_min_error=float(self.circularity[j] - ref["c_min"]))
        if self.spacing is not None:  # pairing (benchmarks/pairing.py): a lattice keeps ~1
            out.update(spacing_min=float(self.spacing.min()), spacing_end=float(self.spacing[-1]))
        return out


def rising_bubble(dx: float = 0.025, t_end: float = 3.0, samples: int = 60, device: str = "cpu",
                  sound_speed: float = 15.0, progress=None, overrides: dict | None = None) -> BubbleRise:
    """Hysing et al. (2009) test case 1 (HYSING1): the built-in scene ``rising-bubble`` at spacing dx.

    The heavy fluid is a water layer (rho 1000, nu = mu/rho = 0.01), the light one an air layer
    (rho 100, nu 0.01, gamma 1.4), both weakly compressible: c_w = ``sound_speed`` (>= 10 x
    sqrt(g H) = 14 m/s) and the light fluid's c chosen for the same stiffness B = rho c^2/gamma
    (c_a = c_w sqrt(10 x 1.4/7)), so the interface's pair pressure sees two equally stiff fluids.
    Both start hydrostatic from the lid. The rise velocity is the mean vertical velocity of the air
    particles and the centroid their mean height (equal volumes on one lattice: the area-weighted
    means of the benchmark). ``overrides`` {"section.field": value} are set on the scene last (e.g.
    {"air.surface_tension": 22.05}) and checked with it."""
    from .config import rechecked
    from .params import ConfigError
    from .scenes import builtin_scene
    from .simulation import Simulation

    sc = builtin_scene("rising-bubble")
    sc.solver.dx = dx
    sc.solver.t_end = t_end
    sc.water.sound_speed = sound_speed
    sc.air.sound_speed = float(sound_speed * np.sqrt(sc.water.density / sc.air.density * sc.air.gamma
                                                     / sc.water.gamma))
    for key, value in (overrides or {}).items():
        section, _, field = key.partition(".")
        part = getattr(sc, section, None)
        if part is None or not hasattr(part, field):
            raise ConfigError(f"{key}: no such scene field (give section.field, e.g. air.surface_tension)")
        old = getattr(part, field)
        try:
            if isinstance(old, bool):  # bool("false") is True: take the words only
                value = {"true": True, "false": False}[str(value).lower()]
            setattr(part, field, type(old)(value) if old is not None else value)
        except (TypeError, ValueError, KeyError):
            raise ConfigError(f"{key} = {value!r}: must be a {type(old).__name__} like its default {old!r}") from None
    return track_air(Simulation(rechecked(sc), device), t_end, samples, progress, shape=True)


def track_air(sim, t_end: float, samples: int, progress=None, from_start: bool = False,
              shape: bool = False) -> BubbleRise:
    """Advance ``sim`` to t_end, sampling the air layer's centroid height (mean of its particles:
    one lattice, equal volumes) and mean vertical velocity at ``samples`` equal steps (and at its
    start time if ``from_start``), and with ``shape`` the bubble's circularity against the water
    (bubble_shape) and the air's median nearest-neighbour spacing (both kept out of ``wall``);
    ``progress(t, y, v)`` after each sample."""
    import time

    times, ys, vs, cs, nn = [], [], [], [], []
    t0 = time.perf_counter()
    measuring = 0.0

    def sample(t):
        nonlocal measuring
        air = sim.state.layers["air"]
        times.append(t)
        xa = air.particle_position.numpy()
        ys.append(float(xa[:, 1].mean()))
        vs.append(float(air.particle_velocity.numpy()[:, 1].mean()))
        if shape:
            t1 = time.perf_counter()
            xw = sim.state.layers["water"].particle_position.numpy()
            cs.append(bubble_shape(xa, xw, sim.scene.solver.dx)["circularity"])
            from scipy.spatial import cKDTree

            pts = xa[:, :2]
            nn.append(float(np.median(cKDTree(pts).query(pts, k=2)[0][:, 1])) / sim.scene.solver.dx)
            measuring += time.perf_counter() - t1

    if from_start:
        sample(sim.state.time_host())
    for k in range(1, samples + 1):
        t = t_end * k / samples
        sim.advance_to(t)
        sample(t)
        if progress is not None:
            progress(t, ys[-1], vs[-1])
    return BubbleRise(np.asarray(times), np.asarray(ys), np.asarray(vs), sim.model.particle_count,
                      sim.state.step, time.perf_counter() - t0 - measuring, np.asarray(cs) if shape else None,
                      np.asarray(nn) if shape else None)
