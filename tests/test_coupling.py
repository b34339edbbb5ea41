"""Soil-water coupling (METHOD.md section 4, docs/THEORY.md section 10; VALIDATION.md cases 7-8).

Water particles overlap the soil layer and see its porosity; the pore pressure
pushes on the skeleton, the drag (implicit, kernels_coupling) ties the two.
"""

import numpy as np
import pytest

import warpsph
from warpsph import analysis as A
from warpsph.builder import ModelBuilder
from warpsph.config import MaterialSoil, MaterialWater, SolverConfig
from warpsph.simulation import Simulation
from warpsph.solver import Solver

G = 9.81


def _momentum(model, state):
    w, s = state.layers["water"], state.layers["soil"]
    pw = (w.particle_mass.numpy()[:, None] * w.particle_velocity.numpy()).sum(0)
    ps = model.layers["soil"].particle_mass * s.particle_velocity.numpy().sum(0)
    scale = (w.particle_mass.numpy()[:, None] * np.abs(w.particle_velocity.numpy())).sum(0)
    return pw, ps, scale


@pytest.mark.parametrize("grad_p", ["symmetric", "difference", "consistent"])
def test_momentum_of_both_layers_is_conserved(device, grad_p):
    """A periodic box without gravity or walls: water streams through a free elastic
    soil band (so both the drag and the pore-pressure force at the band's faces act).
    The drag is a pair force, equal and opposite, and the buoyancy on the soil is the
    exact reaction of the water's p grad n term (a sum over water-water-soil triples,
    THEORY section 10), so the total momentum of both layers stays constant to float32
    round-off (measured 3e-7 of the initial momentum after 200 steps, in which a quarter
    of it passes to the soil). With the difference form of the pore-pressure gradient
    the soil takes back the change of the water's pressure force (spread by its solid
    fraction), so the same holds; without that reaction the total drifted by 1.4e-4 kg m/s
    in the 200 steps, 230 x the bound. 'consistent' gives up that reaction on purpose: the
    pair sum's -2 sum_a p_a V_a E_a (E_a = sum_b V_b grad_a W_ab), which is also what
    sum_a V_a G^c_a leaves over, acts on neither layer, so the total drifts by that sum:
    measured 3.5e-4 kg m/s (1.1e-3 of the momentum) in the 200 steps, from the pressure that
    the drag builds at the band's faces. The bound 3e-3 is that measurement with a margin of 3
    (not derived: the sum depends on the disorder the flow builds), and the drift must be above
    50x the float32 round-off of the other two forms (else the option would not be what it says)."""
    L, H, dx = 0.1, 0.08, 0.005
    b = ModelBuilder(2, dx, (0, 0), (L, H), gravity=(0.0, 0.0), periodic=[True, True])
    b.add_water(MaterialWater(sound_speed=10.0, density_diffusion=0.1, artificial_viscosity=0.05,
                              pore_pressure_gradient=grad_p, diffusion_correction="hydrostatic"
                              if grad_p == "symmetric" else "renormalized",
                              pore_shifting=0.0))  # the figures below were measured without (it moves no momentum)
    b.add_soil(MaterialSoil(youngs_modulus=1e5, void_ratio=0.6, permeability=1e-3, law="elastic"))
    b.add_block("water", (0, 0), (L, H), pressure="zero", velocity=(0.05, 0.02))
    b.add_block("soil", (0, 0.02), (L, 0.05), pressure="zero")
    model = b.finalize(device)
    solver = Solver(model, SolverConfig(dx=dx, t_end=1.0))
    state = model.state()
    solver.initialize(state)
    pw0, ps0, scale = _momentum(model, state)
    for _ in range(200):
        solver.step(state, state)
    pw, ps, _ = _momentum(model, state)
    assert ps[0] > 0.2 * pw0[0]  # the drag did work: momentum moved to the soil
    if grad_p == "consistent":
        drift = np.abs(pw + ps - pw0 - ps0).max() / scale.max()
        assert 1e-5 < drift < 3e-3, drift
        return
    np.testing.assert_allclose(pw + ps, pw0 + ps0, atol=2e-6 * scale.max())


