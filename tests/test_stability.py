"""Stability on hard cases at CI size (issue 7): each case runs small on the CPU and must keep
every value finite, every particle inside the domain and on its side of the walls and plates,
the mass ledger exact to float64 round-off and, where a closed form bounds it, the energy.

The larger versions (longer times, finer dx, still water for 1e5 steps) are in
benchmarks/stability.py; figures of both in benchmarks/RESULTS.md ("Stability suite (issue
7)"). CPU times below were measured on the 2-core CI machine with two other simulations
running beside the tests (one Warp CPU thread each).

Bounds used by several cases:

- Mass: no scene here gains or loses particles (the sheet pile's reservoirs move water within
  its layer and count it as both out and in), so stored - start - in + out must vanish up to
  the float64 rounding of a sum of N float32 particle masses, whose order changes with every
  reorder: |stored - start - in + out| <= N 2^-53 stored.
- Walls: the drift guard keeps every particle on the fluid side of every wall face, so a
  position past a face (no tolerance) is a crossing.
"""

import math

import numpy as np
import pytest

import warpsph
from warpsph import analysis as A
from warpsph.simulation import Simulation

G = 9.81


def _run(sim, t_end, frames):
    """Advance to t_end and yield each of ``frames`` equally spaced frames (the guard checks
    every batch of steps on the way: a non-finite value or a particle outside the domain
    raises InstabilityError)."""
    for k in range(1, frames + 1):
        sim.advance_to(t_end * k / frames)
        yield sim.frame()


def _assert_finite(frame):
    for name, fields in frame.layers.items():
        for key, value in fields.items():
            assert np.isfinite(value).all(), (name, key, frame.time)


def _assert_in_box(x, lo, hi, what):
    """Every position in the closed box [lo, hi] (2-D)."""
    for k in range(2):
        assert x[:, k].min() >= lo[k] and x[:, k].max() <= hi[k], (what, k, x[:, k].min(), x[:, k].max())


def _assert_ledger_exact(sim):
    for name, led in sim.mass_ledger().items():
        n = sim.model.layers[name].count
        assert abs(led["stored"] - led["start"] - led["in"] + led["out"]) <= n * 2.0**-53 * led["stored"], (name, led)


def test_dam_break_to_T10_coarse():
    """(a) Dam break with wall impact to T = t sqrt(2g/L) = 10 (t = 0.863 s) at dx = L/12.5
    (325 particles, ~6,400 steps; measured 6 s). The water stays in the tank (0 <= x <= 4L,
    y >= 0 at every frame; its run-up reaches the top of the 4L walls at T = 5 without
    spilling) and the ledger is exact.

    Energy: in the closed tank only dissipative terms act (artificial viscosity, viscosity,
    density diffusion), so E = KE + PE + IE does not grow, where IE = sum m e(rho) >= 0 is the
    Tait internal energy. Hence the mechanical energy obeys KE + PE <= E_0 = KE_0 + PE_0 +
    IE_0 (IE_0: the initial hydrostatic compression, 0.2 % of the available energy E_a =
    PE_0 - M g L/4, the drop to water 0.5 L deep over the tank). Allowance on top: the
    Verlet energy error of the acoustic oscillations, (omega dt)^2/8 <= 12 % of their energy
    (omega dt <= 1 at cfl 0.25), which is of order IE_0: 1e-3 E_a is 4x that. Measured: KE +
    PE never exceeds KE_0 + PE_0 by more than 0.13 % of E_a (at T = 0.25, IE_0 released); it
    has lost 12 % by T = 3 and 55 % by T = 10. IE itself is not bounded usefully here:
    splashing particles lose density by continuity (rho down to 0.47 rho0 at T = 8.75). At the
    scene's own dx = L/25 that goes further and the guard stops the run at T = 5.85: a clump of
    three spray particles at rho = 0.04-0.1 rho0, Tait pressure -B, pulls itself to 30 m/s > c0
    (benchmarks/stability.py, RESULTS.md): this coarse case is the one that holds to T = 10."""
    L = 0.146
    sc = warpsph.builtin_scene("dam-break")
    sc.solver.dx = L / 12.5
    t_end = 10.0 / math.sqrt(2.0 * G / L)
    sim = Simulation(sc, "cpu")
    lm = sim.model.layers["water"]
    m, mass = lm.particle_mass, lm.particle_mass * lm.count

    def mech(f):
        v = f["velocity"]
        return 0.5 * m * float(np.sum(v * v)) + m * G * float(np.sum(f["position"][:, 1]))

    f0 = sim.frame().layers["water"]
    e0 = mech(f0)
    ie0 = m * float(np.sum(A.tait_internal_energy(f0["density"], sc.water)))
    avail = e0 + ie0 - mass * G * L / 4.0
    gain = []
    for fr in _run(sim, t_end, 40):
        _assert_finite(fr)
        f = fr.layers["water"]
        _assert_in_box(f["position"], (0.0, 0.0), (4 * L, math.inf), "water in the tank")
        gain.append(mech(f) - e0)
    assert max(gain) <= ie0 + 1e-3 * avail, (max(gain) / avail, ie0 / avail)
    assert gain[-1] < -0.2 * avail  # and the impact and sloshing did dissipate
    _assert_ledger_exact(sim)


