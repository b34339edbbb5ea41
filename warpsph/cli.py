"""Command line: ``warpsph list | show NAME | run SCENE``.

    warpsph list                      names and descriptions of the built-in scenes
    warpsph show NAME                 a built-in scene as TOML (copy, edit, run)
    warpsph run SCENE --out DIR       run a built-in scene or a TOML file
    warpsph run --resume DIR          continue the run in DIR from its last checkpoint
    warpsph run --resume FILE         ... or from a checkpoint file (a <scene>.last_good.ckpt.h5)
    warpsph critical-head SCENE       ramp the head of a sheet-pile scene, print the critical head
    warpsph piping --out DIR          loose against dense sand beside a sheet pile: runs, table, figures
"""

from __future__ import annotations

import argparse
import math
import sys

from .params import ConfigError


def _cmd_list(args) -> int:
    from .scenes import builtin_names, builtin_scene

    names = builtin_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:{width}s}  {builtin_scene(name).scene.description}")
    return 0


def _cmd_show(args) -> int:
    from .scenes import builtin_text

    sys.stdout.write(builtin_text(args.name))
    return 0


def _cmd_run(args) -> int:
    if args.resume is not None:
        return _cmd_resume(args)
    from .scenes import resolve_scene

    if args.scene is None:
        raise ConfigError("run: give a scene (a built-in name or a TOML file), or --resume DIR")
    scene = resolve_scene(args.scene)
    if args.t_end is not None:
        if not args.t_end > 0:
            raise ConfigError(f"--t-end = {args.t_end}: must be > 0 [s]")
        scene.solver.t_end = args.t_end
    if args.frames is not None:
        if args.frames < 1:
            raise ConfigError(f"--frames = {args.frames}: must be >= 1")
        scene.output.frames = args.frames
    if args.usd:
        scene.output.usd = True
    if args.h5 is not None:
        scene.output.h5 = args.h5
    if args.checkpoint_every is not None:
        every = _checkpoint_every(args.checkpoint_every)
        if not scene.output.h5:  # asked for explicitly, so not ignored (the scene's own value is, silently)
            why = "--no-h5" if args.h5 is False else "the scene's output.h5 = false"
            raise ConfigError(f"--checkpoint-every = {every:g}: checkpoints need HDF5 output (--h5), which {why} "
                              "turns off; drop --checkpoint-every or write HDF5")
        scene.output.checkpoint_every = every
    import warp as wp

    wp.config.log_level = wp.LOG_INFO if args.verbose else wp.LOG_WARNING
    from .simulation import Simulation

    sim = Simulation(scene, device=args.device or "cpu", graph=_graph(args))
    summary = sim.run(out_dir=args.out or "out", progress=not args.quiet)
    print(summary.text())
    return 0


def _checkpoint_every(value: float) -> float:
    if not 0.0 <= value <= 1.0e9:
        raise ConfigError(f"--checkpoint-every = {value}: must be >= 0 and <= 1e9 [s]")
    return value


def _cmd_resume(args) -> int:
    """`run --resume DIR [NAME]` or `run --resume FILE`: the scene and the run's frames come from
    the checkpoint."""
    fixed = [flag for flag, value in (("--out", args.out), ("--t-end", args.t_end), ("--frames", args.frames),
                                      ("--usd", args.usd or None), ("--h5/--no-h5", args.h5)) if value is not None]
    if fixed:
        raise ConfigError(f"--resume: {', '.join(fixed)} cannot change a run being continued (the checkpoint "
                          "holds the scene, its frames and outputs)")
    import warp as wp

    wp.config.log_level = wp.LOG_INFO if args.verbose else wp.LOG_WARNING
    from .simulation import Simulation

    sim = Simulation.resume(args.resume, name=args.scene, device=args.device)
    if args.checkpoint_every is not None:
        sim.scene.output.checkpoint_every = _checkpoint_every(args.checkpoint_every)
    if not args.quiet:
        print(f"resuming {sim.scene.scene.name} at t = {sim.state.time_host():.6g} s (step {sim.state.step}, "
              f"frame {sim.resume_point.frame_count - 1} of {sim.resume_point.frames})", flush=True)
    summary = sim.run(progress=not args.quiet)
    print(summary.text())
    return 0