@pytest.mark.parametrize("k", [1e-2, 1e-3, 1e-4, 1e-5])
def test_darcy_flux_at_one_time_step(device, k):
    """Case 8 (periodic form): the flux through a rigid skeleton is q = k i (i = 1 from
    the body force). The time step is 1e-4 s for every k, 4 to 4000 times the explicit
    drag limit k/(n g); the implicit drag reaches the steady state exactly, so the
    error is the lattice's porosity sum (0.05 %) plus what is left of the start-up
    transient exp(-n g t/k) at t = 0.05 s (< 1e-8): 1 % is a loose bound (measured
    0.2 % at k = 1e-2, 0.02 % below)."""
    sc = warpsph.builtin_scene("darcy-column")
    sc.soil.permeability = k
    sim = Simulation(sc, device)
    sim.advance_to(sc.solver.t_end)
    assert sim.state.step <= 1.01 * sc.solver.t_end / sc.solver.dt  # one time step for all k (+ the last split)
    f = sim.frame().layers["water"]
    q = float(np.mean(f["darcy_flux"][:, 0]))
    assert abs(q - k) < 0.01 * k, (q, k)
    assert np.abs(f["velocity"][:, 1]).max() < 1e-3 * k / 0.375  # no flow across
    np.testing.assert_allclose(f["porosity"], sc.soil.porosity, rtol=2e-3)


@pytest.mark.parametrize("k", [1e-4, 1e-3])
def test_darcy_column_between_reservoirs(device, k):
    """Case 8 (head-driven form, scene darcy-reservoirs): water rises through a rigid
    column between two head-held reservoirs (H ramped to 0.025 m over 0.2 s, L = 0.05 m),
    with the scene's defaults (in soil: the renormalized diffusion correction and the
    difference form of the pore-pressure gradient, THEORY section 10). At k = 1e-4 m/s the
    pore pressure settles in ~0.5 L^2/c_v = 0.09 s. Averaged over t = 0.5-0.8 s, against
    the case's 5 %: the Darcy flux in the column against k dh/L (dh the head drop from the
    free water below the column to that above it; measured -1.1 % at k = 1e-4, -3.8 % at
    1e-3), the head gradient inside the column against dh/L (a linear head from reservoir
    to reservoir; -1.5 / -2.4 %), and the flux against k times that gradient (local Darcy
    law; +0.4 / -1.5 %); the head's RMS departure from its own line < 2 % of dh (< 1 %).
    At k = 1e-3 the free water above the column carries the discharge too (-2.7 %; its
    frames scatter by +-6 % with the reservoirs' sloshing, hence 10 %): with the hydrostatic
    diffusion correction it carried +16 % (1e-3) and 2.5 x (1e-4), mass that crossed the
    column by diffusion (benchmarks/NOTES.md, sessions 6-7)."""
    sc = warpsph.builtin_scene("darcy-reservoirs")
    sc.soil.permeability = k
    sc.solver.t_end = 0.8
    sim = Simulation(sc, device)
    ms = []
    for t in (0.5, 0.6, 0.7, 0.8):
        sim.advance_to(t)
        ms.append(A.darcy_column_errors(sim.frame(), sc))
    m = {key: float(np.mean([x[key] for x in ms])) for key in ms[0]}
    assert 0.4 < m["i_total"] < 0.6, m  # the ramp reached the head it holds (i = H/L = 0.5)
    assert abs(m["q"] / m["q_ref"] - 1.0) < 0.05, m
    assert abs(m["i_col"] / m["i_total"] - 1.0) < 0.05, m
    assert abs(m["q"] / (k * m["i_col"]) - 1.0) < 0.05, m
    assert m["head_nonlinearity"] < 0.02, m
    if k >= 1e-3:  # below, the free water's speed (5e-5 m/s) is lost in its sloshing
        assert abs(m["q_above"] / m["q_ref"] - 1.0) < 0.10, m


