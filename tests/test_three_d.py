"""3-D sheet piles (issue 6's 3-D scene): the reservoirs on an (x, z) grid of columns, a
plate of finite width, and the built-in sheet-pile-3d through a thin copy at CPU size."""

import numpy as np
import pytest
import warp as wp

import warpsph
from warpsph import kernels_reservoir as kr
from warpsph import piping
from warpsph.builder import builder_from_scene
from warpsph.config import ConfigError, rechecked
from warpsph.kernels_space import Plates, plate_blocks
from warpsph.simulation import Simulation


def thin_scene():
    """sheet-pile-3d cut to a slab 4 cm deep at dx = 1 cm, the pile 1 cm thick at x = 0.205 m
    over z = 0.01 ... 0.03 m in the ground (piping.slab_3d): ~8k particles."""
    return piping.slab_3d(dx=0.01, depth=0.04, width=(0.01, 0.03))


def test_transfer_3d_against_a_reference_placement():
    """Kernel level, 3 x 2 upstream columns: each moved particle lands on the lowest column
    (ties from the cursor), at its (x, z) centre, (row + 1) dx above the highest surface of
    the column and its eight neighbours. Reference: the same rule written in NumPy; compared
    as sets of positions (which particle takes which slot is the atomics' order)."""
    r = kr.ReservoirParams()
    r.up_lo, r.up_hi, r.down_lo, r.down_hi = 0.0, 0.03, 0.1, 0.2
    r.level, r.level_end, r.ramp_time, r.dx, r.rho0 = 0.2, 0.2, 0.0, 0.01, 1000.0
    r.nx, r.nz, r.z_lo = 3, 2, 0.05
    r.columns = 6
    heights = np.array([0.30, 0.28, 0.31, -1.0e30, 0.28, 0.33], np.float32)
    top = wp.array(heights, dtype=float, device="cpu")
    order = wp.zeros(6, dtype=wp.int32, device="cpu")
    wp.launch(kr.reservoir_order, dim=6, device="cpu",
              inputs=[r, top, wp.array([0], dtype=wp.int32, device="cpu")], outputs=[order])
    expected_order = sorted(range(6), key=lambda c: (heights[c], c))
    assert order.numpy().tolist() == expected_order == [3, 1, 4, 0, 2, 5]
    k = 8  # more than the columns: a second row on the lowest two
    x = wp.array([[0.15, 0.21 + 0.01 * i, 0.06] for i in range(k)] + [[0.15, 0.19, 0.06]], dtype=wp.vec3,
                 device="cpu")
    n, mass = wp.ones(k + 1, dtype=float, device="cpu"), wp.full(k + 1, 0.1, dtype=float, device="cpu")
    v, acc = wp.ones(k + 1, dtype=wp.vec3, device="cpu"), wp.zeros(k + 1, dtype=wp.vec3, device="cpu")
    rho, p = wp.zeros(k + 1, dtype=float, device="cpu"), wp.ones(k + 1, dtype=float, device="cpu")
    counter, moved = wp.zeros(1, dtype=wp.int32, device="cpu"), wp.zeros(1, dtype=wp.float64, device="cpu")
    wp.launch(kr.reservoir_transfer, dim=k + 1, device="cpu",
              inputs=[r, wp.zeros(1, dtype=wp.float64, device="cpu"), top, n, mass, order, counter, x, v, rho, p,
                      acc, wp.zeros(k + 1, dtype=wp.vec3, device="cpu"), wp.zeros(k + 1, dtype=float, device="cpu"),
                      moved])
    assert counter.numpy()[0] == k and moved.numpy()[0] == pytest.approx(0.1 * k)
    ref = []
    grid = heights.reshape(2, 3)  # [cz, cx]
    for slot in range(k):
        col, row = expected_order[slot % 6], slot // 6
        cx, cz = col % 3, col // 3
        y0 = grid[max(cz - 1, 0):cz + 2, max(cx - 1, 0):cx + 2].max()
        ref.append((0.005 + 0.01 * cx, y0 + (row + 1) * 0.01, 0.055 + 0.01 * cz))
    got = x.numpy()[:k]
    # reservoir_top bins the upstream free water by (x, z) column: its highest particle per column
    pts = np.array([[0.005, 0.30, 0.055], [0.005, 0.33, 0.055], [0.025, 0.28, 0.055], [0.015, 0.31, 0.065],
                    [0.025, 0.40, 0.065], [0.05, 0.50, 0.055]], np.float32)  # the last: outside the x-range
    top2 = wp.full(6, -1.0e30, dtype=float, device="cpu")
    wp.launch(kr.reservoir_top, dim=len(pts), device="cpu",
              inputs=[r, wp.array(pts, dtype=wp.vec3, device="cpu"), wp.ones(len(pts), dtype=float, device="cpu")],
              outputs=[top2])
    np.testing.assert_allclose(top2.numpy(), [0.33, -1.0e30, 0.28, -1.0e30, 0.31, 0.40], rtol=1e-6)
    np.testing.assert_allclose(sorted(map(tuple, got)), sorted(ref), atol=1e-6)
    np.testing.assert_array_equal(x.numpy()[k], np.float32([0.15, 0.19, 0.06]))  # below the level: stays


