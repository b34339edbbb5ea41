"""VALIDATION case 11 at CI size: the loose and the dense sand beside the sheet pile, the same tank and the
same head difference, between their two critical heads. The larger runs (seconds of the tank, GPU) are
`warpsph piping` and benchmarks/piping_sweep.py (benchmarks/RESULTS.md)."""

import numpy as np
import pytest

import warpsph
from warpsph.piping import PileGeometry, prism_base_head, prism_heave, reference_critical_head
from warpsph.reservoir import free_water_heads
from warpsph.simulation import Simulation

T_END, FRAMES = 0.06, 6  # [s]: 1,627 steps of the loose scene, 2,359 of the dense (its stiffer soil: the smaller dt)
G = 9.81


def _hold(name):
    """Step a built-in piping scene at its own head for T_END; per frame the prism heave [m], the pore
    water's excess head on the prism base [m] and the head difference [m]; the last frame."""
    sc = warpsph.builtin_scene(name)
    geom, dx, rho = PileGeometry.from_scene(sc), sc.solver.dx, sc.water.density
    sim = Simulation(sc, "cpu")
    heave, h_a, H = [], [], []
    for k in range(1, FRAMES + 1):
        sim.advance_to(T_END * k / FRAMES)
        fr = sim.frame()
        hu, hd = free_water_heads(fr, sc.reservoir, dx, rho, y_min=geom.T)
        heave.append(prism_heave(fr, geom, dx))
        h_a.append(prism_base_head(fr, geom, dx, rho, hd))
        H.append(hu - hd)
    return sc, geom, np.array(heave), np.array(h_a), np.array(H), fr


def _elastic_heave(sc, geom, h_a: float) -> float:
    """Estimate of the heave of an elastic prism unloaded by the seepage [m] (the test's tolerance): the pore
    water's excess head
    rises from 0 at the surface to h_a on the base (depth D), so the effective stress falls by
    gamma_w h_a y/D at depth y and the oedometric strain is that over M = E (1 - nu)/((1 + nu)(1 - 2 nu)):
    D gamma_w h_a/(2 M) in all. Twice that, for the overshoot of a load applied at once (an elastic bar
    under a step load swings to twice its static displacement). Unloading the whole depth by gamma_w h_a with
    Young's modulus instead of M would give 2.7 times more (the loose sand: 0.057 mm): the loose sand's
    margin below is against this estimate, not a strict bound."""
    E, nu = sc.soil.youngs_modulus, sc.soil.poisson_ratio
    M = E * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
    return 2.0 * geom.D * sc.water.density * G * h_a / (2.0 * M)


def test_loose_sand_heaves_where_dense_sand_holds_at_the_same_head():
    """sheet-pile-loose (e = 0.9) and sheet-pile-dense (e = 0.6), 8,110 particles each at dx = 5 mm, held at
    H = 0.22 m for 0.06 s. Terzaghi's prism method on the scene's own Laplace field gives critical heads of
    0.2016 and 0.2394 m, so H lies between them: the loose prism is lifted (the uplift exceeds its buoyant
    weight), the dense one holds.
    - Dense: the prism's heave stays within the elastic estimate of its unloading (_elastic_heave with the
      largest measured h_a; ~0.008 mm; measured |heave| <= 0.004 mm);
    - loose: the prism heaves more than three times its own elastic estimate (3 x ~0.021 mm; measured
      0.095 mm at 0.06 s), rising in every frame from 0.02 s and faster than the whole estimate a frame over
      the last two (0.025 and 0.026 mm a frame), and its largest displacement lies at the downstream face of
      the pile, within D/2 of it and D/4 of the tip's depth (the tip's corner, where the seepage gradient is
      largest);
    - the measured head difference lies between the two critical heads in every frame after start-up.
    Measured (benchmarks/RESULTS.md, session 27; code at 1420867): loose 0.0035 ... 0.0945 mm over 0.01 ... 0.06 s; dense
    -0.0036 ... -0.0005 mm. All of it lies in the soil's damped start (soil.damping_time = 0.2 s), which slows
    the loose prism's rise but does not lift the dense one. A failing coupling (no drag, no buoyancy, or drag of the wrong sign) moves both
    or neither."""
    loose, dense = {}, {}
    for name, rec in (("sheet-pile-loose", loose), ("sheet-pile-dense", dense)):
        rec["sc"], rec["geom"], rec["heave"], rec["h_a"], rec["H"], rec["frame"] = _hold(name)
        rec["ref"] = reference_critical_head(rec["sc"])
    assert loose["ref"] == pytest.approx(0.2016, abs=2e-4) and dense["ref"] == pytest.approx(0.2394, abs=2e-4)
    for rec in (loose, dense):  # the reservoirs hold H = 0.22 m within the frames' slosh (+-0.01 m at dx 5 mm)
        H = rec["H"][1:]  # from 0.02 s (the reservoirs start the flow at t = 0)
        assert np.all((H > loose["ref"]) & (H < dense["ref"])), rec["H"]
    bound_dense = _elastic_heave(dense["sc"], dense["geom"], float(np.max(dense["h_a"])))
    assert np.all(np.abs(dense["heave"]) <= bound_dense), (dense["heave"], bound_dense)
    bound_loose = _elastic_heave(loose["sc"], loose["geom"], float(np.max(loose["h_a"])))
    assert loose["heave"][-1] > 3.0 * bound_loose, (loose["heave"], bound_loose)
    assert np.all(np.diff(loose["heave"][1:]) > 0.0), loose["heave"]
    assert np.all(np.diff(loose["heave"][-3:]) > bound_loose), (loose["heave"], bound_loose)  # rising, not settling
    g, s = loose["geom"], loose["frame"].layers["soil"]
    u = np.linalg.norm(s["displacement"], axis=1)
    x, y = s["position"][int(u.argmax()), :2]
    face, dx = g.x_p + 0.5 * g.thickness, loose["sc"].solver.dx
    assert face - dx <= x <= face + 0.5 * g.D and abs(y - (g.T - g.D)) <= 0.25 * g.D, (x, y)
