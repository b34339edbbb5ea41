"""Head-controlled reservoirs (warpsph.reservoir): the downstream level is held, the moved
water lands on the upstream surface, the ledger is exact."""

import numpy as np
import pytest

import warpsph
from warpsph import ConfigError
from warpsph.config import ReservoirConfig, scene_from_dict, scene_to_toml, tomllib
from warpsph.simulation import Simulation


def test_level_ramp_moves_water_upstream(device):
    """The rigid-sand sheet-pile tank at dx = 1 cm with the downstream level lowered from
    0.17 m to 0.15 m over 0.2 s: every free-water particle above the level moves to the
    upstream surface. Checked: the particle count and mass are unchanged, the moved mass
    equals the mass of the particles found moved (positions compared), no free water stays
    above the level downstream, and the upstream surface rose by the moved volume over
    the upstream width (within one row, dx)."""
    sc = warpsph.builtin_scene("sheet-pile-seepage")
    sc.solver.dx = 0.01
    sc.reservoir = ReservoirConfig(upstream=[0.0, 0.1975], downstream=[0.2075, 0.4], level=0.17,
                                   level_end=0.15, ramp_time=0.2, every=5)
    sim = Simulation(sc, device)
    f0 = sim.frame().layers["water"]
    sim.advance_to(0.25)
    f = sim.frame().layers["water"]
    assert len(f["id"]) == len(f0["id"])
    np.testing.assert_allclose(f["mass"].sum(), f0["mass"].sum(), rtol=1e-6)
    x0, x = f0["position"], f["position"]
    jumped = (x0[:, 0] > 0.2075) & (x[:, 0] < 0.1975)  # went from downstream to upstream
    moved = sim.reservoirs.moved_mass()
    assert jumped.sum() >= 10
    np.testing.assert_allclose(moved, f0["mass"][jumped].sum(), rtol=1e-6)
    down = (x[:, 0] > 0.2075) & (f["porosity"] >= 0.99)
    assert not (x[down, 1] > 0.15 + 0.5 * sc.solver.dx).any()
    rise = x[x[:, 0] < 0.1975, 1].max() - x0[x0[:, 0] < 0.1975, 1].max()
    expected = moved / sc.water.density / 0.1975
    assert abs(rise - expected) <= sc.solver.dx, (rise, expected)


@pytest.mark.parametrize("bad, field", [
    (dict(upstream=[0.2, 0.1]), "reservoir.upstream"),
    (dict(downstream=[0.1, 0.3]), "reservoir.upstream"),  # overlaps
    (dict(level_end=0.3), "reservoir.level_end"),
    (dict(level_end=0.1, ramp_time=0.0), "reservoir.ramp_time"),
    (dict(downstream=[0.25, 0.5]), "reservoir.downstream"),  # outside the domain
    (dict(level=0.5), "reservoir.level"),  # above the domain
])
def test_bad_reservoir_names_the_field(bad, field):
    sc = warpsph.builtin_scene("sheet-pile-seepage")
    args = dict(upstream=[0.0, 0.1975], downstream=[0.2075, 0.4], level=0.17)
    args.update(bad)
    d = tomllib.loads(scene_to_toml(sc))  # validate through the scene, as a TOML file would
    d["reservoir"] = args
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        scene_from_dict(d)


