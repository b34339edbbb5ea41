"""The solver: one time step in the order of METHOD.md section 5.

``Solver.step(state_in, state_out)`` advances every layer by the time step held
on the device in ``state_in.dt`` (computed at the end of the previous step by
``advance_time``), with no allocation and no host round-trip, so that on CUDA a
step can be captured as a graph. ``state_out`` may be ``state_in``.

Time integration is velocity Verlet with the density (and the soil stress)
treated as configuration variables, updated from the half-step velocity
(docs/THEORY.md section 6); accelerations are stored in the state and reused
as the first half kick of the next step.

Layer interactions (who sums over whom in each pass):

    pass              destination   sources
    ----------------  ------------  ------------------------------------------
    density / stress  each layer    its own layer, walls (ghost velocity)
    porosity          walls, water  soil (n at wall particles, then n at water)
    wall ghosts       walls         each layer, for its own ghost values (Adami 2012)
    momentum          each layer    its own layer, walls (its ghost values)
    interface         water, air    the other fluid (continuity rate, pressure, viscosity;
                                    in soil also the pore-pressure gradient)
    coupling          soil          each pore fluid, its wall ghosts (buoyancy, implicit drag)
                      water, air    soil, walls standing for soil (implicit drag)

The porosity and coupling passes run only in a scene with soil and a fluid, once per pore
fluid (solver_coupling.Coupling, kernels_coupling: water, then air), the interface passes
only in one with water and air (solver_interface.Interface, kernels_interface).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from . import kernels_common as kc
from .config import SolverConfig
from .model import PHASE_AIR, PHASE_SOIL, PHASE_WATER, Model, State
from .smoothing import SUPPORT
from .params import ConfigError
from .solver_coupling import Coupling
from .solver_interface import Interface
from .solver_layers import SoilLayerSolver, WaterLayerSolver


class Solver:
    """Advances a :class:`~warpsph.model.Model`'s state in time.

    Args:
        model: the model.
        config: solver options (time-step numbers, density form, fixed dt ...).
    """

    def __init__(self, model: Model, config: SolverConfig):
        self.model = model
        self.config = config
        model.block_dim = config.block_dim  # GPU threads per block of every launch on this model
        self.layers = []
        kinds = {PHASE_WATER: WaterLayerSolver, PHASE_AIR: WaterLayerSolver, PHASE_SOIL: SoilLayerSolver}
        for name, lm in model.layers.items():
            self.layers.append(kinds[lm.phase](model, name, config, 3 * len(self.layers)))
        dev = model.device
        self.stats = wp.zeros(3 * len(self.layers), dtype=float, device=dev)
        limits = [x for lay in self.layers for x in lay.time_step_limits()]
        self.limits = wp.array(np.array(limits, np.float32), dtype=float, device=dev)
        self.t_stop = wp.array(np.array([np.inf]), dtype=wp.float64, device=dev)
        self._zero_dt = wp.zeros(1, dtype=wp.float32, device=dev)
        self.couplings = []  # one per pore fluid: water first, then air
        self._fluids = [lay for lay in self.layers if lay.layer.phase != PHASE_SOIL]
        self._shifted = [lay for lay in self.layers if getattr(lay, "shift_coef", 0.0) > 0.0]
        self.interface = None
        phase = lambda ph: [lay for lay in self.layers if lay.layer.phase == ph]
        waters, soils, airs = phase(PHASE_WATER), phase(PHASE_SOIL), phase(PHASE_AIR)
        if airs:
            if len(airs) > 1 or len(waters) > 1:
                raise ConfigError(f"layers: one air and one water layer at most, got {len(airs)} and {len(waters)}")
            if config.density == "summation":
                raise ConfigError("solver.density = 'summation': not available with air in the scene "
                                  "(use 'continuity')")
            if waters:
                self.interface = Interface(model, waters[0], airs[0])
        if (waters or airs) and soils:
            if len(waters) > 1 or len(soils) > 1:
                raise ConfigError("layers: coupling supports one water and one soil layer, got "
                                  f"{len(waters)} and {len(soils)}")
            if config.density == "summation":
                raise ConfigError("solver.density = 'summation': not available with soil in the scene "
                                  "(use 'continuity')")
            self.couplings = [Coupling(model, fluid, soils[0]) for fluid in waters + airs]

    @property
    def coupling(self) -> Coupling | None:
        """The first soil-fluid coupling (the water's, or the air's in a scene without water);
        None without soil or without fluid."""
        return self.couplings[0] if self.couplings else None

    @property
    def support(self) -> float:
        return SUPPORT * self.model.h_factor * self.model.dx

    def set_stop_time(self, state: State, t: float):
        """No step will go past time t (the last steps before it are shortened).

        Recomputes state.dt for the new stop time from the last step's statistics.
        """
        self.t_stop.fill_(float(t))
        wp.launch(kc.advance_time, dim=1, device=self.model.device, block_dim=self.model.block_dim,
                  inputs=[len(self.layers), self.limits, self.stats, float(self.config.dt), self.t_stop, state.time,
                          self._zero_dt],
                  outputs=[state.time, state.dt])

    def _evaluate(self, so: State, dt: wp.array):
        """The passes at the new positions x^(n+1), velocities v^(n+1/2)."""
        for lay in self.layers:  # neighbour grids at x^(n+1)
            lay.build_grid(so)
        for lay in self._shifted:  # pore-water shifting (on by default with soil and no air), then the grids again
            lay.shift(so, dt)
            lay.build_grid(so)
        for cpl in self.couplings:  # porosity at the fluid particles from the soil
            cpl.porosity(so)
        if self.interface is None:
            for lay in self.layers:  # rho^(n+1) (eq. 4); water: p = EOS(rho/n); soil: sigma^(n+1) (eq. 7 + law)
                lay.density(so, dt)
        else:  # water and air: both rates, the cross-phase parts, then both updates (soil: as above)
            for lay in self.layers:
                if lay.layer.phase == PHASE_SOIL:
                    lay.density(so, dt)
                else:
                    lay.density_rate(so)
            self.interface.rates(so)
            for lay in self._fluids:
                lay.density_update(so, dt)
        self._forces(so, dt)

    def _forces(self, so: State, dt: wp.array):
        """Ghost values, accelerations a^(n+1) (eqs. 5, 6) and the coupling (eq. 8, implicit in dt)."""
        for lay in self.layers:  # ghost wall pressure/velocity from each layer's fluid (Adami 2012)
            lay.wall_ghosts(so)
        for lay in self.layers:
            lay.momentum(so)
        if self.interface is not None:  # water-air pressure and viscous forces
            self.interface.forces(so)
        for cpl in self.couplings:  # water's drag and buoyancy on the soil, then the air's
            cpl.forces(so, dt)

    def initialize(self, state: State):
        """Accelerations and the first time step at the current state (t = 0 or a restart).

        Runs the passes of a step with dt = 0 (so densities do not change, but
        p = EOS(rho) is set), then max |v|, |a| and the first dt. On a fresh
        state of a coupled scene the water particles first take the porosity
        into their mass and density (m = n rho0 dx^d, rho = n rho_w). With
        coupling the forces are evaluated again with that first dt (the implicit
        drag depends on it). Allocates: call it before any graph capture.
        """
        if self.couplings and not state.initialized:
            for lay in self.layers:
                lay.build_grid(state)
            for cpl in self.couplings:
                cpl.porosity(state)
                cpl.apply_initial_porosity(state)
        state.initialized = True
        self._evaluate(state, self._zero_dt)
        self.stats.zero_()
        for lay in self.layers:  # max |v|, |a| (a kick with dt = 0)
            lay.kick(state, self.stats, self._zero_dt)
        self._advance_time(state, state)
        if self.couplings:
            self._forces(state, state.dt)

    def prepare_capture(self) -> bool:
        """Before a step is captured on CUDA: keep every layer's grid descriptor so that the
        captured grid builds leave it right (neighbors.GridDescriptorGuard). True if every grid
        is guarded (False on the CPU, whose recorded replay needs no guard, or if the installed
        warp's descriptor layout is not the one assumed). Call after :meth:`initialize`."""
        return all([lay.guard_grid() for lay in self.layers])

    def _advance_time(self, si: State, so: State):
        wp.launch(kc.advance_time, dim=1, device=self.model.device, block_dim=self.model.block_dim,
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
                for key in ("particle_density", "particle_h", "particle_id", "particle_stress",
                            "particle_plastic_strain", "particle_initial_position", "particle_mass",
                            "particle_porosity", "particle_density_residual", "wall_porosity",
                            "particle_stress_diffusion", "particle_stress_grad_x", "particle_stress_grad_y",
                            "particle_stress_grad_z"):
                    if getattr(lay_in, key) is not None:
                        wp.copy(getattr(lay_out, key), getattr(lay_in, key))
        for lay in self.layers:  # half kick, drift
            lay.kick_drift(state_in, state_out)
        self._evaluate(state_out, state_in.dt)
        self.stats.zero_()
        for lay in self.layers:  # second half kick, max |v| and |a|
            lay.kick(state_out, self.stats, state_in.dt)
        self._advance_time(state_in, state_out)  # t += dt; next dt
        state_out.step = state_in.step + 1
        state_out.initialized = state_in.initialized

    def reorder(self, state: State):
        """Sort every layer's particles by grid cell (call between steps)."""
        for lay in self.layers:
            lay.reorder(state)

    def speed_limits(self) -> list[float]:
        """The instability guard's speed bound of each layer [m/s]: ``solver.speed_limit``, or
        (0) the layer's wave speed (water c0, soil P-wave speed). A weakly compressible model
        is set up for |v| <= 0.1 c0; a particle at c0 is a run gone wrong, not a flow. A rigid
        soil layer does not move: no bound."""
        own = self.config.speed_limit
        return [math.inf if getattr(lay, "rigid", False) else own if own > 0.0 else lay.time_step_limits()[1]
                for lay in self.layers]

    def check(self, state: State):
        """Raise InstabilityError if the last step left non-finite values, a particle outside
        the domain or a speed above :meth:`speed_limits` (reads the last step's statistics:
        one host synchronisation; the particle is looked up only when the guard trips)."""
        s = self.stats.numpy()
        flagged = [lay.name for lay in self.layers if s[lay.stats_offset + 2] != 0.0]
        if flagged:
            raise_instability(self.model, state, flagged)
        for lay, limit in zip(self.layers, self.speed_limits()):
            if s[lay.stats_offset] > limit:
                raise_speed(state, lay.name, limit, self.speed_limit_source)

    @property
    def speed_limit_source(self) -> str:
        """Where the speed bound comes from, for the guard's message."""
        return ("solver.speed_limit" if self.config.speed_limit > 0.0
                else "the layer's wave speed (solver.speed_limit = 0)")


class InstabilityError(RuntimeError):
    """The run produced non-finite values, a runaway speed or particles outside the domain.

    Attributes (None where unknown): ``layer``, ``particle`` (its id), ``time`` [s], ``step``,
    ``quantity`` ("position", "velocity", "density", "acceleration", "speed", "domain" ...),
    and, after :meth:`warpsph.Simulation.run`, ``last_good``: the checkpoint file of the last
    state that passed the guard ("" if none was written).
    """

    def __init__(self, message: str, layer=None, particle=None, time=None, step=None, quantity=None):
        super().__init__(message)
        self.layer, self.particle, self.time, self.step, self.quantity = layer, particle, time, step, quantity
        self.last_good = ""


def raise_instability(model: Model, state: State, names: list[str]):
    """Raise the InstabilityError for the layers whose guard flag is set (``names``). A fault spreads to the neighbours in the step it appears, across layers too, so the
    particle named is the one whose most upstream quantity is non-finite, in the order position,
    stress, plastic_strain (soil), density, velocity, acceleration. A step drifts first, then
    updates density and stress from the velocities, then the accelerations, then kicks: a NaN
    velocity has moved its own particle (position) while it reached only the neighbours' density,
    stress and acceleration; a NaN stress or density reaches the neighbours' accelerations and
    velocities, not their positions. The other layers affected are listed."""
    t = state.time_host()
    order = ("position", "stress", "plastic_strain", "density", "velocity", "acceleration")
    found = {}  # layer -> {quantity: bad mask}
    for name in names:
        ls = state.layers[name]
        quantities = [("position", ls.particle_position), ("velocity", ls.particle_velocity),
                      ("density", ls.particle_density), ("acceleration", ls.particle_acceleration)]
        if ls.particle_stress is not None:
            quantities += [("stress", ls.particle_stress), ("plastic_strain", ls.particle_plastic_strain)]
        found[name] = {qty: ~np.isfinite(arr.numpy().reshape(len(arr), -1)).all(axis=1) for qty, arr in quantities}
    for qty in order:
        for name in names:
            bad = found[name]
            if qty in bad and bad[qty].any():
                ls = state.layers[name]
                k = int(np.argmax(bad[qty]))
                pid = int(ls.particle_id.numpy()[k])
                also = [q for q in order if q != qty and q in bad and bad[q][k]]
                count = int(np.logical_or.reduce(list(bad.values())).sum())
                others = [f"layer {o!r} {int(np.logical_or.reduce(list(found[o].values())).sum())}" for o in names
                          if o != name and np.logical_or.reduce(list(found[o].values())).any()]
                tail = f"; also non-finite: {', '.join(others)} particle(s)" if others else ""
                raise InstabilityError(f"layer {name!r}: non-finite {', '.join([qty] + also)} at particle {pid} at "
                                       f"t = {t:.6g} s (step {state.step}); {count} particle(s) affected{tail}",
                                       particle=pid, quantity=qty, layer=name, time=t, step=state.step)
    r = model.space.radius
    for layer in names:  # the flag without a non-finite value: a particle beyond the domain
        ls = state.layers[layer]
        x = ls.particle_position.numpy()[:, : model.dim]
        out = ((x < model.domain_lo[: model.dim] - r) | (x > model.domain_hi[: model.dim] + r)).any(axis=1)
        if out.any():
            k = int(np.argmax(out))
            pid = int(ls.particle_id.numpy()[k])
            raise InstabilityError(f"layer {layer!r}: particle {pid} left the domain at x = {x[k].tolist()} at "
                                   f"t = {t:.6g} s (step {state.step}); {int(out.sum())} particle(s) outside "
                                   f"[{model.domain_lo[:model.dim].tolist()}, {model.domain_hi[:model.dim].tolist()}]",
                                   particle=pid, quantity="position", layer=layer, time=t, step=state.step)
    raise InstabilityError(f"layer {names[0]!r}: non-finite values at t = {t:.6g} s (step {state.step})",
                           quantity="unknown", layer=names[0], time=t, step=state.step)


def raise_speed(state: State, layer: str, limit: float, source: str):
    """The fastest particle of ``layer`` is above ``limit`` [m/s]: say which, where and when."""
    ls = state.layers[layer]
    raise speed_error(layer, ls.particle_velocity.numpy(), ls.particle_id.numpy(), limit, source,
                      state.time_host(), state.step)


def speed_error(layer: str, velocity: np.ndarray, ids: np.ndarray, limit: float, source: str, t: float,
                step: int) -> InstabilityError:
    """The error for a speed above ``limit`` [m/s], naming the fastest particle (host arrays)."""
    speed = np.linalg.norm(velocity, axis=1)
    k = int(np.argmax(speed))
    pid = int(ids[k])
    return InstabilityError(f"layer {layer!r}: speed {speed[k]:.4g} m/s at particle {pid} at t = {t:.6g} s "
                            f"(step {step}) is above {limit:.4g} m/s, {source}; "
                            f"{int((speed > limit).sum())} particle(s) above it",
                            layer=layer, particle=pid, time=t, step=step, quantity="speed")
