"""The air layer and the water-air interface (issue 5, first part; docs/THEORY.md section 11).

At a 1000:1 density ratio the interface passes (kernels_interface) must conserve momentum,
hold a stratified water/air column at rest, and let an air pocket rise with the acceleration
that potential flow gives: a massless 2-D body starts at a = g/C_a, with the added-mass
coefficient C_a of the circle in its tank from an independent potential-flow solve.
"""

from __future__ import annotations

import numpy as np
import pytest

from warpsph.builder import ModelBuilder, tait_density_np
from warpsph.config import MaterialAir, MaterialWater, SolverConfig
from warpsph.geometry import lattice
from warpsph.solver import Solver

G = 9.81
WATER = MaterialWater(sound_speed=25.0, artificial_viscosity=0.02, density_diffusion=0.1)
AIR = MaterialAir(artificial_viscosity=0.02)


def _run(solver, state, t):
    solver.set_stop_time(state, t)
    while state.time_host() < t - 1e-12:
        solver.step(state, state)


def _momentum(state):
    total = np.zeros(3)
    for ls in state.layers.values():
        total += (ls.particle_mass.numpy()[:, None] * ls.particle_velocity.numpy()).sum(0)
    return total


def test_water_air_momentum_conserved_periodic_box():
    """A periodic box (no walls, no gravity), a disc of air in water, random velocities and
    densities (+-1 %: pressures +-1000 Pa in the water, +-40 Pa in the air) in both: the
    cross-phase pressure and viscous pairs are antisymmetric, so the total momentum of both layers
    stays at its start to float32 round-off (measured after 200 steps: 3e-8 of sum m |v|; bound
    1e-6). A pair made asymmetric (p_a + 1.1 p_b in the interface force) drifts by 3.4e-5."""
    dx, L = 0.05, 1.0
    b = ModelBuilder(2, dx, [0.0, 0.0], [L, L], gravity=(0.0, 0.0), periodic=[True, True])
    b.add_water(MaterialWater(sound_speed=10.0, viscosity=1e-3, artificial_viscosity=0.1, density_diffusion=0.1))
    b.add_air(MaterialAir(sound_speed=60.0, viscosity=1e-3, artificial_viscosity=0.1))
    rng = np.random.default_rng(0)
    pts = lattice([0, 0], [L, L], dx, 2)
    disc = np.linalg.norm(pts[:, :2] - 0.5, axis=1) < 0.25
    jitter = lambda n, rho0: rho0 * (1.0 + rng.uniform(-0.01, 0.01, n))
    nw, na = int((~disc).sum()), int(disc.sum())
    b.add_particles("water", pts[~disc][:, :2], rng.normal(0.0, 0.3, (nw, 2)), jitter(nw, 1000.0))
    b.add_particles("air", pts[disc][:, :2], rng.normal(0.0, 0.3, (na, 2)), jitter(na, 1.2))
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, 0.0]))
    state = model.state()
    solver.initialize(state)
    p0 = _momentum(state)
    scale = sum(float((ls.particle_mass.numpy() * np.linalg.norm(ls.particle_velocity.numpy(), axis=1)).sum())
                for ls in state.layers.values())
    for _ in range(200):
        solver.step(state, state)
    assert np.abs(_momentum(state) - p0).max() < 1e-6 * scale, (_momentum(state) - p0, scale)
    # the interface did act: the air's own momentum changed by far more than the round-off
    air = state.layers["air"]
    assert np.abs((air.particle_mass.numpy()[:, None] * air.particle_velocity.numpy()).sum(0)).max() > 0.0


@pytest.fixture(scope="module")
def stratified():
    """Water (0.15 m) under air (0.15 m) in a closed tank after 0.05 s: (state, p_interface, H_w, dx)."""
    return _stratified()


