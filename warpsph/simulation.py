"""Run a scene: build, step in batches between output frames, write, guard, summarise.

:class:`Simulation` is the Python API behind ``warpsph run``::

    import warpsph
    sim = warpsph.Simulation(warpsph.builtin_scene("dam-break"), device="cpu")
    summary = sim.run(out_dir="out", frames=10, t_end=0.1)

Steps run in batches with one host synchronisation per batch (to read t and
dt); on CUDA each step is a captured graph. Every batch and every frame is checked:
non-finite values, a particle outside the domain or a speed above
``solver.speed_limit`` (default: the layer's wave speed) stop the run with an
:class:`~warpsph.solver.InstabilityError` that names the layer, the particle, the
time, the step and the quantity, after the frames before it were written. With HDF5
output the run also keeps a device copy of the state at the start of each batch
(the last state that passed the guard, warpsph.checkpoint.Snapshot); when the guard
trips it replays that batch step by step to name the first step that fails, and
writes the copy to ``<scene>.last_good.ckpt.h5``, which ``warpsph run --resume
<file>`` continues.

With HDF5 output a run writes checkpoints (warpsph.checkpoint) between batches,
every ``output.checkpoint_every`` wall seconds, at its end and on Ctrl-C (which
then stops it); :meth:`Simulation.resume` continues from the last one::

    sim = warpsph.Simulation.resume("out")   # the scene and the run's frames come from the checkpoint
    sim.run()                                # appends the remaining frames to out/<scene>.h5
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from . import __version__
from . import checkpoint as ckp
from .builder import builder_from_scene
from .config import Scene, load_scene, scene_to_toml
from .io.frame import Frame, LayerInfo, OutputInfo
from .model import PHASE_WALL
from .params import ConfigError
from .run_output import open_output
from .solver import InstabilityError, Solver, speed_error
from .smoothing import SUPPORT

BATCH_MAX = 200
"""Most steps launched between two host synchronisations."""


@dataclass
class RunSummary:
    """What a run did and what it cost."""

    scene: str
    device: str
    particles: dict[str, int]
    wall_particles: int
    steps: int
    sim_time: float
    wall_time: float
    frames: int
    outputs: list[str] = field(default_factory=list)
    ledger: dict = field(default_factory=dict)  # layer -> {"stored", "in", "out"} [kg per m of depth in 2-D]
    frames_total: int = 0  # frames after the initial one the whole run writes
    checkpoint: str = ""  # the last checkpoint written ("" if none)
    out_dir: str = ""
    stopped: bool = False  # stopped early by stop_after_frame: resume() continues it

    @property
    def particle_steps_per_second(self) -> float:
        n = sum(self.particles.values())
        return n * self.steps / self.wall_time if self.wall_time > 0 else float("nan")

    def text(self) -> str:
        parts = ", ".join(f"{k} {v:,}" for k, v in self.particles.items())
        lines = [
            f"scene        {self.scene}",
            f"device       {self.device}",
            f"particles    {parts}; walls {self.wall_particles:,}",
            f"steps        {self.steps:,} to t = {self.sim_time:.6g} s",
            f"wall time    {self.wall_time:.2f} s ({self.particle_steps_per_second:.3g} particle-steps/s)",
            f"frames       {self.frames}",
        ]
        if self.stopped:
            lines.append(f"stopped      at frame {self.frames} of {self.frames_total}; continue with "
                         f"`warpsph run --resume {self.out_dir}`")
        for name, led in self.ledger.items():
            lines.append(f"mass {name:7s} stored {led['stored']:.6g} kg, in {led['in']:.6g}, out {led['out']:.6g}"
                         f" (start {led['start']:.6g}; stored - start - in + out = "
                         f"{led['stored'] - led['start'] - led['in'] + led['out']:.3g})")
        lines += [f"output       {p}" for p in self.outputs]
        return "\n".join(lines)


def resolve_device(device: str | None) -> str:
    """Check a device name ("cpu", "cuda", "cuda:0" ...) before any kernel runs."""
    wp.init()
    if device is None:
        return "cpu"
    names = [str(d) for d in wp.get_devices()]
    if device == "cuda" and wp.is_cuda_available():
        return str(wp.get_device("cuda"))
    if device not in names:
        raise ConfigError(f"device = {device!r}: not available here; available: {', '.join(names)}")
    return device


def _warp_version() -> tuple[int, int]:
    """(major, minor) of the installed warp."""
    major, minor = (int(v) for v in wp.__version__.split(".")[:2])
    return major, minor


# Whether a scene with several layers (water and soil, water and air: several grids built in one
# step) is captured on CUDA when graph is left unset. On since the guarded capture
# (neighbors.GridDescriptorGuard) was checked on a GPU: benchmarks/probe_graph.py 0.00125, NVIDIA
# H100 80GB HBM3, warp 1.20.1, 129,760 particles, 500 steps: captured and direct launches agree bit
# for bit in every field (benchmarks/RESULTS.md, session 8).
COUPLED_GRAPH_DEFAULT = True


def coupled_graph_refusal(graph, cuda: bool, version: tuple, guarded: bool = True) -> str | None:
    """Why graph=True cannot be honoured for a scene with several layers (None if it can).

    On CUDA each replayed ``HashGrid.build`` writes its grid's descriptor from one host variable
    shared by all grids (warp 1.19-1.20), so with two grids in one graph the water's grid took
    the soil's descriptor (1.20.1, H200: 500 captured steps differed from direct launches by
    3.1 m/s in the water velocity). ``guarded``: the solver restores the descriptors after each
    build (neighbors.GridDescriptorGuard); without it the capture is refused on CUDA. With warp
    < 1.20 the CPU's recorded replay of two builds is not supported either."""
    if not graph:
        return None
    if version < (1, 20):
        return (f"graph = True: a scene with several layers is captured only with warp >= 1.20 (installed "
                f"{'.'.join(map(str, version))}); leave graph unset (direct launches) or upgrade warp-lang")
    if cuda and not guarded:
        return ("graph = True: this warp's HashGrid descriptor layout is not the one the solver guards "
                "(neighbors.GridDescriptorGuard), and two grids captured in one CUDA graph would share one "
                "descriptor; leave graph unset (direct launches)")
    return None


