"""Soil layer validation (VALIDATION.md cases 5-6) at CI size.

Stress is tension-positive. Error budget of the geostatic column at H/dx = 20:
the same lattice moment (1 %) as water; no density-lattice mismatch (the soil
starts at its reference density); measured 1.0-1.5 %.
"""

import numpy as np
import pytest

import warpsph
from warpsph.simulation import Simulation

G = 9.81


def _geostatic(**soil):
    sc = warpsph.builtin_scene("geostatic")
    for k, v in soil.items():
        setattr(sc.soil, k, v)
    return sc


def _errors(sim, H=1.0):
    f = sim.frame().layers["soil"]
    y = f["position"][:, 1]
    s = f["stress"].reshape(-1, 3, 3)
    rho = sim.scene.soil.particle_density
    nu = sim.scene.soil.poisson_ratio
    sv = -rho * G * (H - y)  # sigma_v = -rho_d g (H - y)
    sh = nu / (1 - nu) * sv  # sigma_h = nu/(1 - nu) sigma_v
    rel = lambda a, b: float(np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)))
    ke = 0.5 * sim.model.layers["soil"].particle_mass * float(np.sum(f["velocity"] ** 2))
    return rel(s[:, 1, 1], sv), rel(s[:, 0, 0], sh), rel(s[:, 2, 2], sh), ke, f


def test_geostatic_column(device):
    """Case 5: from zero stress, gravity + local damping reach sigma_v = -rho g (H - y) and
    sigma_h = nu/(1 - nu) sigma_v within 3 % (budget above), and the column comes to rest:
    kinetic energy below 1e-6 of the potential-energy scale m g H N after damping."""
    sim = Simulation(_geostatic(), device)
    sim.advance_to(0.5)
    ev, eh, ez, ke, f = _errors(sim)
    assert ev < 0.03 and eh < 0.03 and ez < 0.03, (ev, eh, ez)
    lm = sim.model.layers["soil"]
    assert ke < 1e-6 * lm.particle_mass * G * 1.0 * lm.count, ke
    # the damping was switched off at damping_time and the state stayed put
    assert sim.solver.layers[0].damping_on.numpy()[0] == 0.0


def test_stress_diffusion_keeps_the_elastic_column_stable():
    """What stress diffusion fixes: without it the SPH gradient does not see the odd-even
    stress mode, which grows in an undamped elastic column without artificial viscosity
    (measured at t = 0.3 s from the same geostatic start: sigma_v error 1880 % without,
    0.35 % with)."""
    out = {}
    for zeta in (0.0, 0.1):
        sc = _geostatic(stress_diffusion=zeta, damping=0.0, artificial_viscosity=0.0)
        sc.block[0].pressure = "hydrostatic"  # start in the geostatic state
        sim = Simulation(sc, "cpu")
        try:
            sim.advance_to(0.3)
            out[zeta] = _errors(sim)[0]
        except warpsph.InstabilityError:
            out[zeta] = np.inf
    assert out[0.1] < 0.03, out
    assert out[0.0] > 10 * out[0.1], out


def test_geostatic_start_is_in_equilibrium():
    """A column started in the geostatic state (K0 = nu/(1 - nu)) stays there: errors
    below 3 % and speeds below 1e-3 m/s (an elastic wave of 1e-3 m/s carries a stress
    rho c_p v = 150 Pa, 1 % of the bottom stress) after 0.3 s without damping."""
    sc = _geostatic(damping=0.0)
    sc.block[0].pressure = "hydrostatic"
    sim = Simulation(sc, "cpu")
    sim.advance_to(0.3)
    ev, eh, ez, ke, f = _errors(sim)
    assert ev < 0.03 and eh < 0.03, (ev, eh)
    assert np.abs(f["velocity"]).max() < 1e-3


