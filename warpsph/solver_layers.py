"""Per-layer drivers: each launches its phase's kernels and owns its neighbour grid.

``LayerSolver`` holds what every phase shares (grid, reorder, drift, kick,
the wall struct); ``WaterLayerSolver`` and ``SoilLayerSolver`` add the passes
of their phase. ``warpsph.solver.Solver`` calls them in the order of the method.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from . import kernels_common as kc
from . import kernels_coupling as kcp
from . import kernels_soil as ks
from . import kernels_water as kw
from .builder import VARIABLE_H_LIMIT
from .config import PORE_PRESSURE_GRADIENTS, MaterialSoil, SolverConfig
from .kernels_constitutive import LAW_DRUCKER_PRAGER, LAW_ELASTIC, SoilLaw, drucker_prager_constants
from .kernels_space import Walls
from .model import PHASE_SOIL, PHASE_WATER, Model, State
from .neighbors import GridDescriptorGuard
from .smoothing import kernel_w_np

_GATHER = {wp.vec3: kc.gather_vec3, wp.float32: kc.gather_float, wp.int32: kc.gather_int, wp.mat33: kc.gather_mat33}


class LayerSolver:
    """Shared machinery of one layer: grid, drift, kick, reorder, walls as this layer sees them."""

    def __init__(self, model: Model, name: str, config: SolverConfig, stats_offset: int):
        self.model = model
        self.name = name
        self.layer = model.layers[name]
        self.config = config
        self.stats_offset = stats_offset
        self.wm = model.walls_of(name)  # the walls, plates and drift guards this layer sees
        self.plates = model.plates_of(name)
        self.guards = model.guards_of(name)
        self.grid = wp.HashGrid(*model.grid_dims, device=model.device)
        self.grid.reserve(self.layer.count)
        self.grid_guard = GridDescriptorGuard(self.grid, model.device)  # for CUDA graph capture
        n = self.layer.count
        self._scratch = {t: wp.empty(n, dtype=t, device=model.device) for t in _GATHER}
        self._perm = wp.empty(n, dtype=wp.int32, device=model.device)
        self._no_stress = wp.empty(0, dtype=wp.mat33, device=model.device)  # fluids: no ghost stress
        self._no_float = wp.empty(0, dtype=float, device=model.device)  # soil: no wall porosity

    def walls(self, ls) -> Walls:
        wm = self.wm
        w = Walls()
        w.grid = wm.grid.id if wm.grid is not None else 0
        w.count = wm.count
        w.volume = wm.volume
        w.position, w.normal, w.side, w.slip, w.velocity = wm.position, wm.normal, wm.side, wm.slip, wm.velocity
        w.pressure, w.ghost_velocity, w.density = ls.wall_pressure, ls.wall_velocity, ls.wall_density
        w.stress = ls.wall_stress if ls.wall_stress is not None else self._no_stress
        w.porosity = ls.wall_porosity if ls.wall_porosity is not None else self._no_float
        w.near = wm.near
        w.near_origin = wp.vec3(*wm.near_origin)
        w.near_dims = wp.vec3i(*wm.near_dims)
        w.near_cell = wm.near_cell
        return w

    def kick_drift(self, si: State, so: State):
        """v^(n+1/2) = v^n + dt/2 a^n; x^(n+1) = x^n + dt v^(n+1/2) (with the wall-face guard)."""
        a, b = si.layers[self.name], so.layers[self.name]
        m = self.model
        wp.launch(kw.water_kick_drift, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.guards, si.dt, a.particle_position, a.particle_velocity,
                          a.particle_acceleration, a.particle_position_residual],
                  outputs=[b.particle_position, b.particle_velocity, b.particle_position_residual])

    def build_grid(self, so: State):
        self.grid.build(so.layers[self.name].particle_position, self.model.space.radius)
        self.grid_guard.restore()  # a captured build writes a shared host descriptor (GridDescriptorGuard)

    def guard_grid(self) -> bool:
        """Keep this layer's grid descriptor for graph capture (after a direct build; CUDA only)."""
        return self.grid_guard.save(self.model.grid_dims, self.layer.count, self.model.space.radius)

    def kick(self, so: State, stats: wp.array, dt: wp.array):
        """v^(n+1) = v^(n+1/2) + dt/2 a^(n+1); max |v|, |a| and the guard flag into stats."""
        b = so.layers[self.name]
        wp.launch(kw.water_kick, dim=self.layer.count, device=self.model.device, block_dim=self.model.block_dim,
                  inputs=[self.model.space, dt, b.particle_position, b.particle_velocity, b.particle_acceleration,
                          b.particle_density, self.stats_offset],
                  outputs=[b.particle_velocity, stats])

    def reorder(self, state: State):
        """Sort the layer's particle arrays by grid cell (keeps array identities)."""
        ls = state.layers[self.name]
        self.build_grid(state)
        dev = self.model.device
        wp.launch(kc.grid_permutation, dim=self.layer.count, inputs=[self.grid.id], outputs=[self._perm],
                  device=dev, block_dim=self.model.block_dim)
        for arr in ls.arrays().values():
            tmp = self._scratch[arr.dtype]
            wp.launch(_GATHER[arr.dtype], dim=self.layer.count, inputs=[self._perm, arr], outputs=[tmp],
                      device=dev, block_dim=self.model.block_dim)
            wp.copy(arr, tmp)

    def time_step_limits(self) -> list[float]:
        """[cfl h, wave speed, viscous limit (0 = none), force_number^2 h] for advance_time."""
        raise NotImplementedError