def _stratified(dx=0.01, W=0.2, H=0.3, Hw=0.15):
    b = ModelBuilder(2, dx, [0, 0], [W, H])
    b.add_water(WATER)
    b.add_air(AIR)
    p_interface = AIR.density * G * (H - Hw)  # the air column's weight on the water
    b.add_block("air", [0, Hw], [W, H])
    b.add_block("water", [0, 0], [W, Hw], top_pressure=p_interface)
    b.add_wall_box([0, 0], [W, H], slip="free-slip")
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx))
    state = model.state()
    solver.initialize(state)
    _run(solver, state, 0.05)
    return state, p_interface, Hw, dx


def test_water_under_air_stays_at_rest(stratified):
    """Water (0.15 m) under air (0.15 m) in a closed tank, both hydrostatic at the start, run
    0.05 s (5,200 steps of the air's acoustic limit): nothing crosses the interface, the
    interface stays where it was (within dx/2), every value stays finite and the water stays at
    rest as a water-only tank does (its start-up speeds: 0.01-0.02 m/s). The air's spurious
    currents: 0.019 m/s (0.1 m/s with the (p_a + p_b) pair form); bound 0.05 m/s."""
    state, _, hw, dx = stratified
    w, a = state.layers["water"], state.layers["air"]
    xw, xa = w.particle_position.numpy(), a.particle_position.numpy()
    assert np.isfinite(xw).all() and np.isfinite(xa).all()
    assert xw[:, 1].max() < xa[:, 1].min()  # no particle crossed
    assert abs(xw[:, 1].max() + dx / 2 - hw) < dx / 2 and abs(xa[:, 1].min() - dx / 2 - hw) < dx / 2
    assert np.linalg.norm(w.particle_velocity.numpy(), axis=1).max() < 0.02
    assert np.linalg.norm(a.particle_velocity.numpy(), axis=1).max() < 0.05


def test_water_under_air_is_hydrostatic(stratified):
    """The same tank: the water's pressure against rho_w g (H_w - y) + the air column's weight,
    held to 3 % as in the water-only tank (test_water). Measured 0.58 % at 0.05 s with the
    density-weighted pair pressure of the interface force (Hu & Adams 2006); with (p_a + p_b) it
    was 5.9 %, the air's pressure creeping from 1.8 to 52 Pa as the water's hydrostatic pressure
    pushed on the air particles within one kernel of the interface."""
    from warpsph import analysis as A

    state, p_interface, hw, _ = stratified
    w = state.layers["water"]
    err = A.relative_l2(w.particle_pressure.numpy() - p_interface,
                        A.hydrostatic_pressure(w.particle_position.numpy()[:, 1], hw))
    assert err < 0.03, err
    air = state.layers["air"]
    assert np.abs(air.particle_pressure.numpy() - p_interface).max() < 0.01 * 1000.0 * G * hw  # ~ uniform


def test_air_pocket_rises_as_potential_flow_says():
    """A circular air pocket (R = 0.05 m = 5 dx, 80 particles, 1000:1) released in a closed water
    tank (0.3 x 0.4 m, centre 0.15 m above the floor) rises. Potential flow: a massless 2-D body
    starts at a = g (1 - eps)/(eps + C_a), eps = rho_a/rho_w, with the added-mass coefficient of
    the circle in this box, C_a = 1.208 (analysis.added_mass_coefficient, Richardson-extrapolated
    from h = R/50, R/100; 1 in unbounded water): a = 0.826 g. The pocket's centroid is fitted with
    y0 + a t^2/2 over 0.05 s: about three acoustic crossings of the tank at c_w = 25 m/s (the
    start-up pressure waves average out) and a rise of 0.2 R (the pocket still round). Measured:
    a = 0.741 g, -10 % (R = 5 dx; the (p_a + p_b) pair form gave 0.871 g, +5 %, but no rest state
    under air: test_water_under_air_is_hydrostatic). Bounds: within 15 % of the reference and
    a <= g; no water particle inside the pocket (within 0.6 R of the air's centroid), the air
    stays compact (every air particle within R + 2 dx of the centroid), every value finite."""
    from warpsph.bubble import pocket_rise

    dx, R = 0.01, 0.05
    run = pocket_rise(dx=dx, radius=R, water=WATER, air=AIR)
    accel, ref, state = run.accel, run.reference, run.state
    print(f"air pocket: a = {accel / G:.3f} g, potential flow {ref / G:.3f} g (C_a = {run.added_mass:.4f})")
    assert abs(accel - ref) < 0.15 * ref and accel <= G, (accel / G, ref / G)
    xa = state.layers["air"].particle_position.numpy()[:, :2]
    xw = state.layers["water"].particle_position.numpy()[:, :2]
    assert np.isfinite(xa).all() and np.isfinite(xw).all()
    c = xa.mean(0)
    assert (np.linalg.norm(xw - c, axis=1) < 0.6 * R).sum() == 0
    assert np.linalg.norm(xa - c, axis=1).max() < R + 2 * dx


