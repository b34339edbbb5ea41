"""The solver: one time step in the order of METHOD.md section 5.

``Solver.step(state_in, state_out)`` advances every layer by the time step held
on the device in ``state_in.dt`` (computed at the end of the previous step by
``advance_time``), with no allocation and no host round-trip, so that on CUDA a
step can be captured as a graph. ``state_out`` may be ``state_in``.

Time integration is kick-drift-kick leapfrog (velocity Verlet): one force
evaluation per step, second order for position-dependent forces and symplectic
at fixed dt; the rates are stored in the state and reused as the first half
kick of the next step.

Layer interactions (who sums over whom in each pass):

    pass            destination     sources
    --------------  --------------  ---------------------------
    wall ghosts     walls           water            (Adami 2012 extrapolation)
    forces          water           water, walls     (continuity + momentum)
"""

from __future__ import annotations

import numpy as np
import warp as wp

from . import kernels_common as kc
from . import kernels_water as kw
from .builder import VARIABLE_H_LIMIT
from .config import SolverConfig
from .model import Model, State
from .smoothing import SUPPORT


class WaterLayerSolver:
    """Launches the water kernels for one layer and owns its neighbour grid."""

    def __init__(self, model: Model, name: str, config: SolverConfig, stats_offset: int):
        self.model = model
        self.name = name
        self.layer = model.layers[name]
        self.config = config
        self.stats_offset = stats_offset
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
        self.params = p
        self.grid = wp.HashGrid(*model.grid_dims, device=model.device)
        self.grid.reserve(self.layer.count)
        n = self.layer.count
        self._scratch = {
            wp.vec3: wp.empty(n, dtype=wp.vec3, device=model.device),
            wp.float32: wp.empty(n, dtype=wp.float32, device=model.device),
            wp.int32: wp.empty(n, dtype=wp.int32, device=model.device),
        }
        self._perm = wp.empty(n, dtype=wp.int32, device=model.device)

    def time_step_limits(self) -> list[float]:
        """[cfl h, c0, viscous limit (0 = none), force_number^2 h] for advance_time."""
        mat = self.layer.material
        h = self.layer.smoothing_length
        c = self.config
        visc = c.viscous_number * h * h / mat.viscosity if mat.viscosity > 0 else 0.0
        return [c.cfl * h, mat.sound_speed, visc, c.force_number**2 * h]

    def walls(self, ls) -> kw.Walls:
        wm = self.model.walls
        w = kw.Walls()
        w.grid = wm.grid.id if wm.grid is not None else 0
        w.count = wm.count
        w.volume = wm.volume
        w.position, w.normal, w.side, w.slip, w.velocity = wm.position, wm.normal, wm.side, wm.slip, wm.velocity
        w.pressure, w.ghost_velocity, w.density = ls.wall_pressure, ls.wall_velocity, ls.wall_density
        w.near = wm.near
        w.near_origin = wp.vec3(*wm.near_origin)
        w.near_dims = wp.vec3i(*wm.near_dims)
        w.near_cell = wm.near_cell
        return w

    # ---- passes ---------------------------------------------------------------

    def kick_drift(self, si: State, so: State):
        a, b = si.layers[self.name], so.layers[self.name]
        m = self.model
        wp.launch(kw.water_kick_drift, dim=self.layer.count, device=m.device,
                  inputs=[m.space, m.guards, si.dt, a.particle_position, a.particle_velocity,
                          a.particle_acceleration],
                  outputs=[b.particle_position, b.particle_velocity])

    def build_grid(self, so: State):
        self.grid.build(so.layers[self.name].particle_position, self.model.space.radius)

    def density(self, so: State, dt: wp.array):
        """rho^(n+1) by continuity (rate pass + update) or by summation; p = EOS(rho)."""
        b = so.layers[self.name]
        m = self.model
        if self.config.density == "summation":
            wp.launch(kw.water_density_summation, dim=self.layer.count, device=m.device,
                      inputs=[m.space, m.plates, self.params, self.grid.id, self.walls(b), b.particle_position,
                              b.particle_h],
                      outputs=[b.particle_density, b.particle_pressure, b.particle_h])
            return
        wp.launch(kw.water_continuity, dim=self.layer.count, device=m.device,
                  inputs=[m.space, m.plates, self.params, self.grid.id, self.walls(b), b.particle_position,
                          b.particle_velocity, b.particle_density, b.particle_h],
                  outputs=[b.particle_density_rate])
        wp.launch(kw.water_density_update, dim=self.layer.count, device=m.device,
                  inputs=[m.space, self.params, dt, b.particle_density, b.particle_density_rate],
                  outputs=[b.particle_density, b.particle_pressure, b.particle_h])

    def wall_ghosts(self, so: State):
        m = self.model
        if m.walls.count == 0:
            return
        b = so.layers[self.name]
        wm = m.walls
        wp.launch(kw.water_wall_ghosts, dim=wm.count, device=m.device,
                  inputs=[m.space, m.plates, self.params, self.grid.id, wm.position, wm.normal, wm.side, wm.slip,
                          wm.velocity, b.particle_position, b.particle_velocity, b.particle_density,
                          b.particle_pressure, b.particle_h],
                  outputs=[b.wall_pressure, b.wall_velocity, b.wall_density])

    def momentum(self, so: State):
        b = so.layers[self.name]
        m = self.model
        wp.launch(kw.water_momentum, dim=self.layer.count, device=m.device,
                  inputs=[m.space, m.plates, self.params, self.grid.id, self.walls(b), b.particle_position,
                          b.particle_velocity, b.particle_density, b.particle_pressure, b.particle_h],
                  outputs=[b.particle_acceleration])

    def kick(self, so: State, stats: wp.array, dt: wp.array):
        b = so.layers[self.name]
        wp.launch(kw.water_kick, dim=self.layer.count, device=self.model.device,
                  inputs=[self.model.space, dt, b.particle_position, b.particle_velocity, b.particle_acceleration,
                          b.particle_density, self.stats_offset],
                  outputs=[b.particle_velocity, stats])

    def reorder(self, state: State):
        """Sort the layer's particle arrays by grid cell (keeps array identities)."""
        ls = state.layers[self.name]
        self.build_grid(state)
        dev = self.model.device
        wp.launch(kc.grid_permutation, dim=self.layer.count, inputs=[self.grid.id], outputs=[self._perm],
                  device=dev)
        kernels = {wp.vec3: kc.gather_vec3, wp.float32: kc.gather_float, wp.int32: kc.gather_int}
        for arr in ls.arrays().values():
            tmp = self._scratch[arr.dtype]
            wp.launch(kernels[arr.dtype], dim=self.layer.count, inputs=[self._perm, arr], outputs=[tmp],
                      device=dev)
            wp.copy(arr, tmp)