@pytest.mark.parametrize("scene, correction, grad_p", [
    ("dam-break", "hydrostatic", "symmetric"), ("submerged-soil", "renormalized", "consistent")])
def test_seepage_forms_are_chosen_by_whether_the_scene_has_soil(scene, correction, grad_p):
    """water.diffusion_correction and water.pore_pressure_gradient default to 'auto': the
    seepage forms where water shares the domain with soil, the plain WCSPH forms without
    (no density-gradient pass, nothing allocated for it); an explicit choice is kept."""
    sc = warpsph.builtin_scene(scene)
    assert (sc.water.diffusion_correction, sc.water.pore_pressure_gradient) == ("auto", "auto")
    sim = Simulation(sc, "cpu", graph=False)
    mat = sim.model.layers["water"].material
    assert (mat.diffusion_correction, mat.pore_pressure_gradient) == (correction, grad_p)
    assert sim.state.layers["water"].density_grad.shape[0] == (0 if correction == "hydrostatic" else
                                                               sim.model.layers["water"].count)
    sc.water.diffusion_correction = "hydrostatic"
    assert Simulation(sc, "cpu", graph=False).model.layers["water"].material.diffusion_correction == "hydrostatic"


@pytest.mark.parametrize("form", ["difference", "consistent"])
def test_difference_form_without_soil_is_refused_by_the_builder_too(form):
    """The API path (ModelBuilder, no scene file) gives the scene check's error."""
    from warpsph.params import ConfigError
    b = ModelBuilder(2, 0.01, (0, 0), (0.1, 0.1), gravity=(0.0, -G))
    b.add_water(MaterialWater(sound_speed=10.0, pore_pressure_gradient=form))
    b.add_block("water", (0, 0), (0.1, 0.05))
    with pytest.raises(ConfigError, match=f"pore_pressure_gradient = '{form}'.*no soil"):
        b.finalize("cpu")


def test_renormalized_density_gradient_is_exact_for_a_linear_field():
    """water_density_gradient (the renormalized diffusion correction, Antuono et al. 2010)
    returns the gradient of a linear intrinsic density exactly, at the free surface, the
    soil's surface and next to the walls alike (the moment matrix makes up for the
    truncated support): float32 round-off of rho ~ 1000 over dx gives ~1e-4 of it. The raw
    kernel sum (no moment matrix) is off by 44 % (median; 72 % at most) at the free surface."""
    sc = warpsph.builtin_scene("submerged-soil")
    sc.water.diffusion_correction = "renormalized"
    sim = Simulation(sc, "cpu", graph=False)
    sim._one_step()
    lay = [s for s in sim.solver.layers if s.name == "water"][0]
    b = sim.state.layers["water"]
    x = b.particle_position.numpy()
    n = b.particle_porosity.numpy()
    grad = np.array([300.0, -500.0, 0.0])  # kg/m^4
    b.particle_density.assign((n * (1000.0 + x @ grad)).astype(np.float32))
    lay.density_rate(sim.state)
    g = b.density_grad.numpy()
    err = np.linalg.norm(g - grad, axis=1) / np.linalg.norm(grad)
    top = x[:, 1] > x[:, 1].max() - 0.5 * sc.solver.dx
    assert top.sum() > 10
    assert err.max() < 2e-3, (err.max(), x[np.argmax(err)])


