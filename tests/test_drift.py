"""The compensated drift (kernels_water.water_kick_drift): positions in float32 keep moves below an ulp.

At y = 0.2 m a float32 position has an ulp of 2^-26 = 1.49e-8 m. A particle creeping at
v with dt v below half of that never moves when x += dt v is rounded every step; with the
drift's remainder r (Kahan summation) the sum after N steps is N dt v to within one ulp of x.
"""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

import warpsph
from warpsph.simulation import Simulation


def _tank(device):
    """A coarse hydrostatic tank (only the kernel under test runs on it): the simulation, its water layer's
    solver and state."""
    sc = warpsph.builtin_scene("hydrostatic")
    sc.solver.dx = 0.1
    sim = Simulation(sc, device)
    lay = sim.solver.layers[0]
    return sim, lay, sim.state.layers[lay.name]


def _creep(device, v, steps):
    sim, lay, ls = _tank(device)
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


def test_density_increments_below_half_an_ulp_are_not_lost(device):
    """The fluids' density update sums with the same compensation (kernels_water.water_density_update): at
    1000 kg/m^3 a float32 density has an ulp of 6.1e-5; a rate giving 0.1 ulp a step adds nothing when
    rho += dt drho/dt is rounded every step, while the compensated sum after N steps is N dt drho/dt to
    within one ulp of rho (and rho + r to far below). The floor clears the remainder."""
    sim, lay, ls = _tank(device)
    rho0 = np.full(ls.particle_density.shape, 1000.0, np.float32)
    ls.particle_density.assign(rho0)
    ulp = float(np.spacing(np.float32(1000.0)))  # 6.1e-5 kg/m^3
    dt = 2.5e-5
    rate = 0.1 * ulp / dt  # 0.1 ulp a step
    ls.particle_density_rate.fill_(rate)
    sim.state.dt.fill_(dt)
    steps = 500
    for _ in range(steps):
        lay.density_update(sim.state, sim.state.dt)
    rho = ls.particle_density.numpy().astype(np.float64)
    r = ls.particle_density_residual.numpy().astype(np.float64)
    want = 1000.0 + steps * float(np.float32(dt)) * float(np.float32(rate))  # 50 ulp above 1000
    assert np.all(np.abs(rho - want) <= ulp)  # moved with the rate, not frozen
    assert np.all(np.abs(rho + r - want) < 1e-3 * ulp)
    plain = np.float32(1000.0)  # what the uncompensated sum gives: nothing (the test's reason)
    for _ in range(steps):
        plain = np.float32(plain + np.float32(np.float32(dt) * np.float32(rate)))
    assert plain == np.float32(1000.0)
    # the floor (rho_floor rho0 n) clears the remainder
    ls.particle_density_rate.fill_(-1.0e9)
    lay.density_update(sim.state, sim.state.dt)
    assert np.all(ls.particle_density_residual.numpy() == 0.0)
    assert np.all(ls.particle_density.numpy() > 0.0)


def test_shifts_below_half_an_ulp_are_not_lost(device):
    """The pore-water shift (kernels_coupling.apply_shift) sums into the drift's remainder: a shift of 0.01-0.05
    ulp a step moves the float32 position with the sum of the shifts (within one ulp; with the remainder far
    below), where x += dr rounded every step never moves; a drift at rest afterwards keeps x + r."""
    from warpsph import kernels_coupling as kcp

    sim, lay, ls = _tank(device)
    x0 = ls.particle_position.numpy().copy()
    dr = np.array([2.0e-10, -7.0e-10, 0.0], np.float32)  # 0.013 and 0.047 ulp at 0.2 m
    shift = wp.array(np.tile(dr, (len(x0), 1)), dtype=wp.vec3, device=device)
    steps = 3000
    for _ in range(steps):
        wp.launch(kcp.apply_shift, dim=len(x0), device=device, inputs=[sim.model.space, lay.guards, shift],
                  outputs=[ls.particle_position, ls.particle_position_residual])
    x = ls.particle_position.numpy()
    r = ls.particle_position_residual.numpy()
    want = steps * dr[:2].astype(np.float64)  # 6e-7 and -2.1e-6 m
    ulp = np.spacing(np.abs(x0[:, :2]).astype(np.float32)).astype(np.float64)
    moved = x[:, :2].astype(np.float64) - x0[:, :2] + r[:, :2]
    assert np.all(np.abs(moved - want) < 1e-3 * ulp + 1e-15)
    assert np.all(np.abs(x[:, :2] - x0[:, :2] - want) <= ulp)
    plain = x0[:, :2].copy()  # the uncompensated sum: no move where dr < ulp/2 (the test's reason)
    for _ in range(50):
        plain = (plain + dr[:2]).astype(np.float32)
    low = np.abs(x0[:, 1]) >= 0.125
    assert np.array_equal(plain[low, 1], x0[low, 1])
    ls.particle_velocity.zero_()  # the next drift carries the remainder on: x + r is kept
    ls.particle_acceleration.zero_()
    sim.state.dt.fill_(2.5e-5)
    lay.kick_drift(sim.state, sim.state)
    x2, r2 = ls.particle_position.numpy(), ls.particle_position_residual.numpy()
    assert np.all(np.abs(x2[:, :2].astype(np.float64) + r2[:, :2] - x[:, :2] - r[:, :2]) < 1e-3 * ulp + 1e-15)


def test_a_shift_across_a_wall_face_is_cancelled_with_its_remainder_kept(device):
    """apply_shift's guard: a shift that would carry a particle through the tank's floor (a box face) leaves its
    position and its remainder as they were; the same shift upwards moves it."""
    from warpsph import kernels_coupling as kcp

    sim, lay, ls = _tank(device)
    x0 = ls.particle_position.numpy().copy()
    low = int(np.argmin(x0[:, 1]))  # the lowest water particle: its floor is y = 0
    r0 = np.zeros_like(x0)
    r0[:, 1] = 1e-9
    ls.particle_position_residual.assign(r0)
    dr = np.zeros_like(x0)
    dr[low, 1] = -(x0[low, 1] + 0.01)  # to 1 cm below the floor
    up = low - 1 if low else low + 1  # another particle, shifted up by 1 cm
    dr[up, 1] = 0.01
    wp.launch(kcp.apply_shift, dim=len(x0), device=device,
              inputs=[sim.model.space, lay.guards, wp.array(dr, dtype=wp.vec3, device=device)],
              outputs=[ls.particle_position, ls.particle_position_residual])
    x, r = ls.particle_position.numpy(), ls.particle_position_residual.numpy()
    assert np.array_equal(x[low], x0[low]) and np.array_equal(r[low], r0[low])
    assert x[up, 1] + r[up, 1] == pytest.approx(x0[up, 1] + 0.01 + 1e-9, abs=1e-7)