class Solver:
    """Advances a :class:`~warpsph.model.Model`'s state in time.

    Args:
        model: the model.
        config: solver options (time-step numbers, density form, fixed dt ...).
    """

    def __init__(self, model: Model, config: SolverConfig):
        self.model = model
        self.config = config
        self.layers = []
        for name, lm in model.layers.items():
            if lm.phase == 1:
                self.layers.append(WaterLayerSolver(model, name, config, 3 * len(self.layers)))
        dev = model.device
        self.stats = wp.zeros(3 * len(self.layers), dtype=float, device=dev)
        limits = [x for lay in self.layers for x in lay.time_step_limits()]
        self.limits = wp.array(np.array(limits, np.float32), dtype=float, device=dev)
        self.t_stop = wp.array(np.array([np.inf]), dtype=wp.float64, device=dev)
        self._zero_dt = wp.zeros(1, dtype=wp.float32, device=dev)

    @property
    def support(self) -> float:
        return SUPPORT * self.model.h_factor * self.model.dx

    def set_stop_time(self, state: State, t: float):
        """No step will go past time t (the last steps before it are shortened).

        Recomputes state.dt for the new stop time from the last step's statistics.
        """
        self.t_stop.fill_(float(t))
        wp.launch(kc.advance_time, dim=1, device=self.model.device,
                  inputs=[len(self.layers), self.limits, self.stats, float(self.config.dt), self.t_stop, state.time,
                          self._zero_dt],
                  outputs=[state.time, state.dt])

    def _evaluate(self, so: State, dt: wp.array):
        """The passes at the new positions x^(n+1), velocities v^(n+1/2)."""
        for lay in self.layers:  # neighbour grids at x^(n+1)
            lay.build_grid(so)
        for lay in self.layers:  # rho^(n+1): continuity (eq. 4) or summation; p = EOS(rho)
            lay.density(so, dt)
        for lay in self.layers:  # ghost wall pressure/velocity from each layer's fluid (Adami 2012)
            lay.wall_ghosts(so)
        for lay in self.layers:  # accelerations a^(n+1) (eq. 5)
            lay.momentum(so)

    def initialize(self, state: State):
        """Accelerations and the first time step at the current state (t = 0 or a restart).

        Runs the passes of a step with dt = 0 (so densities do not change, but
        p = EOS(rho) is set), then max |v|, |a| and the first dt. Allocates: call
        it before any graph capture.
        """
        self._evaluate(state, self._zero_dt)
        self.stats.zero_()
        for lay in self.layers:  # max |v|, |a| (a kick with dt = 0)
            lay.kick(state, self.stats, self._zero_dt)
        self._advance_time(state, state)

    def _advance_time(self, si: State, so: State):
        wp.launch(kc.advance_time, dim=1, device=self.model.device,
                  inputs=[len(self.layers), self.limits, self.stats, float(self.config.dt), self.t_stop, si.time,
                          si.dt],
                  outputs=[so.time, so.dt])

    def step(self, state_in: State, state_out: State, dt: float | None = None):
        """Advance state_in by its dt into state_out (velocity Verlet; state_out may be state_in).

        ``dt``: if given, this step uses it instead of the device-held adaptive
        value (a host write: leave it None inside a captured graph).

        1. v^(n+1/2) = v^n + dt/2 a^n;  x^(n+1) = x^n + dt v^(n+1/2)
        2. rho^(n+1) = rho^n + dt drho/dt(x^(n+1), v^(n+1/2))   (density as a
           configuration variable, so the acoustic system is Stoermer-Verlet)
        3. p = EOS(rho^(n+1)); wall ghosts; a^(n+1)
        4. v^(n+1) = v^(n+1/2) + dt/2 a^(n+1);  t += dt;  next dt
        """
        if dt is not None:
            state_in.dt.fill_(float(dt))
        if state_out is not state_in:
            for name, lay_in in state_in.layers.items():
                lay_out = state_out.layers[name]
                for key in ("particle_density", "particle_h", "particle_id"):
                    wp.copy(getattr(lay_out, key), getattr(lay_in, key))
        for lay in self.layers:  # half kick, drift
            lay.kick_drift(state_in, state_out)
        self._evaluate(state_out, state_in.dt)
        self.stats.zero_()
        for lay in self.layers:  # second half kick, max |v| and |a|
            lay.kick(state_out, self.stats, state_in.dt)
        self._advance_time(state_in, state_out)  # t += dt; next dt
        state_out.step = state_in.step + 1

    def reorder(self, state: State):
        """Sort every layer's particles by grid cell (call between steps)."""
        for lay in self.layers:
            lay.reorder(state)

    def check(self, state: State):
        """Raise InstabilityError if the last step left non-finite values or a particle
        outside the domain (reads the statistics: one host synchronisation)."""
        s = self.stats.numpy()
        for lay in self.layers:
            if s[lay.stats_offset + 2] != 0.0:
                raise_instability(self.model, state, lay.name)