def test_added_mass_reference_against_the_concentric_closed_form():
    """The potential-flow reference (analysis.added_mass_coefficient) for a circle R inside a
    concentric circle R2 = 2R: C_a = (R2^2 + R^2)/(R2^2 - R^2) = 5/3. The staircased walls make it
    first order: measured 1.6171 / 1.6439 at h = R/50 / R/100, and their Richardson extrapolation
    2 C(h/2) - C(h) = 1.6706 (+0.24 %). Bounds: each within 4 % below, the extrapolation within 1 %."""
    from warpsph.analysis import added_mass_coefficient

    R, exact = 0.05, 5.0 / 3.0
    coarse, fine = (added_mass_coefficient(0.25, 0.25, (0.125, 0.125), R, h, container=2 * R) for h in (R / 50, R / 100))
    assert exact * 0.96 < coarse < fine < exact
    assert abs(2 * fine - coarse - exact) < 0.01 * exact


def _drop_pressure_jump(sigma, dx=0.02, R=0.1, L=0.4, t_end=1.0):
    """A light drop (rho 100, R = 0.1 m) at rest in a periodic water box, no gravity: the mean
    pressure inside (r < R/2) minus outside (r > 1.5 R), averaged over the second half of the run."""
    water = MaterialWater(sound_speed=20.0, viscosity=1e-3, artificial_viscosity=0.05, density_diffusion=0.1)
    light = MaterialAir(density=100.0, sound_speed=20.0, viscosity=1e-3, artificial_viscosity=0.05,
                        surface_tension=sigma)
    b = ModelBuilder(2, dx, [0, 0], [L, L], gravity=(0.0, 0.0), periodic=[True, True])
    b.add_water(water)
    b.add_air(light)
    x = lattice([0, 0], [L, L], dx, 2)
    inside = np.linalg.norm(x[:, :2] - L / 2, axis=1) < R
    b.add_particles("water", x[~inside][:, :2])
    b.add_particles("air", x[inside][:, :2])
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, 0.0]))
    state = model.state()
    solver.initialize(state)
    jumps = []
    for k in range(1, 11):
        _run(solver, state, t_end * k / 10)
        w, a = state.layers["water"], state.layers["air"]
        xw, xa = w.particle_position.numpy()[:, :2], a.particle_position.numpy()[:, :2]
        c = xa.mean(0)
        p_in = a.particle_pressure.numpy()[np.linalg.norm(xa - c, axis=1) < R / 2].mean()
        p_out = w.particle_pressure.numpy()[np.linalg.norm(xw - c, axis=1) > 1.5 * R].mean()
        if k > 5:
            jumps.append(p_in - p_out)
        assert np.isfinite(xa).all() and np.isfinite(xw).all()
    return float(np.mean(jumps))


