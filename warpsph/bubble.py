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
# 0.1 s window covers the spread), centroid height at t = 3 1.0813.
HYSING1 = dict(rho_w=1000.0, rho_a=100.0, mu_w=10.0, mu_a=1.0, g=0.98, sigma=24.5, radius=0.25,
               center=(0.5, 0.5), width=1.0, height=2.0, t_end=3.0, v_max=0.2417, t_v_max=0.9239, y_end=1.0813)


@dataclass
class BubbleRise:
    times: np.ndarray  # [s]
    centroid: np.ndarray  # y of the air's centroid (the area-weighted mean of its particles) [m]
    velocity: np.ndarray  # mean vertical velocity of the air particles [m/s]
    particles: int
    steps: int
    wall: float  # [s]

    def summary(self) -> dict:
        k = int(np.argmax(self.velocity))
        ref = HYSING1
        return dict(v_max=float(self.velocity[k]), t_v_max=float(self.times[k]), y_end=float(self.centroid[-1]),
                    v_max_error=float(self.velocity[k] / ref["v_max"] - 1.0),
                    y_end_error=float((self.centroid[-1] - ref["y_end"]) / (ref["y_end"] - ref["center"][1])),
                    particles=self.particles, steps=self.steps, wall=self.wall)


def rising_bubble(dx: float = 0.025, t_end: float = 3.0, samples: int = 60, device: str = "cpu",
                  sound_speed: float = 15.0, progress=None) -> BubbleRise:
    """Hysing et al. (2009) test case 1 (HYSING1): the built-in scene ``rising-bubble`` at spacing dx.

    The heavy fluid is a water layer (rho 1000, nu = mu/rho = 0.01), the light one an air layer
    (rho 100, nu 0.01, gamma 1.4), both weakly compressible: c_w = ``sound_speed`` (>= 10 x
    sqrt(g H) = 14 m/s) and the light fluid's c chosen for the same stiffness B = rho c^2/gamma
    (c_a = c_w sqrt(10 x 1.4/7)), so the interface's pair pressure sees two equally stiff fluids.
    Both start hydrostatic from the lid. The rise velocity is the mean vertical velocity of the air
    particles and the centroid their mean height (equal volumes on one lattice: the area-weighted
    means of the benchmark)."""
    from .config import rechecked
    from .scenes import builtin_scene
    from .simulation import Simulation

    sc = builtin_scene("rising-bubble")
    sc.solver.dx = dx
    sc.solver.t_end = t_end
    sc.water.sound_speed = sound_speed
    sc.air.sound_speed = float(sound_speed * np.sqrt(sc.water.density / sc.air.density * sc.air.gamma
                                                     / sc.water.gamma))
    return track_air(Simulation(rechecked(sc), device), t_end, samples, progress)


def track_air(sim, t_end: float, samples: int, progress=None, from_start: bool = False) -> BubbleRise:
    """Advance ``sim`` to t_end, sampling the air layer's centroid height (mean of its particles:
    one lattice, equal volumes) and mean vertical velocity at ``samples`` equal steps (and at its
    start time if ``from_start``); ``progress(t, y, v)`` after each sample."""
    import time

    times, ys, vs = [], [], []
    t0 = time.perf_counter()

    def sample(t):
        air = sim.state.layers["air"]
        times.append(t)
        ys.append(float(air.particle_position.numpy()[:, 1].mean()))
        vs.append(float(air.particle_velocity.numpy()[:, 1].mean()))

    if from_start:
        sample(sim.state.time_host())
    for k in range(1, samples + 1):
        t = t_end * k / samples
        sim.advance_to(t)
        sample(t)
        if progress is not None:
            progress(t, ys[-1], vs[-1])
    return BubbleRise(np.asarray(times), np.asarray(ys), np.asarray(vs), sim.model.particle_count,
                      sim.state.step, time.perf_counter() - t0)