@pytest.mark.parametrize("law", ["rigid", "drucker-prager"])
def test_implicit_drag_is_backward_euler_across_the_soil_surface(law):
    """The implicit drag (kernels_coupling.drag_chi) is backward Euler for the drag
    coefficient beta S_a that each water particle feels, S_a = sum_s V_s W_as (1 inside
    soil, 0 -> 1 across its surface): with soil and water at rest and an acceleration A,
    one step gives v = dt A (1 + beta_s dt)/(1 + (beta_w S + beta_s) dt), beta_w = n g/k
    (beta_s = n^2 rho_w g/(k rho_g (1 - n)) for a deforming skeleton, 0 for a rigid one), the
    backward Euler of the water-soil pair, at every particle, in the soil, across its surface
    and above it. S_a is checked against a brute-force sum. At k = 1e-5
    (beta dt ~ 28) a chi without S_a was too weak by 1 + beta dt (1 - S_a) at the surface
    (off by up to 13x here); in a Darcy column that left ~1 dx of resistance out at each face
    (k = 1e-4: +9 % flux in the periodic slab, benchmarks/NOTES.md session 7). float32: 1e-5."""
    from warpsph.smoothing import cubic_w_np
    sc = warpsph.builtin_scene("submerged-soil")
    sc.soil.law, sc.soil.permeability = law, 1e-5
    sim = Simulation(sc, "cpu", graph=False)
    sim._one_step()
    w, s = sim.state.layers["water"], sim.state.layers["soil"]
    x, xs = w.particle_position.numpy(), s.particle_position.numpy()
    h = 0.5 * float(w.particle_h.numpy()[0] + s.particle_h.numpy()[0])
    vs = sim.model.layers["soil"].particle_mass / s.particle_density.numpy()
    r = np.linalg.norm(x[:, None, :2] - xs[None, :, :2], axis=2)
    weight = (vs[None, :] * cubic_w_np(r, h, 2)).sum(1)
    inner = x[:, 0] > 3 * h  # the side walls' soil ghosts also count in S_a: keep clear of them
    inner &= x[:, 0] < sc.domain.hi[0] - 3 * h
    inner &= x[:, 1] > 3 * h
    assert (weight[inner] > 0.05).any() and (weight[inner] < 0.95).any()  # the surface is in
    np.testing.assert_allclose(w.drag_weight.numpy()[inner], weight[inner], rtol=0, atol=2e-5)
    a = np.array([0.3, -1.0, 0.0], np.float32)
    dt = float(sim.state.dt.numpy()[0])
    w.particle_velocity.zero_()
    s.particle_velocity.zero_()
    s.particle_acceleration.zero_()
    w.pore_grad.zero_()  # no buoyancy: the soil's acceleration without drag stays 0
    w.particle_acceleration.assign(np.tile(a, (len(x), 1)))
    sim.solver.coupling.forces(sim.state, sim.state.dt)
    got = w.particle_acceleration.numpy()
    n = w.particle_porosity.numpy()
    beta_w = n * G / sc.soil.permeability
    beta_s = 0.0
    if law != "rigid":
        rho_g = sc.soil.particle_density / (1.0 - sc.soil.porosity)
        beta_s = n**2 * 1000.0 * G / (sc.soil.permeability * rho_g * np.maximum(1.0 - n, 0.05))
    want = a[None, :] * ((1.0 + beta_s * dt) / (1.0 + (beta_w * w.drag_weight.numpy() + beta_s) * dt))[:, None]
    np.testing.assert_allclose(got[inner], want[inner], rtol=1e-5, atol=1e-7)