def test_column_collapse_failure_line():
    """Case 6 (Bui et al. 2008 aluminium bars) at dx = H/20: the early failure mechanism.

    Reference: a Rankine active wedge, failure line at 45 + phi/2 = 54.9 deg from
    horizontal. Measured here at t = 0.02-0.04 s: 48-52 deg at H/dx = 20 and 40 (the
    line meets the top at x = 0.085-0.093 m against the expected 0.13 m; the no-slip
    floor holds the toe back). Bound: within 10 deg of 54.9 (the measured 5-7 deg
    deficit plus one lattice row of the 20 over the height, atan(1/20) = 3 deg).
    The top-left corner stays put (the static region), and the wedge moves right.
    """
    from warpsph import analysis as A

    sc = warpsph.builtin_scene("column-collapse")
    sc.solver.dx = 0.005
    sim = Simulation(sc, "cpu")
    sim.advance_to(0.03)
    f = sim.frame().layers["soil"]
    x0 = f["position"] - f["displacement"]
    speed = np.linalg.norm(f["velocity"], axis=1)
    angle, x_top, _ = A.failure_line(x0, speed, sc.solver.dx)
    phi = sc.soil.friction_angle
    assert abs(angle - (45 + phi / 2)) < 10.0, angle
    assert 0.05 < x_top < 0.16, x_top
    corner = np.argmin(np.hypot(x0[:, 0] - 0.0025, x0[:, 1] - 0.0975))
    assert np.linalg.norm(f["displacement"][corner]) < 1e-3
    toe = np.argmin(np.hypot(x0[:, 0] - 0.1975, x0[:, 1] - 0.05))
    assert f["velocity"][toe, 0] > 0.05  # the wedge slides outwards


def test_failure_line_needs_moving_rows():
    """A column where nothing moves (or everything does) has no failure line: a ValueError that says
    so, not an IndexError from an empty fit."""
    from warpsph import analysis as A
    from warpsph.geometry import lattice

    x = lattice([0, 0], [0.2, 0.1], 0.01, 2)
    with pytest.raises(ValueError, match="partly moving"):
        A.failure_line(x, np.ones(len(x)), 0.01)


def test_column_collapse_deposit_against_the_aluminium_rod_fits():
    """Case 6's deposit at dx = H/20, at rest by t = 0.7 s (largest speed < 1 cm/s).

    Reference: the same group's true-2-D aluminium-rod collapses (Nguyen, Bui & Fukagawa 2015,
    arXiv:1512.05180): for a = h0/d0 < 0.65 the final height is the initial one, h/h0 = 1; for
    a > 0.65 the run-out from the back wall is d/d0 = 4.30 a^0.72, or 1 + 3.25 a^0.96 (to a = 1.5),
    2.61 and 2.67 at this column's a = 0.5 (extrapolated below the fits' range, so their mean,
    2.64, is the reference). Measured 2.45 here (0.490 m) and 2.56 at dx = 2.5 mm: the run-out
    grows by 4 % per halving of dx. Bound 10 %: that resolution change, plus the two fits'
    spread and their extrapolation (5 %). A frictionless floor slides to the far wall (4.0), and
    phi = 30 deg stops at 2.05: both fail it.
    """
    sc = warpsph.builtin_scene("column-collapse")
    sc.solver.dx = 0.005
    sim = Simulation(sc, "cpu")
    sim.advance_to(0.7)
    f = sim.frame().layers["soil"]
    x, dx = f["position"], sc.solver.dx
    assert np.linalg.norm(f["velocity"], axis=1).max() < 0.01  # at rest
    h0, d0 = 0.1, 0.2
    a = h0 / d0
    d_ref = 0.5 * (4.30 * a**0.72 + 1 + 3.25 * a**0.96)
    run_out = (x[:, 0].max() + dx / 2) / d0
    height = (x[:, 1].max() + dx / 2) / h0
    assert abs(run_out / d_ref - 1) < 0.10, (run_out, d_ref)
    assert abs(height - 1) < 0.01, height