def _cmd_critical_head(args) -> int:
    from .scenes import resolve_scene

    scene = resolve_scene(args.scene)
    _check_dx(args.dx)
    if args.dx is not None:
        scene.solver.dx = args.dx
    if args.threshold is not None and not args.threshold > 0:
        raise ConfigError(f"--threshold = {args.threshold}: must be > 0 [m]")
    from .piping import air_caveat, critical_head, ramp_plan, ramp_scene, reference_or_nan

    ref = reference_or_nan(scene)
    if math.isnan(ref) and (args.h_start is None or args.h_end is None):
        raise ConfigError("--h-start and --h-end are needed: scipy (for the Laplace reference that sets "
                          "their defaults) is not installed")
    h0, h1, ramp_time = ramp_plan(scene, args.h_start, args.h_end, args.ramp_time, args.rate, reference=ref)
    if args.frames is not None:
        if args.frames < 1:
            raise ConfigError(f"--frames = {args.frames}: must be >= 1")
        scene.output.frames = args.frames
    else:
        scene.output.frames = max(scene.output.frames, math.ceil(20 * ramp_time))
    scene = ramp_scene(scene, h0, h1, ramp_time)
    print(f"{scene.scene.name}: H ramps {h0:.4g} -> {h1:.4g} m over {ramp_time:.4g} s "
          f"({(h1 - h0) / ramp_time:.3g} m/s) "
          f"(Terzaghi reference {ref:.4g} m)", flush=True)
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING

    def show(t, h, heave):
        if not args.quiet:
            print(f"t = {t:8.4f} s   H = {h:.4f} m   prism heave = {heave * 1e3:8.3f} mm", flush=True)

    result = critical_head(scene, device=args.device, threshold=args.threshold, progress=show, graph=_graph(args))
    print(result.text())
    caveat = air_caveat(scene)
    if caveat:
        print(caveat)
    return 0


GRAPH_HELP = ("capture the step once as a graph and replay it (on CUDA a CUDA graph, the grids' descriptors "
              "guarded for scenes with several layers: water and soil, water and air); an error for such scenes "
              "with warp < 1.20; default: captured on CUDA, direct launches on the CPU")


def _graph(args):
    """--graph: graph=True for Simulation; without it, the Simulation's own choice (None)."""
    return True if getattr(args, "graph", False) else None


def _check_dx(dx) -> None:
    if dx is not None and not 0.0 < dx < 0.05:
        raise ConfigError(f"--dx = {dx}: must be > 0 and < 0.05 [m]")


