"""The compensated drift (kernels_water.water_kick_drift): positions in float32 keep moves below an ulp.

At y = 0.2 m a float32 position has an ulp of 2^-26 = 1.49e-8 m. A particle creeping at
v with dt v below half of that never moves when x += dt v is rounded every step; with the
drift's remainder r (Kahan summation) the sum after N steps is N dt v to within one ulp of x.
"""

from __future__ import annotations

import numpy as np
import warp as wp

import warpsph
from warpsph.simulation import Simulation


def _creep(device, v, steps):
    sc = warpsph.builtin_scene("hydrostatic")
    sc.solver.dx = 0.1  # a coarse tank: only the drift kernel runs here
    sim = Simulation(sc, device)
    lay = sim.solver.layers[0]
    ls = sim.state.layers[lay.name]
    x0 = ls.particle_position.numpy().copy()
    ls.particle_velocity.assign(np.tile(np.array(v, np.float32), (len(x0), 1)))
    ls.particle_acceleration.zero_()
    sim.state.dt.fill_(2.5e-5)
    for _ in range(steps):
        lay.kick_drift(sim.state, sim.state)
    x = ls.particle_position.numpy()
    r = ls.particle_position_residual.numpy()
    return x0, x, r


def test_creep_below_half_an_ulp_is_not_lost(device):
    v = (3.0e-5, -1.0e-4, 0.0)  # dt v = 7.5e-10 and 2.5e-9 m: 0.05 and 0.17 ulp at 0.2 m
    steps = 2000
    x0, x, r = _creep(device, v, steps)
    want = steps * 2.5e-5 * np.array(v[:2], np.float64)  # 1.5e-6 m and 5e-6 m
    moved = x[:, :2].astype(np.float64) - x0[:, :2] + r[:, :2]
    ulp = np.spacing(np.abs(x0[:, :2]).astype(np.float32)).astype(np.float64)
    # the remainder holds what the float32 position cannot; the sum is exact to a few ulp of the
    # remainder itself (|r| < ulp/2 of x, its own ulp ~ 1e-7 of that), i.e. far below one ulp of x
    assert np.all(np.abs(moved - want) < 1e-3 * ulp + 1e-15)
    # the position alone is within one ulp of the true path (not frozen)
    assert np.all(np.abs(x[:, :2] - x0[:, :2] - want) <= ulp)
    # what the uncompensated sum gives: no move at all (the test's reason)
    plain = x0[:, :2].copy()
    step = (np.float32(2.5e-5) * np.array(v[:2], np.float32)).astype(np.float32)
    for _ in range(50):
        plain = (plain + step).astype(np.float32)
    low = np.abs(x0[:, :2]) >= 0.125  # ulp >= 1.49e-8 there: both components below half of it
    assert np.array_equal(plain[low[:, 1], 1], x0[low[:, 1], 1])
