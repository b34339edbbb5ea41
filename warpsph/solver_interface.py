"""Driver of the water-air interface passes (kernels_interface; docs/THEORY.md section 11).

The solver calls :meth:`Interface.rates` after both fluids' continuity rates and before their
density updates (with surface tension it also writes the colour gradients), and
:meth:`Interface.forces` after both fluids' momentum passes. Each pass runs both ways: the
water's particles sum over the air, the air's over the water.
"""

from __future__ import annotations

import warp as wp

from . import kernels_interface as ki
from .model import Model, State


class Interface:
    """Couples two fluid layers (water and air) across their interface.

    Args:
        model: the model.
        water, air: the two fluid layers' solvers (``WaterLayerSolver``); the air's material
            holds the surface tension.
    """

    def __init__(self, model: Model, water, air):
        self.model = model
        self.pairs = ((water, air), (air, water))
        self.plates = water.plates  # one plate set both ways, so that the pairs stay antisymmetric
        self.sigma = float(getattr(air.layer.material, "surface_tension", 0.0))
        # colour gradients (c = 0 water, 1 air), per step scratch: only with surface tension
        count = lambda lay: lay.layer.count if self.sigma > 0.0 else 0
        self.normals = {lay.name: wp.zeros(count(lay), dtype=wp.vec3, device=model.device) for lay in (water, air)}
        self.jump = {water.name: 1.0, air.name: -1.0}

    def rates(self, so: State):
        """drho/dt of each fluid += the other fluid's part (in place, before the density update);
        with surface tension the same pass writes each fluid's colour gradient."""
        m = self.model
        for a, b in self.pairs:
            la, lb = so.layers[a.name], so.layers[b.name]
            wp.launch(ki.interface_rate, dim=a.layer.count, device=m.device, block_dim=m.block_dim,
                      inputs=[m.space, self.plates, a.grid.id, la.particle_position, la.particle_velocity,
                              la.particle_density, la.particle_h, b.grid.id, lb.particle_position,
                              lb.particle_velocity, lb.particle_density, lb.particle_h, lb.particle_mass,
                              self.jump[a.name]],
                      outputs=[la.particle_density_rate, self.normals[a.name]])

    def forces(self, so: State):
        """Each fluid's acceleration += the other fluid's pressure and viscous force and, with
        surface tension, the continuum surface force (in place); in soil each fluid's
        pore-pressure gradient += the other's part (before the coupling reads it)."""
        m = self.model
        for a, b in self.pairs:
            la, lb = so.layers[a.name], so.layers[b.name]
            wp.launch(ki.interface_force, dim=a.layer.count, device=m.device, block_dim=m.block_dim,
                      inputs=[m.space, self.plates, a.grid.id, la.particle_position, la.particle_velocity,
                              la.particle_density, la.particle_pressure, la.particle_h, a.params.mu,
                              b.grid.id, lb.particle_position, lb.particle_velocity, lb.particle_density,
                              lb.particle_pressure, lb.particle_h, lb.particle_mass, b.params.mu,
                              la.particle_porosity, lb.particle_porosity],
                      outputs=[la.particle_acceleration, la.pore_grad])
        if self.sigma > 0.0:
            for a, b in self.pairs:
                la, lb = so.layers[a.name], so.layers[b.name]
                wp.launch(ki.surface_tension, dim=a.layer.count, device=m.device, block_dim=m.block_dim,
                          inputs=[m.space, self.plates, self.sigma, a.grid.id, la.particle_position,
                                  la.particle_density,
                                  la.particle_h, la.particle_mass, self.normals[a.name], b.grid.id,
                                  lb.particle_position, lb.particle_density, lb.particle_h, lb.particle_mass,
                                  self.normals[b.name]],
                          outputs=[la.particle_acceleration])