def _cmd_piping(args) -> int:
    import os
    import warp as wp

    from .piping import compare_piping

    wp.config.log_level = wp.LOG_INFO if args.verbose else wp.LOG_WARNING
    if args.t_end is not None and not args.t_end > 0:
        raise ConfigError(f"--t-end = {args.t_end}: must be > 0 [s]")
    _check_dx(args.dx)
    os.makedirs(args.out, exist_ok=True)
    report = compare_piping(args.out, device=args.device, t_end=args.t_end, progress=not args.quiet, dx=args.dx,
                            graph=_graph(args))
    print(report)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="warpsph", description="SPH for seepage failure of soil (NVIDIA Warp).")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    s = sub.add_parser("list", help="list the built-in scenes")
    s.set_defaults(func=_cmd_list)
    s = sub.add_parser("show", help="print a built-in scene as a TOML file you can copy and edit")
    s.add_argument("name", help="built-in scene name (see `warpsph list`)")
    s.set_defaults(func=_cmd_show)
    s = sub.add_parser("run", help="run a scene and write its output",
                       description="Run a built-in scene (by name) or a TOML scene file; or, with --resume DIR, "
                                   "continue the run in DIR from its last checkpoint (Ctrl-C stops a run with one).")
    s.add_argument("scene", nargs="?", default=None, help="built-in scene name or path to a .toml scene file "
                   "(with --resume: the scene's name, needed only where DIR holds several checkpoints)")
    s.add_argument("--out", default=None, help="output folder (default: ./out)")
    s.add_argument("--resume", metavar="DIR", default=None, help="continue the run in DIR from its last checkpoint "
                   "(<scene>.ckpt.h5), appending to its HDF5 output; or from a checkpoint file, e.g. the "
                   "<scene>.last_good.ckpt.h5 an instability left")
    s.add_argument("--checkpoint-every", type=float, default=None, metavar="SECONDS",
                   help="wall-clock seconds between checkpoints (overrides output.checkpoint_every, default 600; "
                   "0: after every batch of steps); checkpoints need HDF5 output")
    s.add_argument("--device", default=None, help="cpu (default; with --resume: the checkpoint's), cuda or cuda:N")
    s.add_argument("--t-end", type=float, default=None, help="end time [s] (overrides solver.t_end)")
    s.add_argument("--frames", type=int, default=None, help="output frames after the first (overrides output.frames)")
    s.add_argument("--usd", action="store_true", help="also write a USD point-cloud animation (.usdc)")
    s.add_argument("--h5", dest="h5", action="store_true", default=None, help="write HDF5 frames (default on)")
    s.add_argument("--no-h5", dest="h5", action="store_false", help="do not write HDF5")
    s.add_argument("--graph", action="store_true", help=GRAPH_HELP)
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--verbose", action="store_true", help="show Warp's messages (kernel compilation, devices)")
    s.set_defaults(func=_cmd_run)
    s = sub.add_parser("critical-head", help="ramp the head difference of a sheet-pile scene and print the "
                       "critical head with Terzaghi's reference",
                       description="Runs the scene's reservoir ramp; onset = the heave of Terzaghi's prism "
                                   "downstream of the pile exceeds the threshold (warpsph.piping).")
    s.add_argument("scene", help="built-in scene name or path to a .toml scene file (with a [reservoir] ramp)")
    s.add_argument("--device", default="cpu", help="cpu (default), cuda or cuda:N")
    s.add_argument("--h-start", type=float, default=None, help="head difference at t = 0 [m] (default 0.9 x the "
                   "Terzaghi reference)")
    s.add_argument("--h-end", type=float, default=None, help="head difference at the ramp's end [m] (default 1.4 x, "
                   "or as far as the downstream reservoir's depth allows)")
    s.add_argument("--rate", type=float, default=None, help="rate of the head difference [m/s] (default 0.020: "
                   "faster ramps overshoot the onset, benchmarks/RESULTS.md); sets the ramp's duration")
    s.add_argument("--ramp-time", type=float, default=None, help="ramp duration [s] instead of --rate")
    s.add_argument("--frames", type=int, default=None, help="checks of the heave along the ramp (default: 20 per "
                   "second of ramp, at least output.frames)")
    s.add_argument("--threshold", type=float, default=None, help="onset heave [m] (default: D/150, 0.5 mm for the "
                   "built-in scenes)")
    s.add_argument("--dx", type=float, default=None, help="particle spacing [m] (default: the scene's)")
    s.add_argument("--graph", action="store_true", help=GRAPH_HELP)
    s.add_argument("--quiet", action="store_true", help="no per-frame lines")
    s.set_defaults(func=_cmd_critical_head)
    s = sub.add_parser("piping", help="the paper's result: sheet-pile-loose against sheet-pile-dense at one head",
                       description="Runs the built-in scenes sheet-pile-loose and sheet-pile-dense (same tank, same "
                                   "head difference), writes their HDF5 output, a table (piping.md) and figures "
                                   "(piping.png: displacement and pore-water velocity; head_dense.png: head "
                                   "contours against the Laplace solution).")
    s.add_argument("--out", default="out", help="output folder (default: ./out)")
    s.add_argument("--device", default="cpu", help="cpu (default), cuda or cuda:N")
    s.add_argument("--t-end", type=float, default=None, help="end time [s] of both runs (default: the scenes')")
    s.add_argument("--dx", type=float, default=None, help="particle spacing [m] of both runs (default: the "
                   "scenes', 5 mm; 1.25 mm gives 1.3e5 particles; dx must divide the pile's 5 mm)")
    s.add_argument("--graph", action="store_true", help=GRAPH_HELP)
    s.add_argument("--quiet", action="store_true", help="no progress bars")
    s.add_argument("--verbose", action="store_true", help="show Warp's messages")
    s.set_defaults(func=_cmd_piping)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"warpsph: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        from .checkpoint import RunInterrupted

        detail = f": {exc}" if isinstance(exc, RunInterrupted) else ""
        print(f"warpsph: interrupted{detail}", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001
        from .solver import InstabilityError

        if isinstance(exc, InstabilityError):
            print(f"warpsph: run stopped: {exc}", file=sys.stderr)
            return 3
        raise


if __name__ == "__main__":
    sys.exit(main())