def _next_dt(sim):
    """The dt the next step would take without a stop time (from the last step's statistics)."""
    sim.solver.set_stop_time(sim.state, math.inf)
    return sim.state.dt_host()


def test_stiff_drag_darcy_column_at_the_acoustic_time_step():
    """(b) Stiff drag k = 1e-5 m/s through a rigid skeleton (darcy-column, n = 0.375, i = 1)
    with the adaptive time step (the scene's fixed 1e-4 s removed). The drag's relaxation
    time k/(n g) = 2.7e-6 s is 1/60 of the step, which the implicit drag integrates: dt stays
    the water's acoustic limit cfl h/(c0 + |v|max) = 1.625e-4 s (to float32 rounding, 1e-6),
    the one of the same scene without drag, and the force limit (|a| ~ 0.03 m/s^2) stays far
    above it. The implicit update v <- (v + dt g)/(1 + dt n g/k) approaches the Darcy velocity
    v_D = k i/n from rest without overshoot, so |v| <= 1.01 v_D (1 %: the SPH porosity's lattice
    error, measured +0.28 %). 315 steps to t = 0.05 s; measured 0.6 s."""
    sc = warpsph.builtin_scene("darcy-column")
    sc.soil.permeability = 1e-5
    sc.solver.dt = 0.0
    sim = Simulation(sc, "cpu")
    cfg = sc.solver
    h = cfg.h_factor * cfg.dx
    v_d = sc.soil.permeability * 1.0 / sc.soil.porosity
    for fr in _run(sim, 0.05, 5):
        _assert_finite(fr)
        f = fr.layers["water"]
        x = f["position"]
        assert (x[:, :2] >= 0.0).all() and (x[:, 0] < 0.1).all() and (x[:, 1] < 0.06).all()  # wrapped
        assert np.linalg.norm(f["velocity"], axis=1).max() <= 1.01 * v_d
        vmax, amax = sim.solver.stats.numpy()[:2]
        acoustic = cfg.cfl * h / (sc.water.sound_speed + vmax)
        assert _next_dt(sim) == pytest.approx(acoustic, rel=1e-6)
        assert cfg.force_number * math.sqrt(h / amax) > 10.0 * acoustic
    # dt was never cut between the frames either: 0.05 s / (cfl h/c0) steps, plus at most two per
    # frame where the last step before a frame time is split in two
    assert sim.state.step <= math.ceil(0.05 / (cfg.cfl * h / sc.water.sound_speed)) + 2 * 5
    _assert_ledger_exact(sim)


