"""Water validation cases (VALIDATION.md 1-4) at CI size, plus the thin plate and graph capture.

Tolerances are tied to the discretisation; the sources named in each test. At
h = 1.3 dx the cubic spline's lattice gradient moment sum_b V_b x_ab (x) grad W
is 1.0105 I (a 1 % operator error, see test_smoothing), and the hydrostatic
initial density differs from the lattice density rho0 = m/dx^d by up to
rho0 g H/(rho0 c0^2) = (sqrt(gH)/c0)^2 = 1 % at c0 = 10 sqrt(gH); together they
bound the expected WCSPH hydrostatic pressure error at ~2 %.
"""

from __future__ import annotations

import numpy as np
import pytest

import warpsph
from warpsph import analysis as A
from warpsph.builder import ModelBuilder
from warpsph.builder import tait_density_np
from warpsph.config import MaterialWater, SolverConfig
from warpsph.geometry import lattice
from warpsph.simulation import Simulation
from warpsph.solver import Solver

G = 9.81


def _scene(name, **solver):
    sc = warpsph.builtin_scene(name)
    for k, v in solver.items():
        setattr(sc.solver, k, v)
    return sc


@pytest.mark.parametrize("n", [10, 20])
def test_hydrostatic_tank(n, device):
    """Case 1: p(y) = rho0 g (H - y) after settling; spurious speed; no wall crossing."""
    H, W = 0.5, 0.5
    sim = Simulation(_scene("hydrostatic", dx=H / n), device)
    sim.advance_to(2.0)
    f = sim.frame().layers["water"]
    x, y = f["position"][:, 0], f["position"][:, 1]
    err = A.relative_l2(f["pressure"], A.hydrostatic_pressure(y, H))
    vmax = np.linalg.norm(f["velocity"], axis=1).max() / np.sqrt(G * H)
    # ~2 % expected (module docstring) -> 3 %; measured 1.2 % at n = 10 and 20
    assert err < 0.03, err
    # spurious currents of WCSPH at Mach 0.1: measured 0.5-1 % of sqrt(gH)
    assert vmax < 0.02, vmax
    # no particle crosses a wall: all inside the box interior [0, W] x [0, inf)
    assert x.min() > 0.0 and x.max() < W and y.min() > 0.0


@pytest.mark.parametrize("n", [10, 20])
def test_poiseuille_profile(n, device):
    """Case 2: start-up Poiseuille (Morris et al. 1997) against the series solution.

    Errors relative to u_max = F L^2/(8 nu). Measured (CPU): n = 10: L2 0.63 %,
    1.1 %, 1.7 % at t = 0.0225, 0.1125, 1 s; n = 20: 0.17 %, 0.32 %, 0.49 %.
    Tolerance: the measured value at n = 10 times (n/10)^-1.5 (the order seen over
    n = 10, 20, 40 is 1.6-1.9) with a 1.5 safety factor for CPU/GPU rounding.
    """
    sim = Simulation(_scene("poiseuille", dx=1e-3 / n), device)
    measured_n10 = {0.0225: 0.0063, 0.1125: 0.0113, 1.0: 0.0172}
    for t, e10 in measured_n10.items():
        sim.advance_to(t)
        f = sim.frame().layers["water"]
        l2, linf = A.poiseuille_errors(f["position"], f["velocity"], t)
        bound = 1.5 * e10 * (n / 10) ** -1.5
        assert l2 < bound, (t, l2, bound)
        assert linf < 2.5 * bound, (t, linf)


def test_poiseuille_convergence():
    """Observed order of the steady-profile error over n = 10, 20 is > 1.5 (measured 1.8)."""
    errs = []
    for n in (10, 20):
        sim = Simulation(_scene("poiseuille", dx=1e-3 / n), "cpu")
        sim.advance_to(0.3)
        f = sim.frame().layers["water"]
        errs.append(A.poiseuille_errors(f["position"], f["velocity"], 0.3)[0])
    order = np.log2(errs[0] / errs[1])
    assert order > 1.5, (errs, order)


