"""Checkpoints: everything a run needs to continue bit for bit, in one HDF5 file.

:class:`~warpsph.simulation.Simulation` writes ``<out>/<scene>.ckpt.h5`` every
``output.checkpoint_every`` wall seconds (at the first boundary between two
batches of steps after that), when the run ends and when it is stopped with
Ctrl-C; ``Simulation.resume(out)`` (``warpsph run --resume out``) continues
from it. A checkpoint is written to ``<scene>.ckpt.h5.tmp``, flushed to disk
(fsync) and renamed over the previous one (``os.replace``), so a run killed at
any moment leaves the last complete checkpoint.

Layout (every array as the raw device array, in its current, cell-sorted
particle order, so the next step sums over neighbours in the same order)::

    attrs                         format, version, warpsph.version, scene_toml, device,
                                  step, initialized, frame_count, frames, t_end, usd, h5,
                                  wall_time (seconds since the epoch)
    /state/time (1,) float64      simulated time [s]
    /state/dt   (1,) float32      the next step's dt [s] (the state's arrays are float64 in the
                                  float64 copy of benchmarks/float64_build.py; resume checks the dtypes)
    /state/layers/<layer>/<name>  every array of LayerState (particle_*, wall_*,
                                  stress_grad_prev.0/.1/.2)
    /solver/stats                 max |v|, max |a|, guard flag of the last step (the
                                  next dt is computed from them)
    /solver/t_stop                the stop time of the current advance [s]
    /solver/layers/<layer>/damping_on  soil: local damping on (1) or off (0);
                                  attrs damping_ended, damping_armed (the switch's state)
    /reservoir/cursor, /reservoir/moved  the reservoirs' next column and moved mass [kg]
    /ledger                       attrs: the mass ledger's start per layer [kg]

``frame_count`` is the number of frames in the HDF5 output when the checkpoint
was written (the initial frame included); ``frames`` and ``t_end`` fix the
frame times t_k = t_end k / frames.

The last good state: while a run with HDF5 output steps, :class:`Snapshot` keeps a device
copy of these arrays taken at the start of every batch of steps (``wp.copy``, between
steps: the step itself stays free of allocation and host reads), i.e. of the last state that
passed the instability guard. When the guard trips, the snapshot is written in this format
to ``<scene>.last_good.ckpt.h5``; ``warpsph run --resume <that file>`` continues from it.
:func:`find_checkpoint` never picks it for a folder (a folder's checkpoint is the regular one).

Why a resumed run is exact: checkpoints are taken between batches of steps only,
where the state is complete. The neighbour grids are rebuilt from the positions
at every step (and every reorder), so only the arrays above carry over; restored
in their stored order, every neighbour sum runs in the same order. The next
``advance_to`` recomputes dt from (time, stats, t_stop), which gives the value the
uninterrupted run held, so the batches (and the per-batch damping check) start
at the same steps. Some stored arrays are recomputed before the next step reads
them (the density rate, ``stress_grad_prev``, dt); they are kept so that the file
is the whole state. Not stored: the hash grids, scratch arrays and the CUDA graph
(rebuilt). Bit for bit holds on the CPU, where Warp runs kernels serially, with
the same Warp build and BATCH_MAX; on CUDA the reservoirs' atomic counters make
the order of moved particles vary between runs, resumed or not.
"""

from __future__ import annotations

import glob
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, fields

import h5py
import numpy as np
import warp as wp

from . import PRECISION, __version__
from .config import scene_to_toml
from .io.hdf5 import LIBVER, fsync_path
from .params import ConfigError

SUFFIX = ".ckpt.h5"
"""File name ending of a checkpoint: ``<scene>.ckpt.h5`` next to ``<scene>.h5``."""

LAST_GOOD = ".last_good" + SUFFIX
"""File name ending of the last good state an instability left: ``<scene>.last_good.ckpt.h5``."""

FORMAT, VERSION = "warpsph-checkpoint", 4  # 2: water pore_grad (scratch) replaced porosity_grad;
# 3: particle_position_residual (the compensated drift); 4: particle_density_residual (the fluids'
# compensated density update)


@dataclass
class RunPoint:
    """Where a run stands in its output: what a resumed run needs besides the state."""

    out_dir: str
    frame_count: int  # frames in the HDF5 file (the initial one included)
    frames: int  # frames after the initial one in the whole run
    t_end: float  # [s]
    h5: bool = True
    usd: bool = False