def test_stiff_drag_submerged_soil_at_the_acoustic_time_step():
    """(b) Stiff drag k = 1e-5 m/s between water and a deformable sand layer (submerged-soil:
    0.1 m of sand, e = 0.6, under 0.1 m of water; 1,200 particles, ~880 steps to 0.05 s;
    measured 4 s). dt stays the acoustic limit of the stiffer layer, min over layers of
    cfl h/(c + |v|max) (water c0 = 20 m/s, soil P-wave 28.5 m/s), as without drag: the force
    limit is more than 10x larger. The layer carries its buoyant weight: its displacement stays
    below 2 gamma' H^2/(2M) = 7.5e-5 m, the settlement of the layer under its whole buoyant
    weight applied at once (static gamma' H^2/(2M), twice that with dynamic overshoot; M the
    constrained modulus) - it starts geostatic, so it moves much less (measured 3e-6 m). Both
    layers stay in the box."""
    sc = warpsph.builtin_scene("submerged-soil")
    sc.soil.permeability = 1e-5
    sim = Simulation(sc, "cpu")
    cfg, mat = sc.solver, sc.soil
    h = cfg.h_factor * cfg.dx
    gamma_b = (mat.specific_gravity - 1.0) / (1.0 + mat.void_ratio) * 1000.0 * G
    m_mod = mat.youngs_modulus * (1 - mat.poisson_ratio) / ((1 + mat.poisson_ratio) * (1 - 2 * mat.poisson_ratio))
    bound = gamma_b * 0.1**2 / m_mod
    for fr in _run(sim, 0.05, 5):
        _assert_finite(fr)
        for name, f in fr.layers.items():
            _assert_in_box(f["position"], (0.0, 0.0), (0.1, 0.25), name)
        assert np.linalg.norm(fr.layers["soil"]["displacement"], axis=1).max() < bound
        s = sim.solver.stats.numpy()
        vmax = {lay.name: s[lay.stats_offset] for lay in sim.solver.layers}
        amax = max(s[lay.stats_offset + 1] for lay in sim.solver.layers)
        acoustic = min(cfg.cfl * h / (sc.water.sound_speed + vmax["water"]),
                       cfg.cfl * h / (mat.wave_speed + vmax["soil"]))
        force = cfg.force_number * math.sqrt(h / amax)
        assert _next_dt(sim) == pytest.approx(acoustic, rel=1e-6)
        assert force > 10.0 * acoustic
    _assert_ledger_exact(sim)


def test_stiff_drag_air_in_soil_at_the_acoustic_time_step():
    """(b) Stiff drag for the air layer: air-escape (a 3 cm air pocket in rigid sand under water) at
    dx = 1 cm with k = 1e-5 m/s, so the air's conductivity k_a = k nu_w/nu_a = 6.7e-7 m/s and its
    drag relaxation time k_a/(n g) = 1.4e-7 s, ~300 times below the step. dt stays the acoustic
    limit of the fastest layer, min cfl h/(c + |v|max) (air c = 100 m/s; the rigid sand sets none),
    with the force limit above it, as without drag. The pocket stays put: the tank's two-fluid Darcy
    speed at this k is U = 1.9e-5 m/s (1e-3 of the k = 1e-2 figure, 1.878 cm/s: the speed is linear
    in k), 4e-7 m in 0.02 s; bound 0.05 dx on the centroid's rise for the start's acoustic jitter
    (measured 4e-5 dx; the air's largest speed 1.4e-4 m/s; the force limit ~1000 x the step).
    Every value finite, every layer in the tank, the ledger exact (620 steps, ~3 s)."""
    sc = warpsph.builtin_scene("air-escape")
    sc.solver.dx = 0.01
    sc.soil.permeability = 1e-5
    sim = Simulation(sc, "cpu")
    cfg = sc.solver
    h = cfg.h_factor * cfg.dx
    y0 = sim.frame().layers["air"]["position"][:, 1].mean()
    lo, hi = sc.domain.lo, sc.domain.hi
    for fr in _run(sim, 0.02, 4):
        _assert_finite(fr)
        for name, f in fr.layers.items():
            _assert_in_box(f["position"], lo, hi, name)
        assert abs(fr.layers["air"]["position"][:, 1].mean() - y0) < 0.05 * cfg.dx
        s = sim.solver.stats.numpy()
        acoustic = min(cfg.cfl * h / (mat.sound_speed + s[lay.stats_offset])
                       for lay, mat in ((lay, getattr(sc, lay.name)) for lay in sim.solver.layers)
                       if lay.name != "soil")
        amax = max(s[lay.stats_offset + 1] for lay in sim.solver.layers)
        assert _next_dt(sim) == pytest.approx(acoustic, rel=1e-6)
        assert cfg.force_number * math.sqrt(h / amax) > acoustic
    _assert_ledger_exact(sim)