def test_dam_break_front():
    """Case 3: front Z = x/L against Koshizuka & Oka (1996) to T = 3.1, at dx = L/20.

    Inviscid WCSPH leads this experiment (its gate takes time to lift): the lead
    at T = 2.72 measured here is 19 % at L/20, 20 % at L/25 and 18 % at L/50
    (resolution changes it by ~2 %), 9 % on average over the data points. The
    test bounds the mean relative error over the data points by
    12 % and the largest by 25 %, and requires the front never to lag the
    experiment by more than 5 % (the simulated release is instantaneous).
    Also checks mass (particle count) and that no energy is created.
    """
    L = 0.146
    sc = _scene("dam-break", dx=L / 20)
    sim = Simulation(sc, "cpu")
    Tref, Zref = A.dam_break_reference()
    scale = np.sqrt(2 * G / L)
    Z = []
    lm = sim.model.layers["water"]
    f0 = sim.frame().layers["water"]
    e0 = lm.particle_mass * G * f0["position"][:, 1].sum()
    for T in Tref:
        sim.advance_to(T / scale)
        f = sim.frame().layers["water"]
        Z.append(A.dam_break_front(f["position"], sc.solver.dx) / L)
        # potential + kinetic energy never above the initial potential energy
        e = lm.particle_mass * G * f["position"][:, 1].sum() + A.kinetic_energy(f["velocity"], lm.particle_mass)
        assert e <= e0 * (1 + 1e-3)
    rel = (np.array(Z) - Zref) / Zref
    assert np.mean(np.abs(rel)) < 0.12, rel
    assert np.abs(rel).max() < 0.25, rel
    assert rel.min() > -0.05, rel
    assert len(f["position"]) == lm.count


def test_still_water_long_run():
    """Case 4 (CI length): 1e4 steps of the n = 10 tank; bounded kinetic energy and pressure drift.

    Bounds: kinetic energy below 1e-4 of the potential-energy scale m g H N
    (a spurious speed of 1.4 % of sqrt(gH)), not growing (the last quarter's peak
    below 2x the first quarter's), and the mean pressure within 2 % of
    rho0 g H/2 (the same error budget as the hydrostatic test).
    """
    H = 0.5
    sc = _scene("still-water", dx=H / 10, max_steps=10000)
    sim = Simulation(sc, "cpu")
    lm = sim.model.layers["water"]
    scale = lm.particle_mass * G * H * lm.count
    ke, pm = [], []
    while sim.state.step < sc.solver.max_steps:
        sim.advance_to(sim.state.time_host() + 0.25)
        f = sim.frame().layers["water"]
        ke.append(A.kinetic_energy(f["velocity"], lm.particle_mass) / scale)
        pm.append(f["pressure"].mean())
    ke = np.array(ke)
    q = max(1, len(ke) // 4)
    assert ke.max() < 1e-4, ke.max()
    assert ke[-q:].max() < 2 * ke[:q].max() + 1e-7, (ke[:q], ke[-q:])
    assert abs(np.mean(pm[-q:]) / (1000 * G * H / 2) - 1) < 0.02, pm[-q:]


def test_thin_plate_holds_two_levels(device):
    """A sheet pile one particle spacing thick splits a tank into 0.4 m and 0.2 m of water.

    Reference: each side stays hydrostatic with its own depth (no pressure leaks
    through the plate), every particle stays on its side (none crosses), and each
    side's level stays within dx/2 of its start.
    """
    dx = 0.025
    b = ModelBuilder(2, dx, [0, 0], [0.625, 0.6])
    b.add_water(MaterialWater(sound_speed=20.0, artificial_viscosity=0.05, density_diffusion=0.1))
    b.add_block("water", [0, 0], [0.3, 0.4])
    b.add_block("water", [0.325, 0], [0.625, 0.2])
    b.add_wall_box([0, 0], [0.625, 0.6], open_sides=["y+"])
    b.add_wall_plate([0.3125, 0.0], [0.3125, 0.6], thickness=dx)
    model = b.finalize(device)
    solver = Solver(model, SolverConfig(dx=dx))
    state = model.state()
    solver.initialize(state)
    x0 = state.layers["water"].particle_position.numpy()[:, 0].copy()
    solver.set_stop_time(state, 1.0)
    while state.time_host() < 1.0 - 1e-9:
        for _ in range(100):
            solver.step(state, state)
    ls = state.layers["water"]
    order = np.argsort(ls.particle_id.numpy())
    x = ls.particle_position.numpy()[order]
    p = ls.particle_pressure.numpy()[order]
    left0 = x0 < 0.3125
    assert np.all((x[:, 0] < 0.3) == left0), "a particle crossed the plate"
    for side, depth in ((left0, 0.4), (~left0, 0.2)):
        y = x[side, 1]
        assert abs(y.max() + dx / 2 - depth) < dx / 2, (depth, y.max())
        assert A.relative_l2(p[side], A.hydrostatic_pressure(y, depth)) < 0.03


def test_thick_plate_tip_in_still_water():
    """A plate 6 dx thick ending in still water: nothing moves the water, so the water under the
    tip stays still and no particle enters the plate. With ghosts only 3 dx deep behind each face,
    a point below the tip saw a hole behind the tip's middle and a particle was drawn into it
    (measured: 0.35 / 0.07 m/s near the tip at t = 0.02 / 0.2 s); with the ghosts through the whole
    thickness 0.0018 / 0.0022 m/s (the tank's start-up sloshing elsewhere: 0.02 m/s). Bound: 0.01 m/s
    near the tip at every check, no particle inside the plate."""
    dx = 0.02
    b = ModelBuilder(2, dx, [0, 0], [0.6, 0.5])
    b.add_water(MaterialWater(sound_speed=20.0, artificial_viscosity=0.05, density_diffusion=0.1))
    b.add_block("water", [0, 0], [0.6, 0.4])
    b.add_wall_box([0, 0], [0.6, 0.5], open_sides=["y+"])
    b.add_wall_plate([0.3, 0.16], [0.3, 0.5], thickness=6 * dx)
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx))
    state = model.state()
    solver.initialize(state)
    for t in (0.02, 0.05, 0.1, 0.2):
        solver.set_stop_time(state, t)
        while state.time_host() < t - 1e-9:
            for _ in range(20):
                solver.step(state, state)
        ls = state.layers["water"]
        x, v = ls.particle_position.numpy(), np.linalg.norm(ls.particle_velocity.numpy(), axis=1)
        tip = np.linalg.norm(x[:, :2] - [0.3, 0.16], axis=1) < 3 * dx
        assert v[tip].max() < 0.01, (t, v[tip].max())
        inside = (np.abs(x[:, 0] - 0.3) < 3 * dx - 1e-6) & (x[:, 1] > 0.16 + 1e-6)
        assert not inside.any(), x[inside]