def _soil_force_of_background_pressure(form, p_bg, seed=3):
    """submerged-soil with its water particles jittered by up to 0.05 dx (so that
    sum_b V_b grad W_ab != 0), the pore pressure set to rho_w g (0.2 - y) + p_bg, and one
    evaluation of the forces: the soil's and the water's accelerations."""
    sc = warpsph.builtin_scene("submerged-soil")
    sc.water.pore_pressure_gradient = form
    sim = Simulation(sc, "cpu", graph=False)
    sim._one_step()
    st, dx = sim.state, sc.solver.dx
    w, s = st.layers["water"], st.layers["soil"]
    rng = np.random.default_rng(seed)
    x = w.particle_position.numpy()
    x[:, :2] += rng.uniform(-0.05 * dx, 0.05 * dx, size=(len(x), 2))
    w.particle_position.assign(x)
    for lay in sim.solver.layers:
        lay.build_grid(st)
    for cpl in sim.solver.couplings:
        cpl.porosity(st)
    w.particle_pressure.assign((1000.0 * G * (0.2 - x[:, 1]) + p_bg).astype(np.float32))
    w.particle_velocity.zero_()
    s.particle_velocity.zero_()
    sim.solver._forces(st, st.dt)
    return s.particle_acceleration.numpy(), s.particle_position.numpy(), w.particle_acceleration.numpy(), x, sc


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.1, 0.0), (0.3, 0.2), (0.5, 0.5)])
def test_porosity_inside_soil_does_not_ripple_with_the_waters_offset(offset):
    """Pore water shifted as a whole by a fraction of dx against the submerged-soil lattice
    sees the soil's porosity n0 = e/(1 + e) inside it whatever the offset. The raw kernel sum
    over the lattice ripples with the offset (here S = 0.99975-1.00107 at h = 1.3 dx: the raw
    sum's n, forced by c = 1, missed by 3.4e-5 to 6.7e-4), which seeping water turned into a pressure drift (RESULTS session 21);
    water_porosity normalises it by the support. Bound 2e-6: float32 sums of ~20 terms."""
    sc = warpsph.builtin_scene("submerged-soil")
    sim = Simulation(sc, "cpu", graph=False)
    st, dx = sim.state, sc.solver.dx
    w = st.layers["water"]
    x = w.particle_position.numpy()
    x[:, 0] += offset[0] * dx
    x[:, 1] += offset[1] * dx
    w.particle_position.assign(x)
    for lay in sim.solver.layers:
        lay.build_grid(st)
    for cpl in sim.solver.couplings:
        cpl.porosity(st)
    n = w.particle_porosity.numpy()
    soil = [b for b in sc.block if b.layer == "soil"][0]
    h = sc.solver.h_factor * dx
    inner = ((x[:, 0] > soil.lo[0] + 3 * h) & (x[:, 0] < soil.hi[0] - 3 * h) & (x[:, 1] > soil.lo[1] + 3 * h)
             & (x[:, 1] < soil.hi[1] - 3 * h))
    assert inner.sum() > 50
    e = sc.soil.void_ratio
    assert np.abs(n[inner] - e / (1.0 + e)).max() < 2e-6, np.abs(n[inner] - e / (1.0 + e)).max()


@pytest.mark.parametrize("form", ["difference", "consistent"])
def test_a_uniform_background_pressure_moves_no_soil(form):
    """A pressure that is the same everywhere exerts no force in the continuum (grad(p +
    p_bg) = grad p). On a disordered arrangement the pair sum sum_b V_b (p_a + p_b) grad W_ab
    holds 2 p_a E_a, E_a = sum_b V_b grad_a W_ab != 0, a force proportional to the absolute
    pressure. 'difference' takes it off the water and hands it to the soil (momentum exact);
    'consistent' gives the soil the water's own consistent gradient, so 5 kPa of background
    changes neither layer's acceleration inside the soil beyond float32 round-off: p 5e3 Pa x
    6e-8 = 3e-4 Pa per term, over dx = 5 mm and ~30 terms (random signs) ~0.3 Pa/m against
    rho_w g = 9.8e3 Pa/m, 3e-5 g on the water and ~1e-5 g on the soil (grad p / rho_g); bound
    1e-4 g, measured 7e-7 g for the soil, 3e-6 g for the water. 'difference' moves the interior soil's acceleration by up to 2.5 g
    (median 0.95 g), and through the drag the water's by 0.22 g. At 0.2 dx of jitter the
    moment matrix's support weight (det M < 0.9) blends the pair sum back in for both, so the
    test keeps to 0.05 dx. THEORY section 10: this reaction lifted the upward-seepage column
    at 0.73 i_c."""
    p_bg = 5000.0
    a0, xs, aw0, xw, sc = _soil_force_of_background_pressure(form, 0.0)
    a1, _, aw1, _, _ = _soil_force_of_background_pressure(form, p_bg)
    h = sc.solver.h_factor * sc.solver.dx
    inner = (xs[:, 0] > 3 * h) & (xs[:, 0] < 0.1 - 3 * h) & (xs[:, 1] > 3 * h) & (xs[:, 1] < 0.1 - 3 * h)
    assert inner.sum() > 50
    shift = np.linalg.norm(a1 - a0, axis=1)[inner] / G
    inner_w = (xw[:, 0] > 3 * h) & (xw[:, 0] < 0.1 - 3 * h) & (xw[:, 1] > 3 * h) & (xw[:, 1] < 0.1 - 3 * h)
    shift_w = np.linalg.norm(aw1 - aw0, axis=1)[inner_w] / G
    if form == "consistent":
        assert shift.max() < 1e-4 and shift_w.max() < 1e-4, (shift.max(), shift_w.max())
    else:  # the reaction of the dropped 2 p_a E_a: what the consistent option removes
        assert np.median(shift) > 0.3, np.median(shift)


