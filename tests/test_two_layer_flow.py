"""Shear across a water-air interface: two-layer Poiseuille flow against its closed form
(analysis.two_layer_poiseuille). It checks the cross-phase viscous pairs of
kernels_interface.interface_force (Morris et al. 1997 form, harmonic-mean viscosity)."""

import numpy as np
import pytest

from warpsph.analysis import two_layer_poiseuille
from warpsph.builder import ModelBuilder
from warpsph.config import MaterialAir, MaterialWater, SolverConfig
from warpsph.geometry import lattice
from warpsph.solver import Solver

H, A, F, NU = 0.1, 0.04, 1.0, 0.01  # channel height and interface [m], body force [m/s^2], nu [m^2/s]
# (the interface off the mid-plane: at y = H/2 the one-fluid parabola has no shear there, and the
# closed form would not depend on the cross-phase viscosity at all)


def _channel(dx, rho_light, t_end=1.0):
    """Heavy (rho 1000) below y = A, light above, both nu = 0.01 (Hysing's case 1: density and
    viscosity ratios 10), periodic along x, no-slip plates; run to t_end (10 viscous times
    H^2/(pi^2 nu)); returns the relative L2 error of u_x against the closed form and u_max's."""
    c = 2.0  # 16 u_max; the light fluid's c for the same stiffness rho c^2/gamma
    b = ModelBuilder(2, dx, [0, 0], [0.1, H], gravity=(F, 0.0), periodic=[True, False])
    b.add_water(MaterialWater(density=1000.0, sound_speed=c, viscosity=NU, density_diffusion=0.1))
    b.add_air(MaterialAir(density=rho_light, sound_speed=c * np.sqrt(1000.0 * 1.4 / (7.0 * rho_light)),
                          viscosity=NU, density_diffusion=0.1))
    x = lattice([0, 0], [0.1, H], dx, 2)[:, :2]
    low = x[:, 1] < A
    b.add_particles("water", x[low])
    b.add_particles("air", x[~low])
    b.add_wall_box([0, 0], [0.1, H], slip="no-slip")
    model = b.finalize("cpu")
    solver = Solver(model, SolverConfig(dx=dx, gravity=[F, 0.0]))
    state = model.state()
    solver.initialize(state)
    solver.set_stop_time(state, t_end)
    while state.time_host() < t_end - 1e-12:
        solver.step(state, state)
    y = np.concatenate([state.layers[n].particle_position.numpy()[:, 1] for n in ("water", "air")])
    u = np.concatenate([state.layers[n].particle_velocity.numpy()[:, 0] for n in ("water", "air")])
    assert np.all(np.isfinite(u))
    exact = two_layer_poiseuille(y, H, A, F, 1000.0, 1000.0 * NU, rho_light, rho_light * NU)
    return float(np.sqrt(np.mean((u - exact) ** 2)) / np.abs(exact).max()), float(u.max() / exact.max())


def test_closed_form_satisfies_its_conditions():
    """The closed form itself: no-slip at both plates, u and mu u' continuous at the interface, and
    one fluid (equal rho and mu) gives the plane Poiseuille parabola f y (H - y)/(2 nu)."""
    mu1, mu2, r1, r2 = 10.0, 1.0, 1000.0, 100.0
    u = lambda y: two_layer_poiseuille(y, H, A, F, r1, mu1, r2, mu2)
    e = 1e-7
    assert abs(u(0.0)) < 1e-12 and abs(u(H)) < 1e-12
    assert abs(u(A - e) - u(A + e)) < 1e-5 * u(A)
    du1, du2 = (u(A - e) - u(A - 3 * e)) / (2 * e), (u(A + 3 * e) - u(A + e)) / (2 * e)
    assert abs(mu1 * du1 - mu2 * du2) < 1e-3 * abs(mu1 * du1)
    y = np.linspace(0, H, 11)
    assert np.allclose(two_layer_poiseuille(y, H, A, F, r1, mu1, r1, mu1), F * y * (H - y) / (2 * mu1 / r1))


def test_two_layer_poiseuille_at_density_ratio_10():
    """Density and viscosity ratios 10 (the light layer's mu is 1/10 of the heavy one's). Measured at
    t = 1 s: relative L2 error 2.25 % with 10 particle rows (dx = 1 cm), 0.54 % with 20 (second
    order); u_max within 2 % and 0.4 %. Bounds 3.5 % and 1 %, and the error must fall by more than
    half when dx halves; u_max within 1 % at 20 rows."""
    coarse, _ = _channel(0.01, 100.0)
    fine, peak = _channel(0.005, 100.0)
    print(f"two-layer Poiseuille, ratio 10: L2 {coarse:.4f} (10 rows), {fine:.4f} (20 rows); u_max ratio {peak:.4f}")
    assert coarse < 0.035 and fine < 0.01 and fine < 0.5 * coarse
    assert abs(peak - 1.0) < 0.01


def test_shear_is_carried_across_the_interface(monkeypatch):
    """The probe behind the bounds above: the same channel (10 rows) with the interface pairs'
    viscosity set to 0 (each layer slips on the other) misses the closed form by far more than 3.5 %."""
    from types import SimpleNamespace

    from warpsph.solver_interface import Interface

    forces = Interface.forces

    def without_viscosity(self, so):
        saved = [(lay, lay.params) for lay, _ in self.pairs]
        for lay, _ in saved:
            lay.params = SimpleNamespace(mu=0.0)  # Interface.forces reads only params.mu
        try:
            forces(self, so)
        finally:
            for lay, p in saved:
                lay.params = p

    monkeypatch.setattr(Interface, "forces", without_viscosity)
    err, _ = _channel(0.01, 100.0)
    print(f"without the cross-phase viscosity: L2 {err:.3f}")
    assert err > 0.1