@wp.kernel
def _blocks(plates: Plates, a: wp.array(dtype=wp.vec3), b: wp.array(dtype=wp.vec3), out: wp.array(dtype=int)):
    i = wp.tid()
    out[i] = int(plate_blocks(plates, a[i], b[i]))


def _blocked(plates, a, b) -> list:
    """plate_blocks for each pair (a[i], b[i]), as 0/1."""
    out = wp.zeros(len(a), dtype=int, device="cpu")
    wp.launch(_blocks, dim=len(a), device="cpu", inputs=[plates, wp.array(a, dtype=wp.vec3, device="cpu"),
                                                         wp.array(b, dtype=wp.vec3, device="cpu")], outputs=[out])
    return out.numpy().tolist()


def test_plate_width_blocks_only_across_the_pile():
    """The embedded plate spans z in [0.01, 0.03]; the plate above the ground the whole depth.
    A pair across the pile is cut inside the width and above the ground, not in the gaps at
    the ends nor below the tip; the builder leaves soil in the pile's column in the gaps only."""
    sc = thin_scene()
    model = builder_from_scene(sc).finalize("cpu")
    cases = [((0.02, 0.10), 1), ((0.005, 0.10), 0), ((0.035, 0.10), 0), ((0.005, 0.30), 1), ((0.02, 0.05), 0)]
    a = [[0.195, y, z] for (z, y), _ in cases]
    b = [[0.215, y, z] for (z, y), _ in cases]
    assert _blocked(model.plates, a, b) == [c for _, c in cases]
    soil = model.layers["soil"].initial_position
    col = (np.abs(soil[:, 0] - 0.205) < 1e-4) & (soil[:, 1] > 0.075)  # the pile's column above its tip
    assert not ((soil[col, 2] > 0.01) & (soil[col, 2] < 0.03)).any()
    assert ((soil[col, 2] < 0.01) | (soil[col, 2] > 0.03)).sum() == 2 * 7  # 2 z-columns x 7 rows in the gaps


def test_width_is_checked():
    sc = thin_scene()
    sc.wall[1].width = [0.03, 0.01]
    with pytest.raises(ConfigError, match=r"wall\[1\]\.width"):
        rechecked(sc)
    sc2 = warpsph.builtin_scene("sheet-pile-loose")
    sc2.wall[1].width = [0.0, 0.1]
    with pytest.raises(ConfigError, match=r"wall\[1\]\.width = \[0\.0, 0\.1\]: only for a plate in a 3-D scene"):
        rechecked(sc2)