DX_BLOCK = 0.01


def _cohesive_block(cohesion=10e3, stress_diffusion=0.0):
    """The built-in cohesive-block (its header derives the closed forms): a free-standing block
    0.2 m wide, 0.1 m high, with a 0.1 m layer on top overhanging 0.06 m; rho = 2000 kg/m^3,
    E = 1 MPa, nu = 0.3, phi = 30 deg, damped, stress-free at t = 0, artificial stress 0.3,
    stress diffusion off; 460 particles at dx = 1 cm."""
    sc = warpsph.builtin_scene("cohesive-block")
    assert sc.solver.dx == DX_BLOCK
    sc.soil.cohesion, sc.soil.stress_diffusion = cohesion, stress_diffusion
    return sc


def _block_energy(f, mat, m):
    """KE + PE + elastic strain energy sum V (p^2/(2K) + s:s/(4G)) [J per m of depth]."""
    return (A.kinetic_energy(f["velocity"], m) + m * G * float(np.sum(f["position"][:, 1]))
            + A.elastic_strain_energy(f["stress"], m / f["density"], mat))


def _block_bound(mat):
    """Displacement bound of the standing block: 2 rho g L^2/E with L = 0.26 m its largest
    size - the displacement scale of an elastic body loaded by its own weight, doubled for the
    dynamic overshoot of a load applied at once (2.65 mm, 0.27 dx)."""
    return 2.0 * mat.density * G * 0.26**2 / mat.youngs_modulus


def _run_block(sc, t_end):
    """Per frame: largest |u| [m], smallest spacing / dx, largest plastic strain, E - E_0 [J/m],
    kinetic energy [J/m], PE - PE_0 [J/m] and the elastic strain energy U [J/m]."""
    sim = Simulation(sc, "cpu")
    m = sim.model.layers["soil"].particle_mass
    f0 = sim.frame().layers["soil"]
    e0, pe0 = _block_energy(f0, sc.soil, m), m * G * float(np.sum(f0["position"][:, 1]))
    out = []
    for fr in _run(sim, t_end, 6):
        _assert_finite(fr)
        f = fr.layers["soil"]
        _assert_in_box(f["position"], (0.0, 0.0), (0.5, math.inf), "soil")
        out.append((np.linalg.norm(f["displacement"], axis=1).max(), A.min_spacing(f["position"]) / DX_BLOCK,
                    f["plastic_strain"].max(), _block_energy(f, sc.soil, m) - e0,
                    A.kinetic_energy(f["velocity"], m), m * G * float(np.sum(f["position"][:, 1])) - pe0,
                    A.elastic_strain_energy(f["stress"], m / f["density"], sc.soil)))
    return sim, np.array(out)