class WaterLayerSolver(LayerSolver):
    """Water: continuity (or summation), Tait EOS, Adami ghosts, momentum (kernels_water)."""

    def __init__(self, model: Model, name: str, config: SolverConfig, stats_offset: int):
        super().__init__(model, name, config, stats_offset)
        mat = self.layer.material
        h0 = self.layer.smoothing_length
        p = kw.WaterParams()
        p.rho0 = mat.density
        p.c0 = mat.sound_speed
        p.gamma = mat.gamma
        p.b = mat.density * mat.sound_speed**2 / mat.gamma
        p.mass = self.layer.particle_mass
        p.mu = mat.density * mat.viscosity
        p.alpha = mat.artificial_viscosity
        p.delta = mat.density_diffusion
        p.gravity = wp.vec3(*model.gravity)
        p.h0 = h0
        p.h_factor = model.h_factor
        p.h_max = VARIABLE_H_LIMIT * h0
        p.variable_h = int(config.variable_h)
        form = getattr(mat, "pore_pressure_gradient", "symmetric")  # the air has none
        p.difference_form = PORE_PRESSURE_GRADIENTS.index(form)
        p.rho_floor = float(getattr(mat, "density_floor", 0.0))  # the air has none
        self.params = p
        with_soil = any(lm.phase == PHASE_SOIL for lm in model.layers.values())
        self.shift_coef = float(getattr(mat, "pore_shifting", 0.0) or 0.0) if with_soil else 0.0
        self._shift = wp.zeros(self.layer.count, dtype=wp.vec3, device=model.device) if self.shift_coef > 0 else None

    def shift(self, so: State, dt: wp.array):
        """Pore-water shifting (water.pore_shifting > 0): the shifts from the positions the grid was
        just built at, then applied (two passes, so no particle reads a moved neighbour)."""
        if self._shift is None:
            return
        b, m = so.layers[self.name], self.model
        wp.launch(kcp.pore_water_shift, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.plates, self.walls(b), self.grid.id, self.shift_coef, m.dx, dt,
                          b.particle_position, b.particle_velocity, b.particle_density, b.particle_h,
                          b.particle_mass, b.particle_porosity],
                  outputs=[self._shift])
        wp.launch(kcp.apply_shift, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.guards, self._shift], outputs=[b.particle_position, b.particle_position_residual])

    def time_step_limits(self) -> list[float]:
        mat = self.layer.material
        h = self.layer.smoothing_length
        c = self.config
        visc = c.viscous_number * h * h / mat.viscosity if mat.viscosity > 0 else 0.0
        return [c.cfl * h, mat.sound_speed, visc, c.force_number**2 * h]

    def density(self, so: State, dt: wp.array):
        """rho^(n+1) by continuity (rate pass + update) or by summation; p = EOS(rho)."""
        b = so.layers[self.name]
        m = self.model
        if self.config.density == "summation":
            wp.launch(kw.water_density_summation, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                      inputs=[m.space, self.plates, self.params, self.grid.id, self.walls(b), b.particle_position,
                              b.particle_h, b.particle_mass, b.particle_porosity],
                      outputs=[b.particle_density, b.particle_pressure, b.particle_h])
            return
        self.density_rate(so)
        self.density_update(so, dt)

    def density_rate(self, so: State):
        """drho/dt by continuity (eq. 4) into particle_density_rate (after the renormalised
        density gradient, where the diffusion uses it)."""
        b = so.layers[self.name]
        m = self.model
        if b.density_grad.shape[0] > 0:
            wp.launch(kw.water_density_gradient, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                      inputs=[m.space, self.plates, self.params, self.grid.id, b.particle_position,
                              b.particle_density, b.particle_h, b.particle_mass, b.particle_porosity],
                      outputs=[b.density_grad])
        wp.launch(kw.water_continuity, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.plates, self.params, self.grid.id, self.walls(b), b.particle_position,
                          b.particle_velocity, b.particle_density, b.particle_h, b.particle_mass,
                          b.particle_porosity, b.density_grad],
                  outputs=[b.particle_density_rate])

    def density_update(self, so: State, dt: wp.array):
        """rho^(n+1) = rho^n + dt drho/dt; p = EOS(rho/n)."""
        b = so.layers[self.name]
        m = self.model
        wp.launch(kw.water_density_update, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.params, dt, b.particle_density, b.particle_density_rate, b.particle_mass,
                          b.particle_porosity, b.particle_density_residual],
                  outputs=[b.particle_density, b.particle_pressure, b.particle_h])

    def wall_ghosts(self, so: State):
        m = self.model
        wm = self.wm
        if wm.count == 0:
            return
        b = so.layers[self.name]
        wp.launch(kw.water_wall_ghosts, dim=wm.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.plates, self.params, self.grid.id, wm.position, wm.normal, wm.side, wm.slip,
                          wm.velocity, b.particle_position, b.particle_velocity, b.particle_density,
                          b.particle_pressure, b.particle_h, b.particle_porosity, b.wall_porosity],
                  outputs=[b.wall_pressure, b.wall_velocity, b.wall_density])

    def momentum(self, so: State):
        b = so.layers[self.name]
        m = self.model
        kernel = kw.water_momentum_soil if b.pore_grad.shape[0] > 0 else kw.water_momentum
        wp.launch(kernel, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.plates, self.params, self.grid.id, self.walls(b), b.particle_position,
                          b.particle_velocity, b.particle_density, b.particle_pressure, b.particle_h,
                          b.particle_mass, b.particle_porosity],
                  outputs=[b.particle_acceleration, b.pore_grad])


