"""Pore-water shifting (water.pore_shifting, docs/THEORY.md section 10): the shift
dr = -A h |v| dt grad C restores a regular arrangement of pore water that flows through soil,
leaves an ordered flow and the Darcy flux alone, and is refused without soil."""

import numpy as np
import pytest

import warpsph
from warpsph.config import rechecked
from warpsph.params import ConfigError
from warpsph.simulation import Simulation
from warpsph.smoothing import cubic_f_np

L = np.array([0.1, 0.06])  # the darcy-column box, periodic both ways


def _grad_c(x, vol, h):
    """|grad C_a| = |sum_b V_b grad_a W_ab| per particle (periodic images by nearest distance)."""
    d = x[:, None, :2] - x[None, :, :2]
    d -= np.round(d / L) * L
    f = cubic_f_np(np.linalg.norm(d, axis=2), h, 2)
    np.fill_diagonal(f, 0.0)
    return np.linalg.norm(np.einsum("ij,j,ijk->ik", f, vol, d), axis=1)


def _run(shifting, jitter, t_end=0.03):
    """darcy-column (rigid sand e = 0.6, body force i = 1, k = 1e-2: pore speed 2.7 cm/s)."""
    sc = warpsph.builtin_scene("darcy-column")
    sc.soil.permeability, sc.water.pore_shifting = 1e-2, shifting
    sim = Simulation(rechecked(sc), "cpu")
    w = sim.state.layers["water"]
    x = w.particle_position.numpy()
    x[:, :2] += np.random.default_rng(1).uniform(-jitter, jitter, (len(x), 2)) * sc.solver.dx
    w.particle_position.assign(x)
    sim.advance_to(t_end)
    f = sim.frame().layers["water"]
    h = sc.solver.h_factor * sc.solver.dx
    disorder = float(np.mean(_grad_c(f["position"], f["mass"] / f["density"], h)) * h)
    flux = float(np.mean(f["porosity"] * f["velocity"][:, 0])) / sc.soil.permeability  # q / (k i), i = 1
    return disorder, flux, f["position"], sc.solver.dx


def test_shifting_orders_flowing_pore_water_and_keeps_the_darcy_flux():
    """A pore-water lattice jittered by +-0.15 dx keeps its disorder while it flows (h |grad C| 0.100 at
    t = 0 and at 0.03 s, 300 steps; measured); with A = 10 it falls to 0.016 (measured), bound 0.3 of the
    unshifted. The Darcy flux q = k i is unchanged: within 1 % of k i with and without (measured 1.000
    and 1.001). On the regular lattice (grad C = 0 in a full support) the shift moves nothing: positions
    agree with the unshifted run to 1e-4 dx."""
    d0, q0, _, _ = _run(0.0, 0.15)
    d1, q1, _, _ = _run(10.0, 0.15)
    assert d0 > 0.08  # the disorder stays without shifting
    assert d1 < 0.3 * d0, (d1, d0)
    assert abs(q0 - 1.0) < 0.01 and abs(q1 - 1.0) < 0.01, (q0, q1)
    _, _, xa, dx = _run(0.0, 0.0, 0.01)
    _, _, xb, _ = _run(10.0, 0.0, 0.01)
    dxy = xa[:, :2] - xb[:, :2]
    dxy -= np.round(dxy / L) * L
    assert np.abs(dxy).max() < 1e-4 * dx


def test_shifting_needs_soil():
    """Refused without soil, by the scene check and on the API path (ModelBuilder) alike; a
    negative coefficient names the field and its range."""
    from warpsph.builder import ModelBuilder
    from warpsph.config import MaterialWater

    sc = warpsph.builtin_scene("hydrostatic")
    sc.water.pore_shifting = 2.0
    with pytest.raises(ConfigError, match="water.pore_shifting = 2.0.*no \\[soil\\]"):
        rechecked(sc)
    b = ModelBuilder(2, 0.01, (0, 0), (0.1, 0.1), gravity=(0.0, -9.81))
    b.add_water(MaterialWater(sound_speed=10.0, pore_shifting=2.0))
    b.add_block("water", (0, 0), (0.1, 0.05))
    with pytest.raises(ConfigError, match="water.pore_shifting = 2.0.*no soil"):
        b.finalize("cpu")
    sc.water.pore_shifting = -1.0
    with pytest.raises(ConfigError, match="pore_shifting.*-1"):
        rechecked(sc)


