"""Driver of the soil-fluid coupling passes (kernels_coupling; METHOD.md section 4).

One :class:`Coupling` per pore fluid: water, and air where the scene has it (the same
passes with the air's density and conductivity k_a, docs/THEORY.md section 12).
Cross-layer sums are blocked by the plates the fluid sees (a soil-only screen lets
the water below it push on the soil above it, as the water's own sums do).

The solver calls :meth:`Coupling.porosity` after the neighbour grids are built
(the fluid's pore pressure needs n), and :meth:`Coupling.forces` after both
layers' momentum passes (the implicit drag needs their accelerations).
"""

from __future__ import annotations

import warp as wp

from . import kernels_coupling as kcp
from .config import MaterialAir
from .model import Model, State
from .params import ConfigError

WATER_KINEMATIC_VISCOSITY = 1.0e-6
"""nu_w [m^2/s] in the definition of the soil's hydraulic conductivity k (water at 20 C):
the intrinsic permeability is kappa = k nu_w/g."""


def fluid_conductivity(soil_k: float, fluid) -> float:
    """The soil's conductivity [m/s] for a pore fluid: k for water; for air
    k_a = kappa rho_a g/mu_a = k nu_w/nu_a (METHOD.md section 4, kappa = k mu_w/(rho_w g)),
    with nu_w = WATER_KINEMATIC_VISCOSITY and nu_a the air's kinematic viscosity (e.g.
    1.5e-5 m^2/s: k_a = k/15)."""
    if isinstance(fluid, MaterialAir):
        if fluid.viscosity <= 0.0:
            raise ConfigError(f"air.viscosity = {fluid.viscosity}: must be > 0 [m^2/s] with soil (the air's "
                              "conductivity in the pores is k nu_w/nu_a)")
        return soil_k * WATER_KINEMATIC_VISCOSITY / fluid.viscosity
    return soil_k


class Coupling:
    """Couples one pore-fluid layer (water or air) with one soil layer.

    Args:
        model: the model.
        water, soil: the two layers' solvers (``WaterLayerSolver`` for the fluid, water or
            air, and ``SoilLayerSolver``). ``water`` names the pore fluid whatever it is.
    """

    N_MIN = 0.05  # floor on the porosity at a fluid particle

    def __init__(self, model: Model, water, soil):
        self.model = model
        self.water = water
        self.soil = soil
        mat = soil.layer.material
        n0 = mat.porosity
        rho_s0 = mat.particle_density
        cp = kcp.CouplingParams()
        cp.solid_volume = (1.0 - n0) * soil.layer.particle_mass / rho_s0
        cp.soil_mass = soil.layer.particle_mass
        cp.rho_w = water.layer.material.density
        cp.rho_g = rho_s0 / (1.0 - n0)
        cp.k = fluid_conductivity(mat.permeability, water.layer.material)
        cp.g = kcp.G_STANDARD
        cp.rigid = int(mat.law == "rigid")
        cp.n_min = self.N_MIN
        cp.h0 = soil.layer.smoothing_length
        self.params = cp

    def porosity(self, so: State):
        """n_w at the walls, then n at the water particles."""
        m = self.model
        w, s = so.layers[self.water.name], so.layers[self.soil.name]
        ww = self.water.wm  # porosity at the walls the water sees
        if ww.count:
            wp.launch(kcp.soil_wall_porosity, dim=ww.count, device=m.device, block_dim=m.block_dim,
                      inputs=[m.space, self.water.plates, self.params, self.soil.grid.id, ww.position, ww.side,
                              s.particle_position, s.particle_density, s.particle_h],
                      outputs=[w.wall_porosity])
        wp.launch(kcp.water_porosity, dim=self.water.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.water.plates, self.params, self.water.grid.id, self.soil.grid.id,
                          self.water.walls(w),
                          w.particle_position, w.particle_h, s.particle_position, s.particle_density, s.particle_h],
                  outputs=[w.particle_porosity, w.drag_weight])

    def apply_initial_porosity(self, so: State):
        """Water particles in soil carry the pore water only: m = n m0, rho = n rho (once, at t = 0)."""
        w = so.layers[self.water.name]
        wp.launch(kcp.scale_by_porosity, dim=self.water.layer.count, device=self.model.device,
                  block_dim=self.model.block_dim, inputs=[w.particle_porosity],
                  outputs=[w.particle_mass, w.particle_density])

    def forces(self, so: State, dt: wp.array):
        """Buoyancy and drag on the soil, drag on the water (after both momentum passes)."""
        m = self.model
        w, s = so.layers[self.water.name], so.layers[self.soil.name]
        rigid = self.params.rigid != 0
        if not rigid:
            wp.launch(kcp.soil_coupling, dim=self.soil.layer.count, device=m.device, block_dim=m.block_dim,
                      inputs=[m.space, self.water.plates, self.params, self.soil.grid.id, self.water.grid.id,
                              self.water.walls(w), dt, s.particle_position, s.particle_velocity,
                              s.particle_density, s.particle_h, w.particle_position, w.particle_velocity,
                              w.particle_density, w.pore_grad, w.particle_h, w.particle_mass,
                              w.particle_porosity, w.drag_weight, w.particle_acceleration],
                      outputs=[s.particle_acceleration, s.particle_drag])
        wp.launch(kcp.water_drag, dim=self.water.layer.count, device=m.device, block_dim=m.block_dim,
                  inputs=[m.space, self.water.plates, self.params, self.water.grid.id, self.soil.grid.id,
                          self.water.walls(w),
                          dt, w.particle_position, w.particle_velocity, w.particle_h, w.particle_porosity,
                          w.drag_weight, s.particle_position, s.particle_velocity, s.particle_density, s.particle_h,
                          s.particle_acceleration],
                  outputs=[w.particle_acceleration])
        if not rigid:
            wp.launch(kcp.add_drag, dim=self.soil.layer.count, device=m.device, block_dim=m.block_dim,
                      inputs=[s.particle_drag], outputs=[s.particle_acceleration])