def test_soil_presets_and_derived_properties():
    """n = e/(1+e), rho_d = G_s rho_w/(1+e), K, G from E and nu; presets validate."""
    from warpsph.materials import SOIL_PRESETS, soil_preset

    loose, dense = SOIL_PRESETS["loose-sand"], SOIL_PRESETS["dense-sand"]
    assert loose.porosity == pytest.approx(0.9 / 1.9) and dense.porosity == pytest.approx(0.375)
    assert loose.dry_density == pytest.approx(2650 / 1.9) and dense.dry_density == pytest.approx(2650 / 1.6)
    m = soil_preset("dense-sand", poisson_ratio=0.25)
    assert m.bulk_modulus == pytest.approx(50e6 / (3 * 0.5)) and m.shear_modulus == pytest.approx(50e6 / 2.5)
    # critical gradient of VALIDATION.md: i_c = (G_s - 1)/(1 + e)
    assert (loose.specific_gravity - 1) / (1 + loose.void_ratio) == pytest.approx(0.868, abs=1e-3)


@pytest.mark.parametrize("field,value,needle", [
    ("friction_angle", 0.0, "friction_angle = 0.0 [deg]: must be > 0.0 and < 90.0"),
    ("friction_angle", 95.0, "friction_angle = 95.0 [deg]: must be > 0.0 and < 90.0"),
    ("poisson_ratio", 0.5, "poisson_ratio = 0.5: must be > 0.0 and < 0.5"),
    ("void_ratio", 0.0, "void_ratio = 0.0: must be > 0.0"),
    ("youngs_modulus", -1.0, "youngs_modulus = -1.0 [Pa]: must be > 0.0"),
    ("dilatancy_angle", 35.0, "dilatancy_angle = 35.0: must be <= friction_angle = 30.0"),
    ("permeability", 0.0, "permeability = 0.0 [m/s]: must be > 0.0"),
])
def test_bad_soil_values_name_the_field(field, value, needle):
    from warpsph.config import scene_from_dict
    from warpsph.config import tomllib

    d = tomllib.loads(warpsph.scenes.builtin_text("geostatic"))
    d["soil"]["friction_angle"] = 30.0
    d["soil"][field] = value
    with pytest.raises(warpsph.ConfigError) as exc:
        scene_from_dict(d)
    assert needle in str(exc.value) and "soil." in str(exc.value)


def _tension_box(eps):
    """A doubly periodic elastic block in uniform tension sigma = T (1, 1, 0.6), T = 0.02 E."""
    from warpsph.builder import ModelBuilder
    from warpsph.config import MaterialSoil, SolverConfig
    from warpsph.geometry import lattice
    from warpsph.solver import Solver

    dx, L = 0.01, 0.2
    b = ModelBuilder(2, dx, [0, 0], [L, L], gravity=(0, 0), periodic=[True, True])
    b.add_soil(MaterialSoil(density=2000.0, youngs_modulus=1e6, law="elastic", artificial_stress=eps,
                            artificial_viscosity=0.1, stress_diffusion=0.0))
    pts = lattice([0, 0], [L, L], dx, 2)
    rng = np.random.default_rng(0)
    b.add_particles("soil", pts, rng.normal(0, 1e-3, (len(pts), 2)),
                    stress=np.repeat((2e4 * np.diag([1.0, 1.0, 0.6]))[None], len(pts), 0))
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, 0.0]))
    state = model.state()
    solver.initialize(state)
    solver.set_stop_time(state, 1e9)
    for _ in range(1800):
        solver.step(state, state)
    from scipy.spatial import cKDTree

    x = state.layers["soil"].particle_position.numpy()[:, :2]
    d, _ = cKDTree(x, boxsize=L).query(x, k=2)
    return d[:, 1].min() / dx


def test_artificial_stress_prevents_tensile_clumping():
    """What artificial stress fixes: the tensile instability (Swegle et al. 1995).

    Uniform tension is an equilibrium of the continuum; SPH particles in tension
    pair up. Measured after 1800 steps (t = 0.22 s): without artificial stress the
    closest pair is 0.78 dx apart, with epsilon = 0.3, n = 4 (Gray, Monaghan &
    Swift 2001) 0.99 dx (the lattice holds). Bounds: > 0.95 dx with, < 0.85 dx without.
    """
    with_art = _tension_box(0.3)
    without = _tension_box(0.0)
    assert with_art > 0.95, with_art
    assert without < 0.85, without


