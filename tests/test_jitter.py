"""Simulation.jitter: the start of one member of an ensemble (particles moved by a small random offset)."""

from __future__ import annotations

import numpy as np
import pytest

import warpsph
from warpsph.params import ConfigError
from warpsph.simulation import Simulation


def _sim():
    sc = warpsph.builtin_scene("submerged-soil")
    sc.solver.dx = 0.02  # a coarse tank: a few dozen particles per layer
    return Simulation(sc, "cpu")


def test_jitter_moves_one_layer_within_its_amplitude_reproducibly():
    a = 1e-4 * 0.02
    base = _sim().frame()
    one, two, other = _sim(), _sim(), _sim()
    one.jitter("soil", a, seed=3)
    two.jitter("soil", a, seed=3)
    other.jitter("soil", a, seed=4)
    f1, f2, f3 = one.frame(), two.frame(), other.frame()
    off = f1.layers["soil"]["position"].astype(np.float64) - base.layers["soil"]["position"]
    # float32 positions near 0.1 m have an ulp of 7.5e-9 m, 0.4 % of a: the offsets keep it to within that
    ulp = np.spacing(np.float32(0.2)).astype(np.float64)
    assert np.abs(off[:, :2]).max() <= a + ulp
    assert np.abs(off[:, :2]).max() > 0.8 * a  # uniform draws: the largest of ~100 is near a
    assert np.all(off[:, 2] == 0.0)  # 2-D: in the plane only
    # every particle moved (a zero draw has probability 0), and in both directions along each axis
    assert np.all(np.abs(off[:, :2]).max(axis=1) > 0.0)
    assert (off[:, :2] > 0).any(axis=0).all() and (off[:, :2] < 0).any(axis=0).all()
    np.testing.assert_array_equal(f1.layers["soil"]["position"], f2.layers["soil"]["position"])
    assert not np.array_equal(f1.layers["soil"]["position"], f3.layers["soil"]["position"])
    np.testing.assert_array_equal(f1.layers["water"]["position"], base.layers["water"]["position"])
    np.testing.assert_array_equal(f1.layers["soil"]["displacement"], 0.0)  # measured from the moved start


def test_jitter_refuses_bad_use():
    sim = _sim()
    with pytest.raises(ConfigError, match="amplitude"):
        sim.jitter("soil", 0.5 * 0.02)  # half the spacing: no longer a small perturbation
    with pytest.raises(ConfigError, match="amplitude"):
        sim.jitter("soil", -1e-6)
    with pytest.raises(ConfigError, match="'air' is not in this scene"):
        sim.jitter("air", 1e-6)
    sim.advance_to(1e-6)  # one step
    with pytest.raises(ConfigError, match="before the first step"):
        sim.jitter("soil", 1e-6)