def checkpoint_path(out_dir: str, name: str) -> str:
    """The checkpoint of scene ``name`` in ``out_dir``."""
    return os.path.join(out_dir, name + SUFFIX)


def last_good_path(out_dir: str, name: str) -> str:
    """The last good state of scene ``name`` in ``out_dir`` (written when the guard trips)."""
    return os.path.join(out_dir, name + LAST_GOOD)


def find_checkpoint(out_dir: str, name: str | None = None) -> str:
    """The checkpoint in ``out_dir`` (of scene ``name`` where several are there); ``out_dir``
    may also be a checkpoint file itself (e.g. a ``<scene>.last_good.ckpt.h5``)."""
    if os.path.isfile(out_dir) and out_dir.endswith(SUFFIX):
        return out_dir
    if not os.path.isdir(out_dir):
        raise ConfigError(f"resume: {out_dir!r} is neither a folder nor a checkpoint file (*{SUFFIX})")
    if name is not None:
        path = checkpoint_path(out_dir, name)
        if not os.path.isfile(path):
            raise ConfigError(f"resume: no checkpoint {path!r}{_last_good_hint(out_dir)}")
        return path
    found = sorted(p for p in glob.glob(os.path.join(glob.escape(out_dir), "*" + SUFFIX)) if not p.endswith(LAST_GOOD))
    if not found:
        raise ConfigError(f"resume: no checkpoint (*{SUFFIX}) in {out_dir!r}{_last_good_hint(out_dir)}")
    if len(found) > 1:
        names = ", ".join(os.path.basename(p)[: -len(SUFFIX)] for p in found)
        raise ConfigError(f"resume: {out_dir!r} holds checkpoints of several scenes ({names}); name one")
    return found[0]


def _last_good_hint(out_dir: str) -> str:
    found = sorted(glob.glob(os.path.join(glob.escape(out_dir), "*" + LAST_GOOD)))
    return f"; a last good state is there: resume it with --resume {found[0]}" if found else ""


SCRATCH = ("pore_grad", "drag_weight", "density_grad")  # written and read within one step: not state


def _device_arrays(sim) -> dict[str, wp.array]:
    """The device arrays a step reads from the previous one, by their path in the file."""
    out = {"state/time": sim.state.time, "state/dt": sim.state.dt, "solver/stats": sim.solver.stats,
           "solver/t_stop": sim.solver.t_stop}
    for name, ls in sim.state.layers.items():
        for f in fields(ls):
            value = getattr(ls, f.name)
            if f.name in SCRATCH:
                continue
            if isinstance(value, wp.array):
                out[f"state/layers/{name}/{f.name}"] = value
            elif isinstance(value, tuple):
                for k, arr in enumerate(value):
                    out[f"state/layers/{name}/{f.name}.{k}"] = arr
    for lay in sim.solver.layers:
        if getattr(lay, "damping_on", None) is not None:
            out[f"solver/layers/{lay.name}/damping_on"] = lay.damping_on
    if sim.reservoirs is not None:
        out["reservoir/cursor"] = sim.reservoirs._cursor
        out["reservoir/moved"] = sim.reservoirs.moved
    return out


def checkpoint_bytes(sim) -> int:
    """Size of one checkpoint of ``sim`` [bytes] (the arrays; the header adds a few kB)."""
    return sum(int(a.capacity) for a in _device_arrays(sim).values())


def _host_state(sim) -> dict:
    """What a checkpoint holds besides the device arrays: the step counter, the initialised
    flag and each soil layer's damping switch (ended, armed)."""
    damping = {lay.name: (bool(getattr(lay, "damping_ended", False)), bool(getattr(lay, "damping_armed", False)))
               for lay in sim.solver.layers if getattr(lay, "damping_on", None) is not None}
    return {"step": int(sim.state.step), "initialized": bool(sim.state.initialized), "damping": damping}


def write_checkpoint(sim, path: str, point: RunPoint) -> None:
    """Write ``sim``'s state and ``point`` to ``path`` atomically (temporary file, fsync, rename)."""
    arrays = {key: arr.numpy() for key, arr in _device_arrays(sim).items()}  # host copies (one sync)
    _write(sim, path, point, arrays, _host_state(sim))