def test_damping_ends_by_speed():
    """damping_until_speed: the damping switches off once the settling column's largest
    speed (which first rises to ~1e-2 m/s) has fallen below 1e-3 m/s, before t_end,
    and the column stays geostatic after (same 3 % budget)."""
    sc = _geostatic(damping_time=0.0, damping_until_speed=1e-3)
    sim = Simulation(sc, "cpu")
    lay = sim.solver.layers[0]
    ended_at = None
    for t in np.arange(0.05, 0.501, 0.05):
        sim.advance_to(t)
        if ended_at is None and getattr(lay, "damping_ended", False):
            ended_at = t
    assert ended_at is not None and ended_at < 0.5
    assert lay.damping_on.numpy()[0] == 0.0
    ev, eh, _, _, f = _errors(sim)
    assert ev < 0.03 and eh < 0.03, (ev, eh)


def _run_built(builder, dx, t_end):
    """Finalize a ModelBuilder on the CPU and step it to t_end; the state."""
    from warpsph.config import SolverConfig
    from warpsph.solver import Solver

    model = builder.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx))
    state = model.state()
    solver.initialize(state)
    solver.set_stop_time(state, t_end)
    while state.time_host() < t_end - 1e-9:
        for _ in range(50):
            solver.step(state, state)
    return state


def test_soil_retained_by_thin_plate():
    """A sheet pile one dx thick retains a 0.4 m cohesionless soil bank (phi = 30 deg).

    Reference: the plate is rigid, so the bank stays at rest in its geostatic
    state (K0 start 1 - sin phi = 0.5, inside the yield surface): no particle
    crosses the plate, the largest displacement stays below dx/10 (measured
    2e-5 m), and the lateral stress next to the plate stays K0 sigma_v within
    10 %: measured 0.458 against 0.5, the elastic adjustment of the start (a
    strain of 2e-5 m / 0.2 m = 1e-4 changes stresses by E 1e-4 = 1 kPa, a third
    of sigma_v at mid-depth)."""
    from warpsph.builder import ModelBuilder
    from warpsph.config import MaterialSoil

    dx = 0.025
    b = ModelBuilder(2, dx, [0, 0], [0.625, 0.6])
    mat = MaterialSoil(void_ratio=0.7, youngs_modulus=1e7, friction_angle=30.0, damping=0.05)
    b.add_soil(mat)
    b.add_block("soil", [0, 0], [0.3, 0.4], k0=0.5)
    b.add_wall_box([0, 0], [0.625, 0.6], open_sides=["y+"])
    b.add_wall_plate([0.3125, 0.0], [0.3125, 0.6], thickness=dx)
    ls = _run_built(b, dx, 0.3).layers["soil"]
    x = ls.particle_position.numpy()
    u = x - ls.particle_initial_position.numpy()
    assert x[:, 0].max() < 0.3, "soil crossed the plate"
    assert np.linalg.norm(u, axis=1).max() < dx / 10
    s = ls.particle_stress.numpy()
    near = (x[:, 0] > 0.25) & (x[:, 1] > 0.05) & (x[:, 1] < 0.3)
    sv = -mat.particle_density * G * (0.4 - x[near, 1])
    ratio = s[near, 0, 0].sum() / sv.sum()
    assert abs(ratio - 0.5) < 0.05, ratio