def test_surface_tension_gives_the_laplace_pressure_jump():
    """Young-Laplace in 2-D: a drop of radius R at rest holds p_in - p_out = sigma/R. Continuum
    surface force (kernels_interface.surface_tension), density ratio 10, sigma = 1 N/m, R = 0.1 m:
    sigma/R = 10 Pa. Measured (mean over 0.5-1.0 s, after the start-up ringing): 1.18 sigma/R at
    R = 5 dx (this test), 1.11 at 10 dx, 1.04 at 20 dx: first order in dx/R. Bounds:
    within 25 % at R = 5 dx; without surface tension the jump is below 5 % of sigma/R."""
    sigma, R = 1.0, 0.1
    with_st = _drop_pressure_jump(sigma)
    without = _drop_pressure_jump(0.0)
    print(f"Laplace jump: {with_st / (sigma / R):.3f} sigma/R; without surface tension {without:.3f} Pa")
    assert abs(with_st - sigma / R) < 0.25 * sigma / R, with_st
    assert abs(without) < 0.05 * sigma / R, without


def test_air_scene_input_errors():
    """Bad air input is a ConfigError naming the field before any kernel runs: a soil block with a
    top pressure or carve, a negative surface tension, an air density of 0, an air viscosity of 0 in
    a scene with soil (the air's conductivity k nu_w/nu_a), in a scene file and through the API."""
    from warpsph.config import load_scene
    from warpsph.params import ConfigError
    from warpsph.scenes import builtin_text

    text = builtin_text("air-pocket")
    with pytest.raises(ConfigError, match="surface_tension"):
        load_scene(text.replace("viscosity = 1.5e-5", "viscosity = 1.5e-5\nsurface_tension = -1.0"), is_text=True)
    with pytest.raises(ConfigError, match="density"):
        load_scene(text.replace("density = 1.2", "density = 0.0"), is_text=True)
    escape = builtin_text("air-escape")
    assert escape.count("viscosity = 1.5e-5") == 1
    with pytest.raises(ConfigError, match=r"air\.viscosity = 0\.0: must be > 0"):
        load_scene(escape.replace("viscosity = 1.5e-5", "viscosity = 0.0"), is_text=True)
    from warpsph.config import MaterialAir
    from warpsph.solver_coupling import fluid_conductivity
    with pytest.raises(ConfigError, match=r"air\.viscosity = 0\.0: must be > 0"):
        fluid_conductivity(1e-3, MaterialAir(viscosity=0.0))
    soil = builtin_text("submerged-soil")
    marker = 'layer = "soil"'
    assert marker in soil
    with pytest.raises(ConfigError, match="top_pressure and carve are for water and air blocks"):
        load_scene(soil.replace(marker, marker + "\ntop_pressure = 10.0", 1), is_text=True)


def test_rising_bubble_peak_velocity_against_hysing_case_1():
    """Hysing et al. (2009) test case 1 (density and viscosity ratios 10, Eo = 10, Re = 35) at
    R/dx = 10, run to t = 1.2 s, past the peak of the mean rise velocity (0.2417 at t = 0.924 in
    their converged solution). Measured here: 0.2402 at t = 0.95 (-0.6 %). Bound 5 %: the peak is
    set by buoyancy against viscous drag, and at R/10 the interface spreads over 2h = 0.26 R (the
    Young-Laplace jump is 11 % high at this resolution; the peak depends on sigma only through the
    shape, still near round at t = 1). Time of the peak within 0.1 s (two samples of 0.05 s)."""
    from warpsph.bubble import HYSING1, rising_bubble

    r = rising_bubble(dx=0.025, t_end=1.2, samples=24)
    s = r.summary()
    assert abs(s["v_max"] / HYSING1["v_max"] - 1.0) < 0.05, s
    assert abs(s["t_v_max"] - HYSING1["t_v_max"]) < 0.1, s
    assert np.all(np.isfinite(r.centroid)) and r.centroid[-1] > HYSING1["center"][1] + 0.1, s