def test_cohesive_block_with_overhang_stands():
    """(c) Cohesive soil under tension: the block of _cohesive_block with c = 10 kPa stands.
    Closed forms: a vertical cut of height H stands for H < H_c = 4c/gamma tan(45 + phi/2) =
    3.5 m (Culmann/Rankine); no point of the free face yields while gamma H < q_u = 2c tan(45
    + phi/2) = 35 kPa, against 3.9 kPa at the toe; the overhang's root carries a bending
    tension 3 gamma a^2/t = 2.1 kPa (a = 0.06 m, t = 0.1 m) against the Mohr-Coulomb tensile
    strength 2c cos(phi)/(1 + sin(phi)) = 11.5 kPa. So the block stays elastic (no plastic
    strain at all) and within the elastic displacement bound (_block_bound, 2.65 mm), and no
    tensile-instability clumping draws particles together: the smallest spacing stays above
    0.9 dx (elastic strains here are below 1 %; clumping pairs particles at < 0.5 dx).
    Energy: E = KE + PE + strain energy starts at PE (at rest, stress-free) and every other
    term (damping, artificial viscosity) dissipates: E - E_0 <= 1e-3 M g u_b, a thousandth of
    the weight's work over the displacement bound u_b (for the Verlet energy error). At rest
    (damped, KE < 1e-3 |dPE|) Clapeyron's theorem for a linear elastic body under its weight
    holds: U = |dPE|/2 (the other half dissipated); within dx/L = 0.05 (L = 0.2 m, the block's
    width: the first-order truncation of the SPH stress at its free faces; measured 0.527 at
    0.3 s, 0.504 at 0.1 s).
    The scene runs with artificial stress (epsilon = 0.3) and stress diffusion off (zeta = 0;
    see the xfail below). 2,400 steps to 0.3 s; measured 4 s: displacement 1.15 mm, spacing
    >= 0.955 dx, E - E_0 = -0.15 J/m, half the 0.31 J/m drop of PE (the suddenly applied
    load's classic split). Longer and finer (benchmarks/stability.py): to 2 s at dx = 1 cm
    spacing >= 0.905 dx, 1.16 mm; at dx = 5 mm to 1 s 0.86 dx (a pair at the back wall's foot)
    with artificial stress, 0.65 dx (the overhang's particles pair up) without."""
    sc = _cohesive_block()
    sim, out = _run_block(sc, 0.3)
    disp, spacing, plastic, gain, ke, dpe, u = out.T
    assert disp.max() < _block_bound(sc.soil), disp
    assert ke[-1] < 1e-3 * abs(dpe[-1]) and abs(u[-1] / abs(dpe[-1]) - 0.5) < DX_BLOCK / 0.2, (ke, dpe, u)
    assert spacing.min() > 0.9, spacing
    assert plastic.max() == 0.0, plastic
    lm = sim.model.layers["soil"]
    assert gain.max() <= 1e-3 * lm.particle_mass * lm.count * G * _block_bound(sc.soil), gain
    _assert_ledger_exact(sim)


def test_cohesionless_block_fails_the_bound():
    """Control for the test above: the same block with c = 0 cannot stand (a vertical face of
    cohesionless soil slides down to its angle of repose), and the displacement bound catches
    it within 0.1 s (measured 10.9 mm against the 2.65 mm bound, with plastic strain 0.15), and
    it is not at elastic rest (Clapeyron's U = |dPE|/2 does not hold)."""
    sc = _cohesive_block(cohesion=0.0)
    _, out = _run_block(sc, 0.1)
    assert out[-1, 0] > 2.0 * _block_bound(sc.soil) and out[-1, 2] > 0.01, out
    ke, dpe, u = out[-1, 4:]
    assert ke > 1e-3 * abs(dpe) or abs(u / abs(dpe) - 0.5) > DX_BLOCK / 0.2, (ke, dpe, u)


@pytest.mark.xfail(strict=True, reason="stress diffusion (zeta = 0.1, the default) makes a free-standing block "
                   "creep and clump: spacing 0.80 dx, displacement 2.7 mm at 0.3 s (benchmarks/RESULTS.md)")
def test_cohesive_block_stands_with_stress_diffusion():
    """Known defect, kept as a strict xfail so that it flags when fixed: the same standing
    block with the default stress diffusion zeta = 0.1. The operator removes the geostatic
    (K0) stress difference, which a free face and an overhang are not in, and leaves out only
    particles whose support is truncated; one row in, its one-sided sum drives the lateral
    stress, the block creeps (PE falls while damped) and the top rows clump: measured spacing
    0.95, 0.91, 0.88, 0.85, 0.82, 0.80 dx at 0.05 ... 0.3 s, displacement 1.4 -> 2.7 mm; by
    2 s 0.52 dx, plastic strain 0.49, and at 1.75 s particles are thrown out of the domain
    (benchmarks/stability.py). Without artificial stress it is faster (0.47 dx at 0.3 s)."""
    sc = _cohesive_block(stress_diffusion=0.1)
    _, out = _run_block(sc, 0.3)
    assert out[:, 0].max() < _block_bound(sc.soil) and out[:, 1].min() > 0.9, out