def coupled_graph_choice(graph, cuda: bool, version: tuple, guarded: bool,
                         default: bool | None = None) -> bool:
    """Whether a scene with several layers is captured, for a Simulation asked ``graph`` (True,
    False or None = its own choice). graph=True: captured, or a ConfigError saying why it cannot be
    (coupled_graph_refusal). graph=None: ``default`` (COUPLED_GRAPH_DEFAULT) where nothing refuses
    the capture (e.g. a descriptor layout the guard does not know, warp < 1.20), direct launches
    otherwise."""
    if graph is not None and not graph:
        return False
    why = coupled_graph_refusal(True, cuda, version, guarded)
    if graph is None:
        return bool(COUPLED_GRAPH_DEFAULT if default is None else default) and why is None
    if why:
        raise ConfigError(why)
    return True


class Simulation:
    """A scene made ready to run on one device.

    Args:
        scene: the validated scene.
        device: "cpu" (default), "cuda" or "cuda:N".
        graph: capture the step as a graph and replay it (default: on for CUDA devices; a
            scene with several layers, water and soil or water and air, only while
            COUPLED_GRAPH_DEFAULT is on, as it is). Such a scene is captured on CUDA only with its grid
            descriptors guarded (coupled_graph_refusal; else graph=True is a ConfigError), and
            on the CPU only with warp >= 1.20. On the CPU a capture is recorded and replayed.
    """

    def __init__(self, scene: Scene, device: str | None = None, graph: bool | None = None):
        self.scene = scene
        self.device = resolve_device(device)
        self.model = builder_from_scene(scene).finalize(self.device)
        self.solver = Solver(self.model, scene.solver)
        self._check_fixed_dt_host()  # before any kernel runs; the force limit is checked after initialize
        self.state = self.model.state()
        self.solver.initialize(self.state)
        self._mass_start = self.layer_masses()  # the ledger's start (after the porosity scaling)
        self._check_fixed_dt()
        cuda = wp.get_device(self.device).is_cuda
        self.use_graph = cuda if graph is None else bool(graph)
        several = len(self.solver.layers) > 1  # several grids built in one step
        guarded = self.solver.prepare_capture() if self.use_graph and cuda and several else False
        if several and self.use_graph:
            self.use_graph = coupled_graph_choice(graph, cuda, _warp_version(), guarded)
        self._graph = None
        self._resume = None  # a RunPoint after resume(): where run() continues
        self._snapshot = None  # a checkpoint.Snapshot during run() with HDF5 output: the last good state
        self.reservoirs = None
        if scene.reservoir is not None:
            from .reservoir import Reservoirs  # noqa: PLC0415

            self.reservoirs = Reservoirs(self.model, scene.reservoir)

    @classmethod
    def resume(cls, out_dir: str, name: str | None = None, device: str | None = None,
               graph: bool | None = None) -> "Simulation":
        """The run in ``out_dir`` at its last checkpoint (of scene ``name`` where the folder holds
        several); :meth:`run` then continues its frames in the same HDF5 file. ``out_dir`` may
        also name a checkpoint file, e.g. the ``<scene>.last_good.ckpt.h5`` an instability left.

        The scene, the frame count and t_end come from the checkpoint; ``device`` defaults to
        the checkpoint's. On the CPU the continued run equals an uninterrupted one bit for bit.
        """
        from .run_output import check_resume_output  # noqa: PLC0415

        ck = ckp.read_checkpoint(ckp.find_checkpoint(out_dir, name))
        scene = load_scene(ck.scene_toml, is_text=True)
        ck.point.out_dir = (os.path.dirname(ck.path) or ".") if os.path.isfile(out_dir) else out_dir
        if ck.point.h5:  # the frames it continues must be there (before the model is built)
            check_resume_output(ck.point.out_dir, scene.scene.name, ck.path, ck.point.frame_count)
        sim = cls(scene, device=ck.device if device is None else device, graph=graph)
        ckp.restore(sim, ck)
        sim._resume = ck.point
        return sim

    @property
    def resume_point(self) -> "ckp.RunPoint | None":
        """Where :meth:`run` continues after :meth:`resume` (None for a fresh run)."""
        return self._resume

    def _check_fixed_dt_host(self):
        """solver.dt against the acoustic (cfl h/c) and viscous limits of every layer, from the
        host-side limits alone (no state, no kernel): a bad dt fails before anything runs."""
        cfg = self.scene.solver
        if cfg.dt > 0.0:
            bounds = []
            for lay in self.solver.layers:
                cfl_h, speed, visc, _ = lay.time_step_limits()
                bounds += [cfl_h / speed] + ([visc] if visc > 0.0 else [])
            limit = min(bounds)
            if cfg.dt > limit:
                raise ConfigError(f"solver.dt = {cfg.dt:g} [s]: above the stability limit {limit:.3g} s "
                                  f"(acoustic/viscous) for this scene; use <= {limit:.3g} or 0 (adaptive)")

    def _check_fixed_dt(self):
        cfg = self.scene.solver
        if cfg.dt > 0.0:
            saved = cfg.dt
            self.solver.config.dt = 0.0
            self.solver.set_stop_time(self.state, math.inf)
            limit = self.state.dt_host()
            self.solver.config.dt = saved
            if saved > limit:
                raise ConfigError(f"solver.dt = {saved:g} [s]: above the stability limit {limit:.3g} s "
                                  f"(acoustic/viscous/force) for this scene; use <= {limit:.3g} or 0 (adaptive)")

    # ---- stepping ---------------------------------------------------------------

    def _one_step(self):
        if self.use_graph:
            if self._graph is None:
                step = self.state.step
                with wp.ScopedCapture(device=self.device) as cap:
                    self.solver.step(self.state, self.state)
                self._graph = cap.graph
                self.state.step = step
            wp.capture_launch(self._graph)
            self.state.step += 1
        else:
            self.solver.step(self.state, self.state)

    def advance_to(self, t_target: float, on_batch=None):
        """Step until the state's time reaches t_target exactly (the last steps are shortened).

        A soil layer's local damping is switched off when the time passes its
        ``damping_time`` (the run stops exactly there first), or once its largest
        speed has risen above ``damping_until_speed`` and fallen back below it.
        """
        for lay in self.solver.layers:
            mat = lay.layer.material
            if getattr(lay, "damping_on", None) is None or mat.damping <= 0 or getattr(lay, "damping_ended", False):
                continue
            t_damp = mat.damping_time  # 0: no time limit
            if t_damp > 0.0:
                if self.state.time_host() < t_damp < t_target:
                    self._advance(t_damp, on_batch)
                if self.state.time_host() >= t_damp - 1e-12:
                    lay.set_damping(False)
                    lay.damping_ended = True
        self._advance(t_target, on_batch)

    def _damping_by_speed(self):
        """End a soil layer's damping once its largest speed, having exceeded
        damping_until_speed, falls back below it (checked once per batch)."""
        stats = None
        for lay in self.solver.layers:
            v_stop = getattr(lay.layer.material, "damping_until_speed", 0.0)
            if v_stop <= 0.0 or getattr(lay, "damping_ended", False) or lay.layer.material.damping <= 0:
                continue
            stats = self.solver.stats.numpy() if stats is None else stats
            vmax = stats[lay.stats_offset]
            if vmax >= v_stop:
                lay.damping_armed = True
            elif getattr(lay, "damping_armed", False):
                lay.set_damping(False)
                lay.damping_ended = True

    def _step_in_batch(self):
        """One step of a batch with what runs between steps (reorder, reservoir transfer)."""
        st = self.state
        every = self.scene.solver.reorder_every
        res = self.reservoirs
        if every and st.step % every == 0:
            self.solver.reorder(st)
        if res is not None and st.step % res.config.every == 0:
            res.transfer(st)
        self._one_step()

    def _advance(self, t_target: float, on_batch=None):
        st = self.state
        self.solver.set_stop_time(st, t_target)
        max_steps = self.scene.solver.max_steps
        snap = self._snapshot
        while True:
            t, dt = st.time_host(), st.dt_host()
            if dt <= 0.0 or t_target - t <= 1e-6 * dt:
                break
            n = int(min(max(1, math.ceil((t_target - t) / dt)), BATCH_MAX))
            if snap is not None:
                snap.take()  # the state that passed the last check: the last good one
            for _ in range(n):
                self._step_in_batch()
                if max_steps and st.step >= max_steps:
                    break
            try:
                self.solver.check(st)
            except InstabilityError as exc:
                if snap is None:
                    raise
                self._first_failure(snap, st.step, exc)
            self._damping_by_speed()
            if on_batch is not None:
                on_batch(st.time_host())
            if max_steps and st.step >= max_steps:
                break

    def _first_failure(self, snap, step_end: int, exc: InstabilityError):
        """The guard tripped at the end of a batch: replay the batch from ``snap`` (its start)
        with a check after every step and raise the first step's error, which names the
        particle where the bad value appeared, not one it spread to in the steps after (a NaN
        crosses one support radius per step). The replay takes the same steps (on the CPU bit
        for bit); if it passes the batch without a trip (nondeterministic atomics on a GPU),
        the batch end's error stands. The snapshot itself is left as it was."""
        snap.restore()
        while self.state.step < step_end:
            self._step_in_batch()
            self.solver.check(self.state)
        raise exc

    def jitter(self, layer: str, amplitude: float, seed: int = 0) -> None:
        """Move every particle of ``layer`` by an independent uniform offset in [-amplitude, amplitude]
        [m] along each of the scene's axes (x, y in 2-D), before the first step: one member of an
        ensemble of runs that differ only by that offset (e.g. amplitude 1e-4 dx, far below the
        particle spacing, to measure how sensitive a creeping onset is to rounding-level changes).

        The start positions that displacements are measured from move with the particles, so the
        displacement starts at zero. What the construction computed from the unmoved positions is
        kept: the first accelerations and time step, and the pore water's porosity-scaled masses
        (Solver.initialize, not repeatable: it would scale the masses twice). At amplitude << dx they
        differ from the moved lattice's by O(amplitude/dx). Reproducible: the offsets depend on
        ``seed``, the layer's name and the particles' ids only."""
        if self.state.step > 0:
            raise ConfigError(f"jitter: the run is at step {self.state.step}; jitter only before the first step")
        if layer not in self.state.layers:
            raise ConfigError(f"jitter: layer {layer!r} is not in this scene (layers: {sorted(self.state.layers)})")
        if not (math.isfinite(amplitude) and 0.0 <= amplitude < 0.5 * self.scene.solver.dx):
            raise ConfigError(f"jitter: amplitude = {amplitude}: must be >= 0 and < dx/2 = "
                              f"{0.5 * self.scene.solver.dx:g} [m]")
        import zlib  # noqa: PLC0415

        ls = self.state.layers[layer]
        ids = ls.particle_id.numpy()
        rng = np.random.default_rng([seed, zlib.crc32(layer.encode())])  # another stream per layer
        off = np.zeros((len(ids), 3))
        off[np.argsort(ids), :self.model.dim] = rng.uniform(-amplitude, amplitude, (len(ids), self.model.dim))
        x = ls.particle_position.numpy()
        moved = (x.astype(np.float64) + off).astype(x.dtype)  # offsets by particle id, not storage order
        ls.particle_position.assign(moved)
        if ls.particle_initial_position is not None:
            ls.particle_initial_position.assign(moved)

    # ---- output -----------------------------------------------------------------

    def layer_masses(self) -> dict[str, float]:
        """Stored mass of each layer [kg per m of depth in 2-D] (one host read per layer)."""
        out = {}
        for name, lm in self.model.layers.items():
            ls = self.state.layers[name]
            if ls.particle_mass is not None:
                out[name] = float(np.sum(ls.particle_mass.numpy(), dtype=np.float64))
            else:
                out[name] = lm.particle_mass * lm.count
        return out

    def mass_ledger(self, start: dict[str, float] | None = None) -> dict:
        """Per layer: mass at the start, stored now, in and out through boundaries. The
        reservoirs move water from the downstream to the upstream reservoir: that mass is
        both out (taken) and in (put back); no layer gains or loses particles otherwise."""
        start = self._mass_start if start is None else start
        moved = self.reservoirs.moved_mass() if self.reservoirs is not None else 0.0
        now = self.layer_masses()
        return {name: {"start": start[name], "stored": now[name], "in": moved if name == "water" else 0.0,
                       "out": moved if name == "water" else 0.0} for name in now}

    def frame(self) -> Frame:
        """The current state as host arrays ordered by particle id."""
        layers = {}
        for name, ls in self.state.layers.items():
            ids = ls.particle_id.numpy()
            order = np.argsort(ids)
            fields = {
                "position": ls.particle_position.numpy()[order],
                "velocity": ls.particle_velocity.numpy()[order],
                "pressure": ls.particle_pressure.numpy()[order],
                "density": ls.particle_density.numpy()[order],
                "id": ids[order].astype(np.int32),
            }
            if self.scene.solver.variable_h:
                fields["smoothing_length"] = ls.particle_h.numpy()[order]
            if ls.particle_stress is not None:
                sig = ls.particle_stress.numpy()[order]
                fields["stress"] = sig.reshape(len(sig), 9)
                fields["pressure"] = -np.trace(sig, axis1=1, axis2=2) / 3.0  # mean stress, compression > 0
                fields["plastic_strain"] = ls.particle_plastic_strain.numpy()[order]
                # x - x0 plus the drift's sub-ulp remainder (kernels_water.water_kick_drift)
                fields["displacement"] = (fields["position"] - ls.particle_initial_position.numpy()[order]
                                          + ls.particle_position_residual.numpy()[order])
            if self.solver.coupling is not None and ls.particle_porosity is not None:
                # water in soil: pressure is the pore pressure, density the apparent n rho_w
                n = ls.particle_porosity.numpy()[order]
                fields["porosity"] = n
                fields["mass"] = ls.particle_mass.numpy()[order]
                fields["darcy_flux"] = n[:, None] * fields["velocity"]  # q = n v_w (soil at rest) [m/s]
            layers[name] = fields
        return Frame(step=self.state.step, time=self.state.time_host(), layers=layers,
                     ledger=self.mass_ledger(self._mass_start))

    def output_info(self) -> OutputInfo:
        m = self.model
        infos = []
        for name, lm in m.layers.items():
            mat = {k: v for k, v in vars(lm.material).items()}
            infos.append(LayerInfo(name=name, phase=lm.phase, particle_count=lm.count,
                                   particle_radius=0.5 * m.dx, particle_mass=lm.particle_mass,
                                   smoothing_length=lm.smoothing_length, material=mat))
        cfg = self.scene.solver
        attrs = {f"solver.{k}": (str(v) if isinstance(v, list) else v) for k, v in vars(cfg).items()}
        attrs.update({"warpsph.version": __version__, "device": self.device, "wall_phase": PHASE_WALL})
        nf = max(self.scene.output.frames, 1)
        return OutputInfo(dim=m.dim, layers=infos, wall_position=m.walls.position.numpy(),
                          wall_normal=m.walls.normal.numpy(), wall_radius=0.5 * m.dx,
                          scene_toml=scene_to_toml(self.scene), frames_per_second=nf / self.scene.solver.t_end,
                          attributes=attrs)

    def check_frame(self, frame: Frame):
        """Stop on non-finite values, particles outside the domain (by one support radius) or a
        speed above the guard's bound (``solver.speed_limit``; Solver.speed_limits)."""
        margin = SUPPORT * self.model.h_factor * self.model.dx + 1e-6
        lo = self.model.domain_lo - margin
        hi = self.model.domain_hi + margin
        d = self.model.dim
        limits = dict(zip((lay.name for lay in self.solver.layers), self.solver.speed_limits()))
        for name, f in frame.layers.items():
            # the guard's order (solver.raise_instability): the most upstream quantity first
            for qty in ("position", "stress", "plastic_strain", "density", "pressure", "velocity"):
                if qty not in f:  # stress and plastic strain: soil only
                    continue
                a = f[qty].reshape(len(f[qty]), -1)
                bad = ~np.isfinite(a).all(axis=1)
                if bad.any():
                    k = int(np.argmax(bad))
                    raise InstabilityError(f"layer {name!r}: non-finite {qty} at particle {int(f['id'][k])} "
                                           f"at t = {frame.time:.6g} s (step {frame.step})", layer=name,
                                           particle=int(f["id"][k]), time=frame.time, step=frame.step,
                                           quantity=qty)
            x = f["position"][:, :d]
            out = ((x < lo[:d]) | (x > hi[:d])).any(axis=1)
            if out.any():
                k = int(np.argmax(out))
                raise InstabilityError(f"layer {name!r}: particle {int(f['id'][k])} left the domain at "
                                       f"x = {x[k].tolist()} at t = {frame.time:.6g} s (step {frame.step}); "
                                       f"{int(out.sum())} particle(s) outside", layer=name,
                                       particle=int(f["id"][k]), time=frame.time, step=frame.step,
                                       quantity="position")
            if len(f["velocity"]) and np.linalg.norm(f["velocity"], axis=1).max() > limits[name]:
                raise speed_error(name, f["velocity"], f["id"], limits[name], self.solver.speed_limit_source,
                                  frame.time, frame.step)

    def _write_last_good(self, exc: InstabilityError, out_dir: str, ck):
        """Write the snapshot (the last state that passed the guard) to
        ``<out_dir>/<scene>.last_good.ckpt.h5`` and name it in ``exc``'s message."""
        snap = self._snapshot
        if snap is None:
            return
        if not snap.taken:  # the initial state fails: nothing good to keep
            exc.args = (str(exc) + "; no state passed the guard, so no last good state was written",)
            return
        path = ckp.last_good_path(out_dir, self.scene.scene.name)
        if ck.before_write is not None:
            ck.before_write()  # the frames it counts on disk first, as for a checkpoint
        snap.write(path)
        exc.last_good = path
        exc.args = (str(exc) + _last_good_note(path, snap.time(), snap.step),)

    def run(self, out_dir: str | None = None, frames: int | None = None, t_end: float | None = None,
            usd: bool | None = None, h5: bool | None = None, progress: bool = True,
            stop_after_frame: int | None = None) -> RunSummary:
        """Run to t_end writing ``frames`` frames after the initial one; returns a summary.

        With HDF5 output, checkpoints (``<out_dir>/<scene>.ckpt.h5``) are written between batches of
        steps every ``output.checkpoint_every`` wall seconds and at the end. Ctrl-C (SIGINT) stops the
        run at the next batch with a checkpoint (raises ``warpsph.checkpoint.RunInterrupted``), or
        after the frame when that batch reached the frame's time; one that comes with the last frame
        lets the run complete. The SIGINT handler from before run() is back when it returns or raises;
        ``stop_after_frame=k`` stops it, with a checkpoint, once frame k is written (a run in pieces;
        ``summary.stopped``; :meth:`resume` continues it).
        After :meth:`resume` the run continues from its checkpoint: the arguments default to the
        checkpoint's and must agree with them.
        When the instability guard trips (:class:`~warpsph.solver.InstabilityError`), a run with
        HDF5 output first writes ``<out_dir>/<scene>.last_good.ckpt.h5``, the state at the start
        of the batch of steps that failed (the error's ``last_good``; :meth:`resume` takes it).
        """
        out = self.scene.output
        resume = self._resume
        if resume is not None:
            for key, given, kept in (("out_dir", out_dir, resume.out_dir), ("frames", frames, resume.frames),
                                     ("t_end", t_end, resume.t_end), ("usd", usd, resume.usd), ("h5", h5, resume.h5)):
                same = given is None or (os.path.abspath(given) == os.path.abspath(kept) if key == "out_dir"
                                         else given == kept)
                if not same:
                    raise ConfigError(f"{key} = {given!r}: this run continues a checkpoint with {key} = {kept!r}")
            out_dir, frames, t_end, usd, h5 = resume.out_dir, resume.frames, resume.t_end, resume.usd, resume.h5
        frames = out.frames if frames is None else int(frames)
        t_end = self.scene.solver.t_end if t_end is None else float(t_end)
        if frames < 1:
            raise ConfigError(f"frames = {frames}: must be >= 1")
        if not t_end > 0.0:
            raise ConfigError(f"t_end = {t_end}: must be > 0 [s]")
        usd = out.usd if usd is None else usd
        h5 = out.h5 if h5 is None else h5
        if stop_after_frame is not None and not (h5 and out_dir and 1 <= stop_after_frame < frames):
            raise ConfigError(f"stop_after_frame = {stop_after_frame}: needs HDF5 output to a folder (its checkpoint "
                              f"is what resume continues) and 1 <= stop_after_frame < frames = {frames}")
        k_next = 1 if resume is None else resume.frame_count  # the next frame to write (0: the initial one)
        recorders, paths, ck, lock = [], [], None, None
        if (usd or h5) and out_dir is None:
            raise ConfigError("out_dir: needed to write USD or HDF5 output")
        first = self.frame()
        if out_dir is not None and (usd or h5):
            recorders, paths, ck, lock = open_output(self, out_dir, frames, t_end, usd, h5, k_next, first)
        self._snapshot = ckp.Snapshot(self, ck.point) if ck is not None else None
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=t_end, unit="s", desc=self.scene.scene.name, bar_format=
                       "{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} s [{elapsed}<{remaining}]")
            _bar_to(bar, self.state.time_host())
        t0 = time.perf_counter()
        steps0 = self.state.step
        written = k_next - 1
        stopped = False
        max_steps = self.scene.solver.max_steps
        stop = ckp.StopOnSignal() if ck is not None else contextlib.nullcontext()

        def interrupt():
            ck.write()
            raise ckp.RunInterrupted(f"stopped at t = {self.state.time_host():.6g} s (step {self.state.step}) "
                                     f"after frame {written} of {frames}; checkpoint {ck.path}; continue with "
                                     f"`warpsph run --resume {out_dir}`")

        t_frame = t_end * k_next / frames  # the time of the frame being stepped to

        def after_batch(t):
            if bar is not None:
                _bar_to(bar, t)
            if ck is None:
                return
            if stop.requested:
                if t_frame - t > 1e-6 * self.state.dt_host():  # as _advance: the frame's time not reached
                    interrupt()
                return  # reached: its frame is written first, then the run stops there (or ends)
            if ck.due():
                ck.write()

        try:
            with stop:
                if resume is None:
                    self.check_frame(first)
                    for r in recorders:
                        r.write(first)
                for k in range(k_next, frames + 1):
                    if max_steps and self.state.step >= max_steps:
                        break
                    t_frame = t_end * k / frames
                    self.advance_to(t_frame, on_batch=after_batch)
                    fr = self.frame()
                    self.check_frame(fr)
                    for r in recorders:
                        r.write(fr)
                    written = k
                    if ck is not None:
                        ck.point.frame_count = k + 1
                        if stop.requested and k < frames:  # after the last frame the run is complete
                            interrupt()
                    if stop_after_frame is not None and k >= stop_after_frame and k < frames:
                        stopped = True
                        break
                if ck is not None:
                    ck.write()  # the end, or where a later resume() continues
        except InstabilityError as exc:
            self._write_last_good(exc, out_dir, ck)
            raise
        finally:
            self._resume = None  # consumed: a later run() starts a new output
            self._snapshot = None
            for r in recorders:
                r.close()
            if lock is not None:
                lock.release()
            if bar is not None:
                bar.close()
        wp.synchronize_device(self.device)
        return RunSummary(scene=self.scene.scene.name, device=self.device,
                          particles={n: lm.count for n, lm in self.model.layers.items()},
                          wall_particles=self.model.walls.count, steps=self.state.step - steps0,
                          sim_time=self.state.time_host(), wall_time=time.perf_counter() - t0, frames=written,
                          outputs=paths, ledger=self.mass_ledger(self._mass_start), frames_total=frames,
                          checkpoint=ck.path if ck is not None else "", out_dir=out_dir or "", stopped=stopped)


def _last_good_note(path: str, t: float, step: int) -> str:
    return (f"; the last good state (t = {t:.6g} s, step {step}) is in {path}: continue from it with "
            f"`warpsph run --resume {path}`")


def _bar_to(bar, t):
    bar.n = min(t, bar.total)
    bar.refresh()