def _diffusion_of(field: str):
    """D_sigma_xx of the stress-diffusion operator in a doubly periodic block (no gravity)
    for sigma_xx = 1 kPa f(x, y): first with zero stress gradients (the first-order
    Molteni-Colagrossi form), then with the gradients of the first pass (the form used)."""
    from warpsph.builder import ModelBuilder
    from warpsph.config import MaterialSoil, SolverConfig
    from warpsph.geometry import lattice
    from warpsph.solver import Solver

    dx, L = 0.01, 0.2
    b = ModelBuilder(2, dx, [0, 0], [L, L], gravity=(0, 0), periodic=[True, True])
    mat = MaterialSoil(density=2000.0, youngs_modulus=1e6, law="elastic", stress_diffusion=0.1)
    b.add_soil(mat)
    pts = lattice([0, 0], [L, L], dx, 2)
    k = 2 * np.pi / L
    if field == "long":  # wavelength 20 dx
        f = np.sin(k * pts[:, 0]) * np.cos(k * pts[:, 1])
    else:  # the odd-even mode
        ij = np.round(pts[:, :2] / dx - 0.5).astype(int)
        f = (-1.0) ** (ij[:, 0] + ij[:, 1])
    stress = np.zeros((len(pts), 3, 3))
    stress[:, 0, 0] = 1e3 * f
    b.add_particles("soil", pts, np.zeros((len(pts), 2)), stress=stress)
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, 0.0]))
    state = model.state()
    lay, ls = solver.layers[0], state.layers["soil"]
    lay.build_grid(state)
    lay.momentum(state)  # gradients were zero: first-order form
    first = ls.particle_stress_diffusion.numpy()[:, 0, 0].copy()
    lay.momentum(state)  # with the gradients
    used = ls.particle_stress_diffusion.numpy()[:, 0, 0].copy()
    lap = 0.1 * 1.3 * dx * mat.wave_speed * (-2 * k * k) * 1e3 * f[ls.particle_id.numpy()]  # zeta h c0 lap(sigma)
    return first, used, lap


def test_stress_diffusion_leaves_smooth_stress_alone():
    """The stress diffusion must damp the odd-even mode without relaxing a smooth
    (equilibrium) stress field, or a soil under seepage creeps: the first-order form
    is zeta h c0 lap(sigma) (checked here to 3 % against the closed form on a wave of
    20 dx) and relaxed the stress near the sheet pile within ~0.2 s. With the gradient
    correction (Antuono et al. 2010) the same wave is diffused 13x less (measured
    0.077 of the first-order form; bound 0.1), and the odd-even mode, whose SPH
    gradient is zero, exactly as much as before (ratio 1 to 1e-4)."""
    first, used, lap = _diffusion_of("long")
    assert np.abs(first - lap).max() < 0.03 * np.abs(lap).max()
    assert np.abs(used).max() < 0.1 * np.abs(first).max()
    first, used, _ = _diffusion_of("checker")
    assert np.abs(used - first).max() < 1e-4 * np.abs(first).max()


def test_soil_under_a_plate_tip_stays_put():
    """A plate (one dx thick) ending inside a geostatic soil bank: nothing loads the soil,
    so the particles round the tip stay where they are. A thin plate's ghosts reach past
    its far face; a particle below the tip saw those and the real particles there both
    (double support from above). Measured after 0.3 s (dx = 10 mm, no damping): the
    particle under the tip moved 2.9 mm down with that defect, 0.19 mm without it
    (elsewhere < 0.1 mm). Bounds: under the tip < dx/20, within 2.5 dx of it < dx/10."""
    from warpsph.builder import ModelBuilder
    from warpsph.config import MaterialSoil

    dx = 0.01
    b = ModelBuilder(2, dx, [0, 0], [0.3, 0.3])
    b.add_soil(MaterialSoil(void_ratio=0.6, youngs_modulus=5e6, friction_angle=40.0, dilatancy_angle=10.0,
                            damping=0.0))
    b.add_block("soil", [0, 0], [0.3, 0.2], k0=0.5)
    b.add_wall_box([0, 0], [0.3, 0.3], open_sides=["y+"], slip="free-slip")
    b.add_wall_plate([0.155, 0.1], [0.155, 0.3], thickness=dx, slip="free-slip")  # faces on lattice lines
    ls = _run_built(b, dx, 0.3).layers["soil"]
    x0 = ls.particle_initial_position.numpy()
    u = np.linalg.norm(ls.particle_position.numpy() - x0, axis=1)
    under = np.argmin(np.linalg.norm(x0[:, :2] - [0.155, 0.095], axis=1))
    near = np.linalg.norm(x0[:, :2] - [0.155, 0.1], axis=1) < 2.5 * dx
    assert u[under] < dx / 20, u[under]
    assert u[near].max() < dx / 10, u[near].max()