def test_submerged_soil_at_rest(device):
    """Case 7: still water over saturated sand. Pore pressure hydrostatic through the soil,
    p = rho_w g (0.2 - y), and effective vertical stress sigma'_v = -gamma' (0.1 - y),
    gamma' = (G_s - 1)/(1 + e) gamma_w. Budget at H_w/dx = 40: the hydrostatic lattice
    error of the water layer alone (1 %, tests/test_water.py) for p, twice that for
    sigma' (the soil's own geostatic error, tests/test_soil.py, on top): measured 0.13 %
    and 0.54 % at t = 0.5 s with the default consistent grad p (0.3 s damped, then free;
    0.17 / 1.32 % with 'difference', whose reaction of the pair sum's 2 p E moves the soil;
    0.20 / 1.24 % with the former hydrostatic / symmetric forms); bounds 1 % and 2 %.
    Largest displacement 4.2 um (28 um with 'difference', 5.7 um with the former forms),
    bound 0.05 dx.
    The soil surface, where n jumps from 0.375 to 1, has the same budget: mean p in
    the 2 dx band below it within 1 % (measured -0.34 %, -0.15 % with 'difference'; it was -3.1 % when the
    water's p grad n came from the soil kernel rather than from the water's own
    sampling of n, THEORY section 10)."""
    sc = warpsph.builtin_scene("submerged-soil")
    sim = Simulation(sc, device)
    sim.advance_to(sc.solver.t_end)
    fr = sim.frame()
    err = A.submerged_errors(fr, sc, water_top=0.2, soil_top=0.1)
    err_p, err_s = err["pore_pressure"], err["effective_stress"]
    assert err_p < 0.01 and err_s < 0.02, (err_p, err_s)
    assert err["max_displacement"] < 0.05 * sc.solver.dx
    w = fr.layers["water"]
    y = w["position"][:, 1]
    band = (y > 0.1 - 2 * sc.solver.dx) & (y < 0.1)
    p_ref = sc.water.density * G * (0.2 - y[band])
    assert abs(np.mean(w["pressure"][band] - p_ref) / np.mean(p_ref)) < 0.01
    in_soil = w["porosity"] < 0.5
    np.testing.assert_allclose(np.median(w["porosity"][in_soil]), sc.soil.porosity, rtol=2e-3)