def soil_law(mat: MaterialSoil) -> SoilLaw:
    """The constitutive constants of a soil material (host side)."""
    law = SoilLaw()
    law.law = LAW_DRUCKER_PRAGER if mat.law == "drucker-prager" else LAW_ELASTIC
    law.bulk = mat.bulk_modulus
    law.shear = mat.shear_modulus
    law.alpha_phi, law.k_c, law.alpha_psi = drucker_prager_constants(mat.cohesion, mat.friction_angle,
                                                                     mat.dilatancy_angle)
    law.tension_cutoff = int(mat.tension_cutoff)
    return law


def buoyant_fraction(model: Model, mat: MaterialSoil) -> float:
    """gamma'/gamma of the soil: 1 - (1 - n0) rho_w/rho_s0 in a scene with water (the soil
    is taken saturated, its stress effective), else 1."""
    waters = [lm for lm in model.layers.values() if lm.phase == PHASE_WATER]
    if not waters:
        return 1.0
    return mat.buoyant_fraction(waters[0].material.density)


class SoilLayerSolver(LayerSolver):
    """Soil: velocity gradient + stress update, ghost stress, momentum (kernels_soil)."""

    ART_STRESS_N = 4.0  # exponent n of f_ab^n (Gray, Monaghan & Swift 2001: n = 4 with epsilon = 0.3)

    def __init__(self, model: Model, name: str, config: SolverConfig, stats_offset: int):
        super().__init__(model, name, config, stats_offset)
        mat: MaterialSoil = self.layer.material
        h0 = self.layer.smoothing_length
        p = ks.SoilParams()
        p.rho0 = mat.particle_density
        p.mass = self.layer.particle_mass
        p.c0 = mat.wave_speed
        p.alpha = mat.artificial_viscosity
        p.art_eps = mat.artificial_stress
        p.art_n = self.ART_STRESS_N
        p.inv_w_dx = 1.0 / float(kernel_w_np(model.kernel, model.dx, h0, model.dim))
        p.damping = mat.damping * np.sqrt(mat.youngs_modulus / (mat.particle_density * h0 * h0))
        p.diffusion = mat.stress_diffusion
        g = np.asarray(model.gravity, float)
        P = np.outer(g, g) / (g @ g) if np.any(g) else np.zeros((3, 3))
        k0 = mat.poisson_ratio / (1.0 - mat.poisson_ratio)
        p.k0_tensor = wp.mat33(*(P + k0 * (np.eye(3) - P)).ravel().tolist())
        p.gravity = wp.vec3(*model.gravity)
        p.geo_gravity = wp.vec3(*(buoyant_fraction(model, mat) * np.asarray(model.gravity)))
        p.h0 = h0
        p.law = soil_law(mat)
        self.params = p
        self.damping_on = wp.array([1.0 if mat.damping > 0 else 0.0], dtype=float, device=model.device)

    @property
    def rigid(self) -> bool:
        """law = "rigid": the particles stay where they are (porosity and drag only)."""
        return self.layer.material.law == "rigid"

    def time_step_limits(self) -> list[float]:
        h = self.layer.smoothing_length
        c = self.config
        if self.rigid:
            return [1.0e30, 1.0, 0.0, 1.0]  # sets no limit
        return [c.cfl * h, self.layer.material.wave_speed, 0.0, c.force_number**2 * h]

    def kick_drift(self, si: State, so: State):
        if not self.rigid:
            super().kick_drift(si, so)
        elif so is not si:
            a, b = si.layers[self.name], so.layers[self.name]
            wp.copy(b.particle_position, a.particle_position)
            wp.copy(b.particle_velocity, a.particle_velocity)
            wp.copy(b.particle_position_residual, a.particle_position_residual)

    def kick(self, so: State, stats: wp.array, dt: wp.array):
        if not self.rigid:
            super().kick(so, stats, dt)

    def set_damping(self, on: bool):
        """Switch the local damping (geostatic stage) on or off; outside any captured graph."""
        self.damping_on.fill_(1.0 if on and self.layer.material.damping > 0 else 0.0)

    def density(self, so: State, dt: wp.array):
        """sigma^(n+1), plastic strain and drho/dt in one pass, then rho^(n+1)."""
        if self.rigid:
            return
        b = so.layers[self.name]
        m = self.model
        wp.launch(ks.soil_rates_and_stress, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.plates, self.params, self.grid.id, self.walls(b), dt, b.particle_position,
                          b.particle_velocity, b.particle_density, b.particle_h, b.particle_stress,
                          b.particle_plastic_strain, b.particle_stress_diffusion],
                  outputs=[b.particle_density_rate, b.particle_stress, b.particle_plastic_strain,
                           b.particle_art_stress])
        wp.launch(ks.soil_density_update, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[dt, b.particle_density, b.particle_density_rate], outputs=[b.particle_density])

    def wall_ghosts(self, so: State):
        m = self.model
        wm = self.wm
        if wm.count == 0 or self.rigid:
            return
        b = so.layers[self.name]
        wp.launch(ks.soil_wall_ghosts, dim=wm.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.plates, self.params, self.grid.id, wm.position, wm.normal, wm.mirror, wm.side,
                          wm.slip,
                          wm.velocity, b.particle_position, b.particle_velocity, b.particle_density, b.particle_h,
                          b.particle_stress],
                  outputs=[b.wall_stress, b.wall_velocity, b.wall_density])

    def momentum(self, so: State):
        if self.rigid:
            return
        b = so.layers[self.name]
        m = self.model
        grads = (b.particle_stress_grad_x, b.particle_stress_grad_y, b.particle_stress_grad_z)
        if self.params.diffusion > 0.0:  # the pass reads last step's gradients and writes this step's
            for prev, cur in zip(b.stress_grad_prev[:m.dim], grads[:m.dim]):  # (z unused in 2-D)
                wp.copy(prev, cur)
        if self.params.diffusion > 0.0:
            kernel = ks.soil_momentum_3d if m.dim == 3 else ks.soil_momentum
        else:  # no stress diffusion: the variant without its sums (fewer registers on a GPU)
            kernel = ks.soil_momentum_3d_plain if m.dim == 3 else ks.soil_momentum_plain
        wp.launch(kernel, dim=self.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.plates, self.params, self.grid.id, self.walls(b), self.damping_on,
                          b.particle_position, b.particle_velocity, b.particle_density, b.particle_h,
                          b.particle_stress, b.particle_art_stress, *b.stress_grad_prev],
                  outputs=[b.particle_acceleration, b.particle_stress_diffusion, *grads])