@pytest.mark.parametrize("name,t_end", [("sheet-pile-seepage", 0.08), ("sheet-pile-air", 0.03)])
def test_run_summary_has_the_mass_ledger(tmp_path, name, t_end):
    """The run summary's ledger per layer: stored = start + in - out to round-off (float64
    sums of the float32 masses), with the reservoir's moved mass as both in and out; soil and
    air (three layers: sheet-pile-air) neither gain nor lose mass."""
    sc = warpsph.builtin_scene(name)
    sc.solver.dx = 0.01
    sc.reservoir = ReservoirConfig(upstream=[0.0, 0.1975], downstream=[0.2075, 0.4], level=0.17,
                                   level_end=0.15, ramp_time=t_end * 0.6, every=5)
    if name == "sheet-pile-air":  # the pocket's top pressure for the lower level (no start transient)
        sc.block[3].top_pressure = 1000.0 * 9.81 * (0.17 - sc.block[3].hi[1])
    sim = Simulation(sc, "cpu")
    summ = sim.run(out_dir=str(tmp_path), t_end=t_end, frames=2, progress=False)
    led = summ.ledger["water"]
    assert led["in"] == led["out"] == pytest.approx(sim.reservoirs.moved_mass()) and led["in"] > 0
    assert abs(led["stored"] - led["start"] - led["in"] + led["out"]) < 1e-9 * led["stored"]
    assert summ.ledger["soil"]["stored"] == pytest.approx(summ.ledger["soil"]["start"])
    assert "mass water" in summ.text()
    # the same ledger, frame by frame, in the HDF5 file; "stored" against the particles' own
    # masses written in each frame (an independent sum)
    from warpsph.io import load_h5

    run = load_h5(tmp_path / f"{name}.h5")
    lw = run.ledgers["water"]
    assert len(lw["stored"]) == len(run) == 3
    assert np.all(np.diff(lw["in"]) >= 0) and lw["in"][0] == 0.0 and lw["in"][-1] == pytest.approx(led["in"])
    assert np.allclose(lw["stored"], lw["start"] + lw["in"] - lw["out"], rtol=1e-9, atol=0)
    layers = {"water", "soil"} | ({"air"} if name == "sheet-pile-air" else set())
    assert set(run.ledgers) == set(summ.ledger) == layers
    for lay in layers - {"soil"}:  # each fluid's stored mass against its particles' own masses in each frame
        masses = run.field(lay, "mass").astype(np.float64).sum(axis=1)
        assert np.allclose(run.ledgers[lay]["stored"], masses, rtol=1e-6), lay
    if "air" in layers:
        la = summ.ledger["air"]
        assert la["in"] == la["out"] == 0.0 and la["stored"] == pytest.approx(la["start"], rel=1e-12)
        assert "mass air" in summ.text()


def test_moved_water_fills_the_lowest_columns():
    """The transfer puts each moved particle on the lowest upstream column (empty ones first,
    ties taken round-robin from the cursor), one dx above the highest of that column and its
    two neighbours: it fills troughs, so it damps the basin's sloshing rather than forcing it.
    Kernel-level: five columns with known surface heights, three particles above the level."""
    import warp as wp

    from warpsph import kernels_reservoir as kr

    r = kr.ReservoirParams()
    r.up_lo, r.up_hi, r.down_lo, r.down_hi = 0.0, 0.05, 0.1, 0.2
    r.level, r.level_end, r.ramp_time, r.dx, r.columns, r.rho0 = 0.2, 0.2, 0.0, 0.01, 5, 1000.0
    r.nx, r.nz, r.z_lo = 5, 1, 0.0  # 2-D: one row of columns
    top = wp.array([0.30, 0.28, 0.31, -1.0e30, 0.28], dtype=float, device="cpu")
    order = wp.zeros(5, dtype=wp.int32, device="cpu")
    heights = top.numpy()
    for cursor in (0, 2):  # reference: sort by (height, distance from the cursor round the columns)
        expected = sorted(range(5), key=lambda c: (heights[c], (c - cursor) % 5))
        assert expected == ([3, 1, 4, 0, 2] if cursor == 0 else [3, 4, 1, 0, 2])  # ties 1 / 4 swap with the cursor
        wp.launch(kr.reservoir_order, dim=5, device="cpu",
                  inputs=[r, top, wp.array([cursor], dtype=wp.int32, device="cpu")], outputs=[order])
        assert order.numpy().tolist() == expected, cursor
    # three free-water particles above the downstream level (0.2 m), one below it
    x = wp.array([[0.15, 0.25, 0.0], [0.12, 0.21, 0.0], [0.18, 0.19, 0.0], [0.11, 0.30, 0.0]], dtype=wp.vec3,
                 device="cpu")
    n = wp.ones(4, dtype=float, device="cpu")
    mass = wp.full(4, 0.1, dtype=float, device="cpu")
    v, acc = wp.ones(4, dtype=wp.vec3, device="cpu"), wp.zeros(4, dtype=wp.vec3, device="cpu")
    rho, p = wp.zeros(4, dtype=float, device="cpu"), wp.ones(4, dtype=float, device="cpu")
    counter, moved = wp.zeros(1, dtype=wp.int32, device="cpu"), wp.zeros(1, dtype=wp.float64, device="cpu")
    time = wp.zeros(1, dtype=wp.float64, device="cpu")
    x_res, rho_res = wp.full(4, 1e-9, dtype=wp.vec3, device="cpu"), wp.full(4, 1e-5, dtype=float, device="cpu")
    wp.launch(kr.reservoir_transfer, dim=4, device="cpu",
              inputs=[r, time, top, n, mass, order, counter, x, v, rho, p, acc, x_res, rho_res, moved])
    xs = x.numpy()
    cols = np.floor(xs[:, 0] / r.dx).astype(int)
    moved_k = [k for k in range(4) if k != 2]
    assert counter.numpy()[0] == 3 and moved.numpy()[0] == pytest.approx(0.3)
    assert sorted(cols[moved_k].tolist()) == [1, 3, 4]  # the three lowest columns (order, cursor 2)
    # a moved particle starts afresh: the remainders of its old position and density are cleared, the others kept
    np.testing.assert_array_equal(x_res.numpy()[moved_k], 0.0)
    np.testing.assert_array_equal(rho_res.numpy()[moved_k], 0.0)
    assert np.all(x_res.numpy()[2] == np.float32(1e-9)) and rho_res.numpy()[2] == np.float32(1e-5)
    surf = top.numpy()
    for k in moved_k:
        c = cols[k]
        y0 = max(surf[max(c - 1, 0):c + 2])
        assert xs[k, 1] == pytest.approx((y0 if y0 > -1e29 else r.level) + r.dx, abs=1e-6)
        assert xs[k, 0] == pytest.approx((c + 0.5) * r.dx, abs=1e-7)
    assert xs[2].tolist() == pytest.approx([0.18, 0.19, 0.0])  # below the level: left alone
    assert (v.numpy()[moved_k] == 0).all() and (p.numpy()[moved_k] == 0).all()
    assert (rho.numpy()[moved_k] == r.rho0).all()