def _write(sim, path: str, point: RunPoint, arrays: dict, host: dict) -> None:
    tmp = path + ".tmp"
    try:
        with h5py.File(tmp, "w", libver=LIBVER) as f:
            a = f.attrs
            a["format"], a["version"], a["warpsph.version"] = FORMAT, VERSION, __version__
            a["scene_toml"] = scene_to_toml(sim.scene)
            a["device"] = sim.device
            a["step"] = host["step"]
            a["initialized"] = host["initialized"]
            a["frame_count"], a["frames"], a["t_end"] = int(point.frame_count), int(point.frames), float(point.t_end)
            a["h5"], a["usd"] = bool(point.h5), bool(point.usd)
            a["wall_time"] = time.time()
            for key, value in arrays.items():
                f.create_dataset(key, data=value)
            for name, (ended, armed) in host["damping"].items():
                g = f[f"solver/layers/{name}"]
                g.attrs["damping_ended"], g.attrs["damping_armed"] = ended, armed
            ledger = f.create_group("ledger")
            for name, m in sim._mass_start.items():
                ledger.attrs[name] = float(m)
        fsync_path(tmp)
        os.replace(tmp, path)
        fsync_path(os.path.dirname(os.path.abspath(path)))
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


@dataclass
class Checkpoint:
    """A checkpoint read back: the scene, where the run stood, and the arrays."""

    path: str
    scene_toml: str
    device: str
    step: int
    initialized: bool
    point: RunPoint
    arrays: dict  # path in the file -> np.ndarray
    damping: dict  # layer -> (damping_ended, damping_armed)
    mass_start: dict  # layer -> [kg]

    @property
    def time(self) -> float:
        return float(self.arrays["state/time"][0])


def read_checkpoint(path: str) -> Checkpoint:
    """Read a checkpoint written by :func:`write_checkpoint`."""
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ConfigError(f"resume: cannot read the checkpoint {path!r} ({exc})") from None
    with f:
        a = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        if a.get("format") != FORMAT or int(a.get("version", -1)) != VERSION:
            raise ConfigError(f"resume: {path!r} is not a warpsph checkpoint of version {VERSION}")
        arrays = {}
        f.visititems(lambda key, obj: arrays.__setitem__(key, obj[()]) if isinstance(obj, h5py.Dataset) else None)
        damping = {}
        if "solver/layers" in f:
            for name, g in f["solver/layers"].items():
                damping[name] = (bool(g.attrs["damping_ended"]), bool(g.attrs["damping_armed"]))
        mass_start = {k: float(v) for k, v in f["ledger"].attrs.items()}
    point = RunPoint(out_dir=os.path.dirname(os.path.abspath(path)), frame_count=int(a["frame_count"]),
                     frames=int(a["frames"]), t_end=float(a["t_end"]), h5=bool(a["h5"]), usd=bool(a["usd"]))
    return Checkpoint(path=path, scene_toml=str(a["scene_toml"]), device=str(a["device"]), step=int(a["step"]),
                      initialized=bool(a["initialized"]), point=point, arrays=arrays, damping=damping,
                      mass_start=mass_start)


def restore(sim, ck: Checkpoint) -> None:
    """Copy a checkpoint into ``sim`` (built from the checkpoint's scene), keeping array identities."""
    target = _device_arrays(sim)
    if set(target) != set(ck.arrays):
        diff = sorted(set(target) ^ set(ck.arrays))
        raise ConfigError(f"resume: the checkpoint {ck.path!r} does not match its scene (arrays {diff[:4]})")
    for key, arr in target.items():
        data, now = ck.arrays[key], arr.numpy()
        if data.shape != now.shape:
            raise ConfigError(f"resume: {key} in {ck.path!r} has shape {data.shape}, the scene needs "
                              f"{now.shape}")
        if data.dtype != now.dtype:  # e.g. a float32 run resumed by the float64 copy (warpsph.PRECISION)
            raise ConfigError(f"resume: {key} in {ck.path!r} is {data.dtype}, this build's state is {now.dtype} "
                              f"(warpsph.PRECISION = {PRECISION!r}); resume it with the build that wrote it")
        arr.assign(np.ascontiguousarray(data))
    sim.state.step = ck.step
    sim.state.initialized = ck.initialized
    for lay in sim.solver.layers:
        if lay.name in ck.damping:
            lay.damping_ended, lay.damping_armed = ck.damping[lay.name]
    sim._mass_start = dict(ck.mass_start)
    wp.synchronize_device(sim.device)