@pytest.mark.parametrize("name,t_end", [("sheet-pile-dense", 0.03), ("sheet-pile-air", 0.012)])
def test_sheet_pile_held(name, t_end):
    """(d) sheet-pile-dense (8,110 particles, dx = 5 mm as piping.check_lattice requires, H =
    0.22 m below its critical head) held for 0.03 s (~1,180 steps; measured 22 s), and the three
    layers of sheet-pile-air (the loose sand with an air pocket in the prism, 8,160 particles)
    for 0.012 s (~1,100 steps at the air's acoustic dt): every value finite, every layer inside the
    tank (0 <= x <= 0.4 m, y >= 0), no particle inside the
    pile or past it above its tip (a particle changes side only under the tip, or as water the
    reservoirs move from the downstream surface to the upstream one: none in this window, the
    downstream level has not risen), and the ledger exact (in = out = the moved mass)."""
    sc = warpsph.builtin_scene(name)
    sim = Simulation(sc, "cpu")
    plate = sc.wall[1]
    xp, half, tip = plate.p0[0], 0.5 * plate.thickness, plate.p0[1]
    start = sim.frame().layers
    side0 = {n: np.sign(start[n]["position"][:, 0] - xp) for n in start}
    for fr in _run(sim, t_end, 3):
        _assert_finite(fr)
        assert sorted(fr.layers) == sorted(start)
        for layer, f in fr.layers.items():
            x = f["position"]
            _assert_in_box(x, (0.0, 0.0), (0.4, math.inf), layer)
            above = x[:, 1] > tip
            assert not (above & (np.abs(x[:, 0] - xp) < half)).any(), layer  # none inside the pile
            crossed = above & (np.sign(x[:, 0] - xp) != side0[layer])
            if layer == "water":  # moved by the reservoirs: onto the upstream surface
                top = x[x[:, 0] < xp - half, 1].max()
                crossed &= ~((side0[layer] > 0) & (x[:, 1] > top - 3 * sc.solver.dx))
            assert not crossed.any(), (layer, np.flatnonzero(crossed)[:5])
    _assert_ledger_exact(sim)  # (in = out always: the reservoirs move water within the layer)