def test_free_water_heads_at_the_soil_surface():
    """free_water_heads(at=T): a line through each reservoir's free-water heads, evaluated at T. Two
    columns whose head drifts linearly with depth (h = h0 + s (y_top - y), as a lattice moment != 1 makes
    it): the median reads the head at mid-depth, ``at`` the exact h(T); pore water (n < 0.99) is left out."""
    from types import SimpleNamespace

    from warpsph.io.frame import Frame
    from warpsph.reservoir import free_water_heads

    dx, T, g, rho = 0.01, 0.15, 9.81, 1000.0
    xs, ys, heads, poro = [], [], [], []
    for (x0, x1), top, h0, s in (((0.0, 0.19), 0.47, 0.469, 0.017), ((0.22, 0.4), 0.25, 0.250, 0.011)):
        for x in np.arange(x0 + dx / 2, x1, dx):
            for y in np.arange(dx / 2, top, dx):
                xs.append(x)
                ys.append(y)
                heads.append(h0 + s * (top - y) + (0.0 if y > T else 0.1))  # pore water: another head
                poro.append(1.0 if y > T else 0.47)
    y = np.array(ys)
    pos = np.stack([np.array(xs), y, np.zeros_like(y)], axis=1).astype(np.float32)
    p = (np.array(heads) - y) * rho * g
    fr = Frame(step=0, time=0.0, layers={"water": {"position": pos, "pressure": p, "porosity": np.array(poro),
                                                  "velocity": np.zeros_like(pos), "id": np.arange(len(y))}})
    free = np.array(poro) >= 0.99
    cfg = SimpleNamespace(upstream=[0.0, 0.19], downstream=[0.22, 0.4])
    hu, hd = free_water_heads(fr, cfg, dx, rho, g, y_min=T, at=T)
    assert hu == pytest.approx(0.469 + 0.017 * (0.47 - T), abs=1e-6)
    assert hd == pytest.approx(0.250 + 0.011 * (0.25 - T), abs=1e-6)
    mu, md = free_water_heads(fr, cfg, dx, rho, g, y_min=T)  # the medians: the heads at mid-depth (less)
    assert mu < hu - 1e-3 and md < hd - 3e-4
    one = free & (pos[:, 1] < T + dx)  # a single row of free water over the soil: no line, the median
    fr1 = Frame(step=0, time=0.0, layers={"water": {k: v[one | ~free] for k, v in fr.layers["water"].items()}})
    hu1, hd1 = free_water_heads(fr1, cfg, dx, rho, g, y_min=T, at=T)
    assert hu1 == pytest.approx(np.median(np.array(heads)[one & (pos[:, 0] < 0.19)]), abs=1e-6)