def test_thin_3d_tank_moves_water_round_and_keeps_its_ledger():
    """The thin 3-D tank with the downstream level held 2 cm below its surface, 3 ms (~20 steps): the
    water above it goes to the upstream columns (x and z at column centres, inside the
    upstream x-range), the moved mass is that of the particles found moved, the count and
    mass are unchanged, every value is finite and no particle is inside the pile. The prism
    is read over the pile's width (PileGeometry.z_range), and the reference head comes from the
    3-D Laplace field (warpsph.seepage3d): below the full-width (2-D) one, as water passes the ends."""
    sc = thin_scene()
    sc.reservoir.level = 0.23
    sc.reservoir.every = 5
    sim = Simulation(sc, "cpu")
    assert (sim.reservoirs.params.nx, sim.reservoirs.params.nz) == (19, 4)
    f0 = sim.frame().layers["water"]
    sim.advance_to(0.003)  # ~20 steps, four transfers
    fr = sim.frame()
    f = fr.layers["water"]
    assert len(f["id"]) == len(f0["id"]) and f["mass"].sum() == pytest.approx(f0["mass"].sum(), rel=1e-6)
    x0, x = f0["position"], f["position"]
    jumped = (x0[:, 0] > 0.21) & (x[:, 0] < 0.195)  # from beyond the downstream face to upstream
    assert jumped.sum() >= 2 * 19 * 4  # at least the two rows above 0.23 m: 19 x-columns by 4 z-columns
    np.testing.assert_allclose(sim.reservoirs.moved_mass(), f0["mass"][jumped].sum(), rtol=1e-6)
    zc = (x[jumped, 2] - 0.005) / 0.01
    assert np.allclose(zc, np.round(zc), atol=1e-3) and x[jumped, 2].min() > 0 and x[jumped, 2].max() < 0.04
    for name, lay in fr.layers.items():
        assert np.isfinite(lay["position"]).all() and np.isfinite(lay["velocity"]).all(), name
        p = lay["position"]
        inside = (np.abs(p[:, 0] - 0.205) < 0.005) & (p[:, 1] > 0.075) & (p[:, 1] < 0.15) \
            & (p[:, 2] > 0.01) & (p[:, 2] < 0.03)
        assert not inside.any(), name
    geom = piping.PileGeometry.from_scene(sc)
    assert geom.z_range == (0.01, 0.03)
    assert np.isfinite(piping.prism_heave(fr, geom, sc.solver.dx))
    from warpsph import seepage

    h3 = piping.reference_critical_head(sc)
    h2 = seepage.critical_head_for_void_ratio(seepage.solve_sheet_pile(0.4, 0.15, 0.205, 0.075, dx=0.005,
                                                                       thickness=0.01), 0.075, 0.9)
    assert 0.5 * h2 < h3 < h2, (h3, h2)
    # the 3-D path with the pile across the whole depth is the 2-D problem: the same head
    full = piping.slab_3d(dx=0.01, depth=0.04, width=(0.0, 0.04))
    assert piping.reference_critical_head(full) == pytest.approx(h2, rel=1e-6)


def test_box_ghosts_do_not_mix_the_sides_of_a_plate():
    """A full-depth plate between 0.4 m and 0.2 m of still water in a 3-D box: the ghosts
    behind the box's z-faces next to the plate take their pressure from their own side only
    (ModelBuilder._side_box_ghosts: they become ghosts of the plate's side they lie on; the
    plate's own ghosts continue into the wall, Plate.ghosts(beyond=...)).
    Reference: the Adami extrapolation of the hydrostatic start, p_w = rho g (H_side - y_w),
    to 0.1 % of rho g H_side (float32 sums). As ordinary ghosts they averaged both sides:
    0.5 % off next to the plate at this dx (2.5 cm, h/dx 1.3: the far side's weights are small)."""
    from warpsph.builder import ModelBuilder
    from warpsph.config import MaterialWater, SolverConfig
    from warpsph.solver import Solver

    dx, xp, G = 0.025, 0.3125, 9.81
    b = ModelBuilder(3, dx, [0, 0, 0], [0.625, 0.6, 0.1])
    b.add_water(MaterialWater(sound_speed=20.0, artificial_viscosity=0.05, density_diffusion=0.1))
    b.add_block("water", [0, 0, 0], [0.3, 0.4, 0.1])
    b.add_block("water", [0.325, 0, 0], [0.625, 0.2, 0.1])
    b.add_wall_box([0, 0, 0], [0.625, 0.6, 0.1], open_sides=["y+"])
    b.add_wall_plate([xp, 0.0, 0.0], [xp, 0.6, 0.0], thickness=dx)
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx, gravity=[0.0, -G, 0.0]))
    state = model.state()
    solver.initialize(state)
    lay = solver.layers[0]
    xw = lay.wm.position.numpy()
    pw = state.layers["water"].wall_pressure.numpy()
    h = model.layers["water"].smoothing_length
    side = lay.wm.side.numpy()
    behind = np.maximum(-xw[:, 2], xw[:, 2] - 0.1)  # depth behind a z-face; the third layer is out of reach
    own = (side >= 0) & ((side % 2 == 0) == (xw[:, 0] > xp))  # not the plate's ghosts past its far face
    sel = (own & (behind > 0) & (behind < 2 * dx) & (np.abs(xw[:, 0] - xp) < 2 * h)
           & (np.abs(xw[:, 0] - xp) > 0.5 * dx) & (xw[:, 1] > 0.05) & (xw[:, 1] < 0.15))
    assert sel.sum() >= 16
    depth = np.where(xw[sel, 0] < xp, 0.4, 0.2)
    ref = 1000.0 * G * (depth - xw[sel, 1])
    assert np.all(np.abs(pw[sel] - ref) < 1e-3 * 1000.0 * G * depth), np.c_[xw[sel], pw[sel], ref]