def test_shifting_is_on_with_soil_and_off_without_by_default():
    """Unset, water.pore_shifting resolves to A = 2 in a scene with soil and no air (the solver shifts
    the pore water and holds its buffer), and to 0 with air in the pores (air-escape) or without soil
    (no buffer, no shift launched); an explicit value is kept, 0 included."""
    from warpsph.config import PORE_SHIFTING_DEFAULT

    def water_solver(name, shifting=None):
        sc = warpsph.builtin_scene(name)
        if shifting is not None:
            sc.water.pore_shifting = shifting
        sim = Simulation(rechecked(sc), "cpu")
        return sim, next(s for s in sim.solver.layers if s.name == "water")

    assert PORE_SHIFTING_DEFAULT == 2.0
    sim, w = water_solver("darcy-column")
    assert sim.model.layers["water"].material.pore_shifting == 2.0
    assert w.shift_coef == 2.0 and w._shift is not None
    sim, w = water_solver("darcy-column", 0.0)
    assert w.shift_coef == 0.0 and w._shift is None
    sim, w = water_solver("air-escape")  # air shares the pores: off
    assert sim.model.layers["water"].material.pore_shifting == 0.0
    assert w.shift_coef == 0.0 and w._shift is None
    sim, w = water_solver("hydrostatic")
    assert sim.model.layers["water"].material.pore_shifting == 0.0
    assert w.shift_coef == 0.0 and w._shift is None


def _slab(shifting, t_end=0.03):
    """darcy-column with the pore water only in 0 < y < 0.04 m of the 0.06 m periodic box: a slab of
    pore water with a free surface at each face (2 dx of dry sand between it and its periodic image,
    more than the 2.6 dx support), driven along x at the Darcy speed (k = 1e-2: pore speed 2.7 cm/s)."""
    sc = warpsph.builtin_scene("darcy-column")
    sc.soil.permeability, sc.water.pore_shifting = 1e-2, shifting
    water = next(b for b in sc.block if b.layer == "water")
    water.hi = [0.1, 0.04]
    sim = Simulation(rechecked(sc), "cpu")
    y = sim.frame().layers["water"]["position"][:, 1]
    sim.advance_to(t_end)
    f = sim.frame().layers["water"]
    return np.ptp(y), np.ptp(f["position"][:, 1]), float(np.abs(f["velocity"][:, 0]).mean()), sc.solver.dx


def test_shifting_leaves_a_free_surface_of_pore_water_in_place():
    """At a free surface the support is cut and grad C is the surface's normal, so the plain shift
    pushes the surface rows outwards: per step A h |v| dt |grad C| ~ 10 x 0.027 m/s x 1e-4 s x 0.3 =
    8e-6 m (h |grad C| ~ 0.3 in a cut support), i.e. ~0.5 dx per face in the 300 steps here, so the
    slab would thicken by ~1 dx (measured with the taper removed, a probe: 3.6 dx). The taper by the
    kernel sum (C < 0.90: no shift) keeps the surface rows still: the slab's thickness must change by
    less than 0.1 dx, as without shifting. The flow
    itself must be running (mean |u| > 1 cm/s), or there would be nothing to shift."""
    h0, h_shift, u, dx = _slab(10.0)
    h0b, h_plain, _, _ = _slab(0.0)
    assert u > 0.01, u
    assert abs(h_plain - h0b) < 0.1 * dx, (h_plain, h0b)
    assert abs(h_shift - h0) < 0.1 * dx, (h_shift, h0, dx)