def test_graph_capture_matches_direct_steps():
    """The captured step (CPU record/replay) gives bit-identical results to direct launches."""
    sc = _scene("hydrostatic", dx=0.05)
    a = Simulation(sc, "cpu", graph=False)
    b = Simulation(sc, "cpu", graph=True)
    a.advance_to(0.05)
    b.advance_to(0.05)
    assert a.state.step == b.state.step
    fa, fb = a.frame().layers["water"], b.frame().layers["water"]
    np.testing.assert_array_equal(fa["position"], fb["position"])
    np.testing.assert_array_equal(fa["pressure"], fb["pressure"])


def test_polyline_tank_is_hydrostatic():
    """A V-shaped tank whose walls are one polyline (two slopes meeting at a corner).

    Reference: p = rho0 g (H - y) in the water (same error budget as the box
    tank, 3 %; measured 0.7-1.0 %), no particle below the polyline, and the
    level unchanged within dx/2. The 56-degree walls are off the lattice axes,
    so this exercises the polyline ghost placement and its corner handling.
    """
    dx, H = 0.025, 0.4
    b = ModelBuilder(2, dx, [0.0, 0.0], [0.8, 0.6])
    b.add_water(MaterialWater(sound_speed=20.0, artificial_viscosity=0.05, density_diffusion=0.1))
    # V: from (0, 0.6) down to (0.4, 0.0) up to (0.8, 0.6); fluid above (on the left of travel)
    poly = [[0.0, 0.6], [0.4, 0.0], [0.8, 0.6]]
    lat = lattice([0, 0], [0.8, H], dx, 2)
    # the fluid fills every lattice site in front of the wall, the ghosts every one behind
    # it (no holes: a gap of ~dx between them starts a violent transient, 390 % error)
    above = lat[:, 1] > np.abs(lat[:, 0] - 0.4) * 1.5
    b.add_particles("water", lat[above])
    b.add_wall_polyline(poly, fluid_side="left")
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx))
    state = model.state()
    # hydrostatic start: rho from p = rho0 g (H - y)
    x0 = state.layers["water"].particle_position.numpy()

    state.layers["water"].particle_density.assign(
        tait_density_np(A.hydrostatic_pressure(x0[:, 1], H), model.layers["water"].material).astype(np.float32))
    solver.initialize(state)
    solver.set_stop_time(state, 1.0)
    while state.time_host() < 1.0 - 1e-9:
        for _ in range(100):
            solver.step(state, state)
    ls = state.layers["water"]
    x = ls.particle_position.numpy()
    depth = x[:, 1] - np.abs(x[:, 0] - 0.4) * 1.5  # height above the V
    assert depth.min() > 0.0, depth.min()
    assert abs(x[:, 1].max() + dx / 2 - H) < dx / 2
    assert A.relative_l2(ls.particle_pressure.numpy(), A.hydrostatic_pressure(x[:, 1], H)) < 0.03