def test_junction_ghosts_are_not_doubled():
    """Where the 3-D tank's pile meets its z-faces the box's ghosts inside the plate are dropped
    and the plate's ghosts continue into the wall: no two ghosts of one side (or two ordinary
    ghosts) share a site, in the tank and in a copy whose pile is a screen (seen by the soil
    only: no continuation, the box's ghosts stay ordinary)."""
    for screen in (False, True):
        sc = thin_scene()
        if screen:
            sc.wall[1].seen_by = ["soil"]
            sc.wall[2].seen_by = ["soil"]
        model = builder_from_scene(rechecked(sc)).finalize("cpu")
        x, side = model.walls.position.numpy(), model.walls.side.numpy()
        key = np.round(x / 1e-4).astype(np.int64)
        for tag in np.unique(side):
            k = key[side == tag]
            assert len(np.unique(k, axis=0)) == len(k), (screen, tag)
        if screen:
            behind_z = (x[:, 2] < 0) | (x[:, 2] > 0.04)
            assert (side[behind_z] == -1).all()


def test_section_2d_is_the_full_width_slab_cut():
    """piping.section_2d (the 2-D counterpart of a full-width slab) puts the pile on the dx lattice by the
    rule slab_3d uses: at dx = 1 cm both make it 1 cm thick from x = 0.2 m (faces on lattice lines, which
    check_lattice holds), with the reservoirs ending dx/2 from its faces; at dx = 5 mm both keep the scene's pile."""
    for dx, x_p, t in ((0.01, 0.205, 0.01), (0.005, 0.2025, 0.005)):
        two = piping.section_2d(dx, rigid=True)
        three = piping.slab_3d(dx, depth=0.04, width=(0.0, 0.04), rigid=True)
        g2, g3 = piping.PileGeometry.from_scene(two), piping.PileGeometry.from_scene(three)
        for g in (g2, g3):
            assert (g.x_p, g.thickness, g.D, g.T, g.W) == pytest.approx((x_p, t, 0.075, 0.15, 0.4))
        piping.check_lattice(two)
        piping.check_lattice(three)
        assert two.reservoir.upstream == pytest.approx(three.reservoir.upstream)
        assert two.reservoir.downstream == pytest.approx(three.reservoir.downstream)
        if dx == 0.01:
            assert two.reservoir.upstream[1] == pytest.approx(x_p - t / 2 - dx / 2)
            assert two.reservoir.downstream[0] == pytest.approx(x_p + t / 2 + dx / 2)
        assert two.soil.law == three.soil.law == "rigid" and two.scene.dim == 2


def test_full_width_plate_blocks_pairs_across_a_periodic_boundary():
    """A full-width pile in a slab periodic along z (L = 6 cm): a neighbour loop meets a pair across
    the boundary with the query point shifted by one period, so the pair's segment crosses the pile's
    plane just outside [0, L]. Such pairs are cut too (builder._through_periodic: the kernels' copy of the
    plate spans three periods); pairs on one side of the pile are not. Before, (0.195, 0.1, 0.075) ->
    (0.215, 0.1, 0.055) crossed at z = 0.065 and passed through the pile."""
    sc = piping.slab_3d(0.01, depth=0.06, width=(0.0, 0.06), rigid=True)
    sc.domain.periodic[2] = True
    model = builder_from_scene(rechecked(sc)).finalize("cpu")
    a = [[0.195, 0.10, 0.015 + 0.06], [0.195, 0.10, 0.045 - 0.06], [0.195, 0.30, 0.015 + 0.06],
         [0.185, 0.10, 0.015 + 0.06], [0.195, 0.10, 0.03]]
    b = [[0.215, 0.10, 0.055], [0.215, 0.10, 0.005], [0.215, 0.30, 0.055], [0.195, 0.10, 0.055],
         [0.215, 0.10, 0.03]]
    assert _blocked(model.plates, a, b) == [1, 1, 1, 0, 1]
    plain = builder_from_scene(piping.slab_3d(0.01, depth=0.06, width=(0.0, 0.06), rigid=True)).finalize("cpu")
    assert _blocked(plain.plates, a, b) == [0, 0, 0, 0, 1]  # z-walls, not periodic: the plate's own extent