def test_energy_and_spacing_measures():
    """The measures above against their definitions: the Tait internal energy is 0 at rho0,
    >= 0, and its derivative is p/rho^2 (central difference, rel. 1e-6); the strain energy of
    a uniaxial stress s is s^2/(2E) per volume; min_spacing equals the brute-force minimum."""
    from warpsph.config import MaterialSoil, MaterialWater

    w = MaterialWater(sound_speed=20.0)
    rho = np.linspace(700.0, 1100.0, 41)
    e = A.tait_internal_energy(rho, w)
    assert A.tait_internal_energy([w.density], w)[0] == 0.0 and (e >= 0.0).all()
    b, dr = w.density * w.sound_speed**2 / w.gamma, 1e-3
    de = (A.tait_internal_energy(rho + dr, w) - A.tait_internal_energy(rho - dr, w)) / (2 * dr)
    p = b * ((rho / w.density) ** w.gamma - 1.0)
    np.testing.assert_allclose(de, p / rho**2, rtol=1e-6, atol=1e-9)
    soil = MaterialSoil(youngs_modulus=2e6, poisson_ratio=0.3)
    stress = np.zeros((2, 3, 3))
    stress[:, 0, 0] = -5e3
    assert A.elastic_strain_energy(stress, [1e-4, 1e-4], soil) == pytest.approx(2e-4 * 5e3**2 / (2 * 2e6), rel=1e-12)
    x = np.random.default_rng(1).random((300, 3))
    d = np.sqrt(((x[:, None, :2] - x[None, :, :2]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    assert A.min_spacing(x) == pytest.approx(d.min(), rel=1e-12)


def _isolated(x, dx):
    """Indices of the particles of x whose nearest other particle of the same set is more than
    1.5 dx away (a particle cut off inside the other fluid)."""
    from scipy.spatial import cKDTree

    d, _ = cKDTree(x[:, :2]).query(x[:, :2], k=2)
    return np.flatnonzero(d[:, 1] > 1.5 * dx)


def test_air_pocket_1000_to_1_interface_stays_sharp():
    """(e) A 1000:1 water-air interface: the built-in air-pocket (a 0.1 m square of air, 1.2 kg/m^3,
    0.2 m under the lid of a closed tank of water, 1,200 particles, dx = 1 cm) released and run to
    0.1 s (~10,000 steps at the air's acoustic dt, 1e-5 s). Every value finite, both layers inside
    the tank, the ledger exact, and to 0.06 s no particle of either fluid cut off inside the other
    (its nearest neighbour of its own layer more than 1.5 dx away: a water particle that crossed
    into the pocket, or air left behind in the water; measured 1.0 / 1.15 dx at most). Later the
    check cannot tell intrusion from physics: the pocket's flat top is Rayleigh-Taylor unstable (no
    surface tension here), and at 0.08 s the water at its top corner, rolled in, is 1.58 dx from the
    nearest water particle with five air particles round it.

    Energy: as for the dam break, only dissipative terms act in the closed tank, so the mechanical
    energy KE + PE of both layers may not rise above its start by more than the internal energy
    the start holds (the hydrostatic compression of both fluids, IE_0 = sum m e(rho) with each
    fluid's own adiabat) plus 1e-3 of the potential energy the pocket can release on its way to
    the lid, E_r = (rho_w - rho_a) g V (0.4 - 0.05 - 0.15) = 19.6 J/m (the Verlet allowance of the
    dam-break case); measured 0.033 J/m against 0.59. Unlike the dam break (splash) the total
    KE + PE + IE is bounded here too: it may rise only by the Verlet error of the acoustic waves
    the release sets off, (omega dt)^2/8 <= 12 % of their energy; the 981 Pa jump between the air
    and the water at the pocket's bottom carries ~0.1 J/m (dp^2/(2 rho c^2) over the tank's water
    and the pocket's air), so ~0.6e-3 E_r. Measured 1.03e-3 E_r; bound 2e-3 E_r.
    And the pocket rises: its centroid is higher at 0.1 s than at rest."""
    sc = warpsph.builtin_scene("air-pocket")
    sc.solver.t_end = 0.1
    sim = Simulation(sc, "cpu")
    dx = sc.solver.dx
    masses = {n: sim.model.layers[n].particle_mass for n in ("water", "air")}

    def mech(fr):
        e = 0.0
        for n, f in fr.layers.items():
            v = f["velocity"]
            e += 0.5 * masses[n] * float(np.sum(v * v)) + masses[n] * G * float(np.sum(f["position"][:, 1]))
        return e

    def internal(fr):
        return sum(masses[n] * float(np.sum(A.tait_internal_energy(fr.layers[n]["density"], mat)))
                   for n, mat in (("water", sc.water), ("air", sc.air)))

    f0 = sim.frame()
    e0 = mech(f0)
    ie0 = internal(f0)
    release = (sc.water.density - sc.air.density) * G * 0.1 * 0.1 * (0.4 - 0.05 - 0.15)
    y0 = f0.layers["air"]["position"][:, 1].mean()
    gain, total_gain = [], []
    for fr in _run(sim, 0.1, 5):
        _assert_finite(fr)
        for n, f in fr.layers.items():
            _assert_in_box(f["position"], (0.0, 0.0), (0.3, 0.4), n)
            if fr.time <= 0.06 + 1e-9:
                assert _isolated(f["position"], dx).size == 0, (n, fr.time, _isolated(f["position"], dx)[:5])
        gain.append(mech(fr) - e0)
        total_gain.append(mech(fr) + internal(fr) - e0 - ie0)
    print(f"air pocket: max gain {max(gain):.3e} J/m (with IE {max(total_gain):.3e}), IE_0 {ie0:.3e}, "
          f"release {release:.3e}; rise {fr.layers['air']['position'][:, 1].mean() - y0:.4f} m")
    assert max(gain) <= ie0 + 1e-3 * release, (max(gain), ie0, release)
    assert max(total_gain) <= 2e-3 * release, (max(total_gain), release)
    assert fr.layers["air"]["position"][:, 1].mean() > y0 + 0.5 * dx
    _assert_ledger_exact(sim)