def _periodic_box(device, seed=0):
    """A doubly periodic box of water with a random velocity field (no walls, no gravity)."""
    dx = 0.05
    b = ModelBuilder(2, dx, [0.0, 0.0], [1.0, 1.0], gravity=(0.0, 0.0), periodic=[True, True])
    b.add_water(MaterialWater(sound_speed=10.0, viscosity=1e-3, artificial_viscosity=0.1, density_diffusion=0.1))
    rng = np.random.default_rng(seed)
    pts = lattice([0, 0], [1, 1], dx, 2)
    b.add_particles("water", pts, rng.normal(0.0, 0.3, (len(pts), 2)))
    model = b.finalize(device)
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, 0.0]))
    return model, solver


def test_momentum_conserved_periodic_box(device):
    """Pairwise antisymmetric forces: total momentum of a periodic box is constant.

    Reference: sum_a m v_a at t = 0. Bound: float32 round-off of N terms of size
    m |v|, ~ sqrt(N) 6e-8 per step, over 200 steps -> 1e-5 of N m v_rms.
    """
    model, solver = _periodic_box(device)
    state = model.state()
    solver.initialize(state)
    m = model.layers["water"].particle_mass
    v0 = state.layers["water"].particle_velocity.numpy().astype(np.float64)
    p0 = m * v0.sum(axis=0)
    solver.set_stop_time(state, 1.0e9)
    for _ in range(200):
        solver.step(state, state)
    v = state.layers["water"].particle_velocity.numpy().astype(np.float64)
    scale = m * len(v) * np.sqrt((v0**2).sum(axis=1).mean())
    assert np.abs(m * v.sum(axis=0) - p0).max() < 1e-5 * scale
    assert np.abs(v - v0).max() > 1e-3  # the flow did evolve (the test is not vacuous)


def test_step_into_other_state_matches_in_place():
    """step(state_in, state_out) with two states equals stepping one state in place."""
    model, solver = _periodic_box("cpu")
    a = model.state()
    solver.initialize(a)
    b_in, b_out = model.state(), model.state()
    solver.initialize(b_in)
    solver.set_stop_time(a, 1e9)
    solver.set_stop_time(b_in, 1e9)
    for _ in range(3):
        solver.step(a, a)
        solver.step(b_in, b_out)
        b_in, b_out = b_out, b_in
    la, lb = a.layers["water"], b_in.layers["water"]
    np.testing.assert_array_equal(la.particle_position.numpy(), lb.particle_position.numpy())
    np.testing.assert_array_equal(la.particle_velocity.numpy(), lb.particle_velocity.numpy())
    assert a.time_host() == b_in.time_host() and a.step == b_in.step == 3


def test_hydrostatic_tank_3d():
    """Case 1 in 3-D (same code, C_3 = 3/(2 pi)): p = rho0 g (H - y) within the 3 % budget
    (3-D lattice gradient moment at h = 1.3 dx: 0.9935, plus the 1 % density mismatch).
    Measured at H/dx = 8, t = 0.5 s: 2.1 % (4.6 % at H/dx = 6, where the truncated
    support at the surface and the five walls covers most particles)."""
    H, dx = 0.3, 0.0375
    b = ModelBuilder(3, dx, [0, 0, 0], [0.3, 0.45, 0.3])
    b.add_water(MaterialWater(sound_speed=10 * np.sqrt(G * H), artificial_viscosity=0.05, density_diffusion=0.1))
    b.add_block("water", [0, 0, 0], [0.3, H, 0.3])
    b.add_wall_box([0, 0, 0], [0.3, 0.45, 0.3], open_sides=["y+"])
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, -G, 0.0]))
    state = model.state()
    solver.initialize(state)
    solver.set_stop_time(state, 0.5)
    while state.time_host() < 0.5 - 1e-9:
        for _ in range(50):
            solver.step(state, state)
    ls = state.layers["water"]
    x = ls.particle_position.numpy()
    assert A.relative_l2(ls.particle_pressure.numpy(), A.hydrostatic_pressure(x[:, 1], H)) < 0.03
    assert np.linalg.norm(ls.particle_velocity.numpy(), axis=1).max() < 0.02 * np.sqrt(G * H)
    assert x.min() > 0.0 and x[:, 0].max() < 0.3 and x[:, 2].max() < 0.3