class InstabilityError(RuntimeError):
    """The run produced non-finite values or particles left the domain."""


def raise_instability(model: Model, state: State, layer: str):
    ls = state.layers[layer]
    t = state.time_host()
    for qty, arr in (("position", ls.particle_position), ("velocity", ls.particle_velocity),
                     ("density", ls.particle_density), ("acceleration", ls.particle_acceleration)):
        a = arr.numpy()
        bad = ~np.isfinite(a.reshape(len(a), -1)).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            pid = int(ls.particle_id.numpy()[k])
            raise InstabilityError(f"layer {layer!r}: non-finite {qty} at particle {pid} at t = {t:.6g} s "
                                   f"(step {state.step}); {int(bad.sum())} particle(s) affected")
    x = ls.particle_position.numpy()[:, : model.dim]
    r = model.space.radius
    out = ((x < model.domain_lo[: model.dim] - r) | (x > model.domain_hi[: model.dim] + r)).any(axis=1)
    if out.any():
        k = int(np.argmax(out))
        pid = int(ls.particle_id.numpy()[k])
        raise InstabilityError(f"layer {layer!r}: particle {pid} left the domain at x = {x[k].tolist()} at "
                               f"t = {t:.6g} s (step {state.step}); {int(out.sum())} particle(s) outside "
                               f"[{model.domain_lo[:model.dim].tolist()}, {model.domain_hi[:model.dim].tolist()}]")
    raise InstabilityError(f"layer {layer!r}: non-finite values at t = {t:.6g} s (step {state.step})")