def test_sheet_pile_seepage_head_field(device):
    """Case 11: seepage under a sheet pile through a rigid sand, head field against the
    independent Laplace solution of the same geometry (warpsph.seepage). The head is
    normalised by the reservoirs' measured heads, phi = (h - h_d)/(h_u - h_d) with
    h = p/(rho_w g) + y; the reference has the plate's 5 mm thickness. Measured at dx = 5 mm
    (D/dx = 15): RMS of phi - phi_ref over the pore water 0.60 % at t = 0.3 s, 0.75 % at
    0.4 s, tip head 0.479 against 0.501 at 0.3 s; the mean head on the base of Terzaghi's
    prism (what sets the critical head) 0.316 against 0.322 (-1.9 %). (With the former
    hydrostatic / symmetric forms: RMS 2.28 %, tip 0.515, prism head 0.330. Before the plate
    ghosts past the far face were hidden from particles below the tip: RMS 1.57 %, tip
    0.478, prism head 0.305, -5.5 %.) Bounds: RMS 3 %, tip head within 0.05, prism head
    within 0.03 (the field's RMS bound)."""
    from warpsph import seepage

    sc = warpsph.builtin_scene("sheet-pile-seepage")
    sim = Simulation(sc, device)
    sim.advance_to(0.3)
    f = sim.frame().layers["water"]
    x, y = f["position"][:, 0], f["position"][:, 1]
    head = f["pressure"] / (1000.0 * G) + y
    up = (x < 0.18) & (y > 0.17) & (y < 0.22)  # free water upstream
    dn = (x > 0.22) & (y > 0.152) & (y < 0.16)  # free water downstream
    hu, hd = np.median(head[up]), np.median(head[dn])
    assert abs((hu - hd) - 0.08) < 0.004  # the levels barely moved: ~ 0.08 m apart
    ref = seepage.solve_sheet_pile(0.4, 0.15, 0.2025, 0.075, H=1.0, dx=0.0025, thickness=0.005)
    phi = (head - hd) / (hu - hd)
    pores = (y < 0.14) & (np.abs(x - 0.2025) > sc.solver.dx)
    rms = float(np.sqrt(np.mean((phi[pores] - ref.head_at(x[pores], y[pores])) ** 2)))
    tip = (np.abs(x - 0.2025) < 1.6 * sc.solver.dx) & (y < 0.075) & (y > 0.075 - 1.6 * sc.solver.dx)
    assert rms < 0.03, rms
    assert abs(phi[tip].mean() - ref.tip_head) < 0.05, (phi[tip].mean(), ref.tip_head)
    from warpsph.piping import PileGeometry, prism_base_head

    ha = prism_base_head(sim.frame(), PileGeometry.from_scene(sc), sc.solver.dx, 1000.0, hd) / (hu - hd)
    assert abs(ha - ref.prism_excess_head()) < 0.03, (ha, ref.prism_excess_head())


@pytest.mark.parametrize("scene, dt", [("submerged-soil", 2.0e-5), ("air-pocket", 5.0e-6)])
def test_captured_coupled_step_matches_direct_steps(device, scene, dt):
    """A step of two layers (two grid builds; porosity and drag, or the water-air interface)
    captured as a graph gives the same fields as direct launches: bit-identical on the CPU
    (record/replay); on CUDA to float32 round-off of the neighbour sums (1e-5 of each field's
    scale). With warp 1.19 the captured CUDA step lost the water grid's neighbours
    (benchmarks/NOTES.md): the water ghost pressure was 0 instead of ~900 Pa after one step,
    which this would catch."""
    from warpsph.simulation import _warp_version

    if _warp_version() < (1, 20):
        pytest.skip("coupled capture needs warp >= 1.20")
    fields = []
    for graph in (False, True):
        sc = warpsph.builtin_scene(scene)
        sc.solver.dt = dt
        sim = Simulation(sc, device, graph=graph)
        assert sim.use_graph == graph
        for _ in range(30):
            sim._one_step()
        fr = sim.frame()
        fields.append({f"{lay}.{q}": np.asarray(fr.layers[lay][q]) for lay in fr.layers
                       for q in ("position", "velocity", "stress" if lay == "soil" else "pressure")})
    for key, a in fields[0].items():
        b = fields[1][key]
        if device == "cpu":
            np.testing.assert_array_equal(a, b, err_msg=key)
        else:
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-5 * max(float(np.abs(a).max()), 1e-12), err_msg=key)