def test_poiseuille_summation_density():
    """Summation density (the option for confined flows) on Poiseuille, n = 10: the same
    error bound as continuity at n = 10 (1.5 x 1.7 % steady)."""
    sim = Simulation(_scene("poiseuille", dx=1e-4, density="summation"), "cpu")
    sim.advance_to(0.3)
    f = sim.frame().layers["water"]
    l2, _ = A.poiseuille_errors(f["position"], f["velocity"], 0.3)
    assert l2 < 1.5 * 0.0172, l2


def test_variable_smoothing_length():
    """variable_h: h = h_factor (m/rho)^(1/d) per particle (paper section 2.3), and the
    hydrostatic tank still meets its 3 % budget."""
    sim = Simulation(_scene("hydrostatic", dx=0.05, variable_h=True), "cpu")
    sim.advance_to(1.0)
    f = sim.frame().layers["water"]
    lm = sim.model.layers["water"]
    h_ref = np.minimum(1.3 * np.sqrt(lm.particle_mass / f["density"]), 1.05 * lm.smoothing_length)
    np.testing.assert_allclose(f["smoothing_length"], h_ref, rtol=1e-5)
    assert f["smoothing_length"].std() > 0  # h does vary with depth
    assert A.relative_l2(f["pressure"], A.hydrostatic_pressure(f["position"][:, 1], 0.5)) < 0.03


def test_fixed_dt_argument():
    """step(..., dt=...) advances the clock by exactly that dt."""
    model, solver = _periodic_box("cpu")
    state = model.state()
    solver.initialize(state)
    solver.set_stop_time(state, 1e9)
    solver.step(state, state, dt=1e-4)
    assert abs(state.time_host() - 1e-4) < 1e-4 * 6e-8  # dt is held in float32


def _bursting_cluster(floor: float, rate: float = 100.0):
    """A 5 x 5 cluster of water particles (dx = 1 cm) bursting radially, v = rate (x - x_c) (1 m/s per
    cm), no gravity, no walls: each particle's neighbours fly away, so its continuity density falls
    as spray's does (the particles at the edge fastest)."""
    b = ModelBuilder(2, 0.01, (0.0, 0.0), (1.0, 1.0), gravity=(0.0, 0.0))
    b.add_water(MaterialWater(sound_speed=20.0, density_floor=floor))
    g = (np.arange(5) - 2) * 0.01
    x = np.array([[0.5 + u, 0.5 + w] for u in g for w in g])
    b.add_particles("water", x, velocity=rate * (x - 0.5))
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=0.01, gravity=[0.0, 0.0]))
    state = model.state()
    solver.initialize(state)
    solver.set_stop_time(state, 1.0e9)
    rho_min = np.inf
    for _ in range(300):
        solver.step(state, state)
        rho_min = min(rho_min, float(state.layers["water"].particle_density.numpy().min()))
    return rho_min, state.layers["water"].particle_pressure.numpy()


def test_density_floor_bounds_a_bursting_cluster():
    """Spray that loses its neighbours (THEORY section 2, density floor): a cluster bursting apart.
    Without the floor its continuity density falls far below rho0 (the dam break's spray reached
    0.04 rho0); with water.density_floor = 0.9 it stops at 0.9 rho0 (float32) and the pressure at
    the Tait value there, B (0.9^7 - 1) = -0.522 B."""
    free, _ = _bursting_cluster(0.0)
    assert free < 0.8 * 1000.0  # measured 748 kg/m^3
    floored, p = _bursting_cluster(0.9)
    assert floored == pytest.approx(900.0, rel=1e-6)
    b = 1000.0 * 20.0**2 / 7.0
    assert p.min() >= b * (0.9**7 - 1.0) * (1 + 1e-5)