class Snapshot:
    """A device copy of everything a checkpoint holds, for the last good state of a run.

    The copies are allocated once (``__init__``, before the first step); :meth:`take`
    fills them with ``wp.copy`` (device to device, no host synchronisation) and records the
    host-side counters; :meth:`restore` copies them back into the live state (array
    identities kept, so a captured graph stays valid); :meth:`write` writes them as a
    checkpoint. Memory: one more copy of the state (:func:`checkpoint_bytes`).
    """

    def __init__(self, sim, point: RunPoint | None = None):
        self.sim = sim
        self.point = point  # the run's output position: its frame_count is recorded at take()
        self._live = _device_arrays(sim)
        self._copy = {key: wp.empty_like(arr) for key, arr in self._live.items()}
        self.host = None  # None until the first take()
        self.frame_count = 0

    @property
    def taken(self) -> bool:
        return self.host is not None

    @property
    def step(self) -> int:
        return self.host["step"] if self.host is not None else -1

    def take(self) -> None:
        for key, arr in self._live.items():
            wp.copy(self._copy[key], arr)
        self.host = _host_state(self.sim)
        self.frame_count = self.point.frame_count if self.point is not None else 0

    def restore(self) -> None:
        for key, arr in self._live.items():
            wp.copy(arr, self._copy[key])
        sim, host = self.sim, self.host
        sim.state.step = host["step"]
        sim.state.initialized = host["initialized"]
        for lay in sim.solver.layers:
            if lay.name in host["damping"]:
                lay.damping_ended, lay.damping_armed = host["damping"][lay.name]

    def time(self) -> float:
        return float(self._copy["state/time"].numpy()[0])

    def write(self, path: str) -> None:
        """The snapshot as a checkpoint (atomically), at the frame count it was taken with."""
        p = self.point
        point = RunPoint(out_dir=p.out_dir, frame_count=self.frame_count, frames=p.frames, t_end=p.t_end,
                         h5=p.h5, usd=p.usd)
        _write(self.sim, path, point, {key: arr.numpy() for key, arr in self._copy.items()}, self.host)


class Checkpointer:
    """Writes the checkpoints of one run: when due (every ``output.checkpoint_every``
    wall seconds of the scene; 0 = at every batch boundary), on request, and at the end."""

    def __init__(self, sim, path: str, point: RunPoint, before_write=None):
        self.sim = sim
        self.path = path
        self.point = point
        self.before_write = before_write  # e.g. fsync the HDF5 frames the checkpoint counts
        self.count = 0
        self._last = time.perf_counter()

    def due(self) -> bool:
        return time.perf_counter() - self._last >= self.sim.scene.output.checkpoint_every

    def write(self) -> None:
        if self.before_write is not None:
            self.before_write()
        write_checkpoint(self.sim, self.path, self.point)
        self.count += 1
        self._last = time.perf_counter()


class RunInterrupted(KeyboardInterrupt):
    """The run stopped on Ctrl-C (SIGINT) after writing a checkpoint and its frames."""


class StopOnSignal:
    """While active (a context manager), the first SIGINT only asks the run to stop
    (``requested``): it stops at the next boundary between batches of steps, after
    a checkpoint; a second SIGINT stops at once (KeyboardInterrupt). On leaving, however
    the block ends, and on that second SIGINT, the handler from before is put back. Outside
    the main thread signals cannot be caught, and a handler set outside Python (getsignal
    gives None) could not be put back: then nothing changes."""

    def __init__(self):
        self.requested = False
        self._old = None  # the handler to put back; None: none of ours is installed

    def _handle(self, signum, frame):
        if self.requested:
            self._restore()  # first, so that a KeyboardInterrupt raised anywhere leaves it back
            raise KeyboardInterrupt
        self.requested = True
        print("\nwarpsph: stopping after this batch of steps, with a checkpoint (Ctrl-C again: at once)",
              file=sys.stderr, flush=True)

    def _restore(self):
        old, self._old = self._old, None
        if old is not None:
            signal.signal(signal.SIGINT, old)

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            old = signal.getsignal(signal.SIGINT)
            if old is not None:
                self._old = old
                signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc):
        self._restore()