def test_graph_asked_for_a_coupled_scene_needs_warp_120(monkeypatch, tmp_path, capsys):
    """graph=True (or `--graph`) for a scene with water and soil under warp < 1.20, whose captured
    coupled step was wrong on CUDA (benchmarks/NOTES.md), is a ConfigError naming the need, not
    silently replaced by direct launches; left unset, the scene launches directly."""
    import warpsph.simulation as simulation
    from warpsph.cli import main

    monkeypatch.setattr(simulation, "_warp_version", lambda: (1, 19))
    with pytest.raises(warpsph.params.ConfigError, match=r"graph = True: .* warp >= 1.20"):
        Simulation(warpsph.builtin_scene("submerged-soil"), "cpu", graph=True)
    assert not Simulation(warpsph.builtin_scene("submerged-soil"), "cpu").use_graph
    assert main(["run", "submerged-soil", "--graph", "--out", str(tmp_path), "--t-end", "1e-4", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "warp >= 1.20" in err and "Traceback" not in err


def test_graph_of_a_coupled_scene_on_cuda_needs_the_grid_guard():
    """On CUDA every replayed HashGrid build writes its descriptor from one host variable shared
    by all grids (warp 1.20.1, H200: 500 captured coupled steps differed from direct launches by
    3.1 m/s), so a coupled capture is refused there unless the solver guards the descriptors;
    the CPU's replay (checked above) and graph unset are allowed."""
    from warpsph.simulation import coupled_graph_refusal

    assert "descriptor" in coupled_graph_refusal(True, True, (1, 20), guarded=False)
    assert coupled_graph_refusal(True, True, (1, 20), guarded=True) is None
    assert coupled_graph_refusal(True, False, (1, 20), guarded=False) is None
    assert coupled_graph_refusal(None, True, (1, 20), guarded=False) is None
    assert "warp >= 1.20" in coupled_graph_refusal(True, False, (1, 19))


def test_default_capture_of_a_coupled_scene_falls_back_where_the_capture_is_refused():
    """Left unset (graph=None), a scene with several layers is captured on CUDA only where the
    guard is set up (and warp >= 1.20): an unguarded descriptor layout or an old warp gives direct
    launches, not a wrong capture; asked for (graph=True) the same cases are a ConfigError."""
    from warpsph import ConfigError
    from warpsph.simulation import coupled_graph_choice

    assert coupled_graph_choice(None, True, (1, 20), guarded=True, default=True) is True
    assert coupled_graph_choice(None, True, (1, 20), guarded=False, default=True) is False
    assert coupled_graph_choice(None, True, (1, 19), guarded=True, default=True) is False
    assert coupled_graph_choice(None, True, (1, 20), guarded=True, default=False) is False
    assert coupled_graph_choice(False, True, (1, 20), guarded=True, default=True) is False
    assert coupled_graph_choice(True, True, (1, 20), guarded=True) is True
    with pytest.raises(ConfigError, match="descriptor"):
        coupled_graph_choice(True, True, (1, 20), guarded=False)


def test_grid_descriptor_layout_matches_the_installed_warp():
    """The guard (neighbors.GridDescriptorGuard) copies 88 bytes of a grid's descriptor and checks
    dims, point count and cell width at fixed offsets; the host grid uses the same struct, so its
    bytes show whether the installed warp has that layout (a wrong count or width must fail)."""
    import ctypes

    import warp as wp

    from warpsph.neighbors import descriptor_layout_ok

    dims, n, radius = (7, 5, 3), 11, 0.0125
    pts = wp.array(np.random.default_rng(0).random((n, 3)).astype(np.float32), dtype=wp.vec3, device="cpu")
    grid = wp.HashGrid(*dims, device="cpu")
    grid.build(pts, radius)
    raw = ctypes.string_at(grid.id, 88)
    assert descriptor_layout_ok(raw, dims, n, radius)
    assert not descriptor_layout_ok(raw, dims, n + 1, radius)
    assert not descriptor_layout_ok(raw, dims, n, 2 * radius)
    assert not descriptor_layout_ok(raw, (5, 7, 3), n, radius)
