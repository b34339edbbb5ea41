"""Checkpoint and restart (warpsph.checkpoint), Ctrl-C and SIGKILL, output-folder checks.

The reference is the uninterrupted run: a run stopped (after a frame, in the
middle of a frame, by SIGINT or by SIGKILL) and resumed from its checkpoint must
take the same steps on the same data, so on the CPU (Warp kernels run serially
there: every sum and atomic in the same order) every frame of its HDF5 output,
its mass ledger and its whole device state at the end (the final checkpoint's
arrays) equal the reference's bit for bit; the tolerance is zero. Scenes are cut
to a few hundred steps: water (hydrostatic, dam-break), water in soil
(submerged-soil, its damping ended by the speed switch mid-run) and a sheet pile
with head-controlled reservoirs moving water and damping ended by time
(sheet-pile-loose at its dx of 5 mm, which piping.check_lattice allows), and the three
layers of air-escape.
"""

import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import warpsph
from warpsph import checkpoint as ckp
from warpsph import simulation
from warpsph.cli import main
from warpsph.io import load_h5
from warpsph.params import ConfigError
from warpsph.simulation import Simulation


GPU_RTOL = 1e-5
"""Largest difference a resumed CUDA run may show against an uninterrupted one, relative to the
field's largest magnitude: 100 float32 roundings (eps 6e-8). These two scenes have no atomic
sums whose order varies, so the GPU runs are expected to agree exactly as well."""


def _scene(name, t_end, frames, every=0.0, **soil):
    sc = warpsph.builtin_scene(name)
    sc.solver.t_end = t_end
    sc.output.frames = frames
    sc.output.checkpoint_every = every
    for key, value in soil.items():
        setattr(sc.soil, key, value)
    return sc


def _assert_same_output(dir_a, dir_b, name, frames):
    """Both folders hold the same frames (every field, the ledger) and the same final state."""
    ra, rb = load_h5(os.path.join(dir_a, name + ".h5")), load_h5(os.path.join(dir_b, name + ".h5"))
    assert len(ra) == len(rb) == frames + 1
    np.testing.assert_array_equal(ra.times, rb.times)
    np.testing.assert_array_equal(ra.steps, rb.steps)
    for layer in ra.layers:
        fields = sorted(ra._groups[layer][1])
        assert fields == sorted(rb._groups[layer][1])
        for f in fields:
            np.testing.assert_array_equal(ra.field(layer, f), rb.field(layer, f), err_msg=f"{layer}.{f}")
        for key, series in ra.ledgers[layer].items():
            np.testing.assert_array_equal(series, rb.ledgers[layer][key])
    ca = ckp.read_checkpoint(ckp.checkpoint_path(dir_a, name))
    cb = ckp.read_checkpoint(ckp.checkpoint_path(dir_b, name))
    assert sorted(ca.arrays) == sorted(cb.arrays) and ca.step == cb.step
    for key in ca.arrays:  # every device array a step carries over, in its particle order
        np.testing.assert_array_equal(ca.arrays[key], cb.arrays[key], err_msg=key)
    assert ca.damping == cb.damping and ca.mass_start == cb.mass_start
    return ra, ca


def test_resume_after_a_frame_equals_uninterrupted_water(tmp_path):
    """dam-break, 4 frames (270 steps): stopped after frame 2 and resumed, HDF5 and USD equal
    the uninterrupted run's; resuming the finished run again adds nothing."""
    from pxr import Usd, UsdGeom

    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    Simulation(_scene("dam-break", 0.02, 4, every=600.0), "cpu").run(out_dir=a, usd=True, progress=False)
    part = Simulation(_scene("dam-break", 0.02, 4, every=600.0), "cpu").run(out_dir=b, usd=True, progress=False,
                                                                          stop_after_frame=2)
    assert part.frames == 2 and "--resume" in part.text()
    assert len(load_h5(os.path.join(b, "dam-break.h5"))) == 3
    sim = Simulation.resume(b)
    assert sim.resume_point.frame_count == 3 and sim.state.step == part.steps
    rest = sim.run(progress=False)
    assert rest.frames == 4 and rest.steps > 0
    run, _ = _assert_same_output(a, b, "dam-break", 4)
    stages = [Usd.Stage.Open(os.path.join(d, "dam-break.usdc")) for d in (a, b)]
    for k in range(5):
        pa, pb = (np.array(UsdGeom.Points(s.GetPrimAtPath("/World/water")).GetPointsAttr().Get(k)) for s in stages)
        np.testing.assert_array_equal(pa, pb)
        np.testing.assert_array_equal(pb, run.frame(k).layers["water"]["position"])
    again = Simulation.resume(b).run(progress=False)
    assert again.steps == 0 and len(load_h5(os.path.join(b, "dam-break.h5"))) == 5


def test_resume_equals_uninterrupted_coupled_with_reservoirs(tmp_path):
    """sheet-pile-loose (water + soil, plate, reservoirs every 5 steps with the downstream level
    1 cm under the water and falling 5 mm per ms, so water is moved before and after the stop and
    the fill cursor is off column 0; damping ends at
    t = 0.0015 s, before the stop): stopped after frame 2 of 4, resumed, equal bit for bit."""
    def scene():
        sc = _scene("sheet-pile-loose", 0.004, 4, every=600.0, damping_time=0.0015)
        sc.reservoir.level, sc.reservoir.every = 0.24, 5
        sc.reservoir.level_end, sc.reservoir.ramp_time = 0.22, 0.004  # a row more to move every ms
        sc.reservoir.upstream = [0.0, 0.19]  # 38 columns: the 2 x 39 particles moved first leave the cursor at 2
        return sc

    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    Simulation(scene(), "cpu").run(out_dir=a, progress=False)
    Simulation(scene(), "cpu").run(out_dir=b, progress=False, stop_after_frame=2)
    stopped = ckp.read_checkpoint(ckp.checkpoint_path(b, "sheet-pile-loose"))
    assert stopped.damping["soil"][0] and stopped.arrays["solver/layers/soil/damping_on"][0] == 0.0  # ended
    assert stopped.arrays["reservoir/moved"][0] > 0.0 and stopped.arrays["reservoir/cursor"][0] > 0
    Simulation.resume(b).run(progress=False)
    run, final = _assert_same_output(a, b, "sheet-pile-loose", 4)
    assert final.arrays["reservoir/moved"][0] > stopped.arrays["reservoir/moved"][0] > 0.0  # water was moved
    assert run.ledgers["water"]["in"][-1] == final.arrays["reservoir/moved"][0]


@pytest.mark.parametrize("name,dx,t_end,layers", [
    # water, air and rigid soil: both soil couplings and the interface pairs in the pores (~130 steps)
    ("air-escape", 0.01, 0.004, ["air", "soil", "water"]),
    # water, air and deforming soil (damped, then free), reservoirs: the whole three-layer step
    ("sheet-pile-air", 0.01, 0.003, ["air", "soil", "water"]),
    # soil alone (stress, plastic strain, the collapse's free surface)
    ("column-collapse", 0.005, 0.01, ["soil"]),
    # water and air at 1000:1, no soil
    ("air-pocket", 0.01, 0.004, ["air", "water"]),
])
def test_resume_equals_uninterrupted_for_every_layer_set(tmp_path, name, dx, t_end, layers):
    """Stopped after frame 2 of 4 and resumed: every frame, the ledgers of every layer and the final
    state equal the uninterrupted run's bit for bit, for three layers (rigid and deforming soil), soil
    alone and water + air."""
    def scene():
        sc = _scene(name, t_end, 4, every=600.0)
        sc.solver.dx = dx
        if sc.soil is not None and sc.soil.damping > 0.0:
            sc.soil.damping_time = 0.4 * t_end  # the damping ends before the stop
        return sc

    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    Simulation(scene(), "cpu").run(out_dir=a, progress=False)
    Simulation(scene(), "cpu").run(out_dir=b, progress=False, stop_after_frame=2)
    Simulation.resume(b).run(progress=False)
    run, final = _assert_same_output(a, b, name, 4)
    assert sorted(run.layers) == layers
    assert final.step > 0


def _speed_switch_inside_frame_3(speeds, frame=0.0025):
    """The threshold v_stop of the soil's damping switch that, on the batch-end speeds
    [(t, v_max)] of a run, arms (v >= v_stop) and then ends (v < v_stop) at a batch end inside
    frame 3 (2 frame < t < 3 frame, the last armed batch end inside it too), with the largest
    relative margin to every speed it is compared with; None if no threshold does."""
    best, best_margin = None, 0.0
    vs = sorted({v for _, v in speeds})
    for lo, hi in zip(vs, vs[1:]):
        c = 0.5 * (lo + hi)
        armed = next((i for i, (_, v) in enumerate(speeds) if v >= c), None)
        if armed is None:
            continue
        end = next((j for j in range(armed + 1, len(speeds)) if speeds[j][1] < c), None)
        if end is None or not (2 * frame + 1e-7 < speeds[end - 1][0] and speeds[end][0] < 3 * frame - 1e-7):
            continue
        margin = min(abs(v - c) for _, v in speeds[:end + 1]) / c
        if margin > best_margin:
            best, best_margin = c, margin
    return best


def test_resume_mid_frame_drops_later_frames(tmp_path, monkeypatch):
    """submerged-soil with 12-step batches (~4 per frame) and a checkpoint after every batch; its
    damping ends once the soil's largest speed, having risen above v_stop, falls below it. v_stop
    is chosen from a probe run's batch-end speeds so that the switch ends the damping inside frame
    3 (_speed_switch_inside_frame_3: the speed spikes to 1.5e-4 m/s in the first batch, rises to
    ~2e-4 m/s by 3.9 ms and falls below 1.6e-4 by 6.4 ms; v_stop ~1.64e-4 with a margin of 2.4 % to
    every batch end's speed, where a fixed value set by hand broke with each change of the physics). The run goes on to its
    end; then the last checkpoint before the switch, inside frame 3 with the switch armed, is put
    back and resumed: the frames written after it are dropped and written again (5 frames, not 7),
    and all equal the uninterrupted run's (a lost 'armed' would leave the damping on)."""
    monkeypatch.setattr(simulation, "BATCH_MAX", 12)

    def scene_at(v_stop):
        sc = _scene("submerged-soil", 0.01, 4, damping_time=0.0, damping_until_speed=v_stop)
        # the plain WCSPH forms, whose soil speed rises and falls inside the run (with the seepage
        # forms it stays at ~2.3e-4 m/s to 0.01 s); this tests the restart
        sc.water.diffusion_correction, sc.water.pore_pressure_gradient = "hydrostatic", "symmetric"
        return sc

    probe = Simulation(scene_at(1e9), "cpu")  # never armed: records the speeds
    speeds = []
    probe_switch = probe._damping_by_speed

    def record():
        speeds.append((probe.state.time_host(), float(probe.solver.stats.numpy()[probe.solver.layers[1].stats_offset])))
        probe_switch()

    probe._damping_by_speed = record
    probe.run(out_dir=str(tmp_path / "probe"), progress=False)
    v_stop = _speed_switch_inside_frame_3(speeds)
    assert v_stop is not None, speeds
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    Simulation(scene_at(v_stop), "cpu").run(out_dir=a, progress=False)
    saved = str(tmp_path / "early.ckpt.h5")
    write = ckp.write_checkpoint

    def keep_one(sim, path, point):
        write(sim, path, point)
        soil = sim.solver.layers[1]
        if getattr(soil, "damping_armed", False) and not getattr(soil, "damping_ended", False):
            shutil.copy(path, saved)  # the last one before the switch: inside frame 3

    monkeypatch.setattr(ckp, "write_checkpoint", keep_one)
    Simulation(scene_at(v_stop), "cpu").run(out_dir=b, progress=False)
    monkeypatch.setattr(ckp, "write_checkpoint", write)
    early = ckp.read_checkpoint(saved)
    assert early.point.frame_count == 3 and 0.005 + 1e-7 < early.time < 0.0075 - 1e-7
    assert early.damping["soil"] == (False, True)  # armed, not ended
    assert len(load_h5(os.path.join(b, "submerged-soil.h5"))) == 5
    os.replace(saved, ckp.checkpoint_path(b, "submerged-soil"))
    Simulation.resume(b).run(progress=False)
    _, final = _assert_same_output(a, b, "submerged-soil", 4)
    assert final.damping["soil"][0] and final.arrays["solver/layers/soil/damping_on"][0] == 0.0  # it ended


@pytest.mark.parametrize("name,t_end", [("dam-break", 0.02), ("submerged-soil", 0.01), ("air-escape", 0.004),
                                        ("sheet-pile-air", 0.003)])
def test_resume_on_gpu_agrees(tmp_path, device, name, t_end):
    """On CUDA (steps as captured graphs where the capture is on by default): stopped after
    frame 2 of 4 and resumed on the GPU, every frame agrees with the uninterrupted GPU run to
    GPU_RTOL of each field's scale, ids exactly (the CPU cases above are exact)."""
    if device == "cpu":
        pytest.skip("the CPU runs are compared bit for bit above")
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    Simulation(_scene(name, t_end, 4, every=600.0), device).run(out_dir=a, progress=False)
    Simulation(_scene(name, t_end, 4, every=600.0), device).run(out_dir=b, progress=False, stop_after_frame=2)
    Simulation.resume(b).run(progress=False)
    ra, rb = load_h5(os.path.join(a, name + ".h5")), load_h5(os.path.join(b, name + ".h5"))
    assert len(ra) == len(rb) == 5
    np.testing.assert_array_equal(ra.steps, rb.steps)
    for layer in ra.layers:
        for f in ra._groups[layer][1]:
            x, y = ra.field(layer, f).astype(np.float64), rb.field(layer, f)
            scale = float(np.max(np.abs(x))) if x.size else 0.0
            np.testing.assert_allclose(y, x, rtol=0, atol=GPU_RTOL * scale, err_msg=f"{layer}.{f}")


@pytest.fixture(scope="module")
def hydrostatic_reference(tmp_path_factory):
    """The uninterrupted hydrostatic run the CLI tests stop and resume: 0.5 s, 20 frames (1350 steps)."""
    out = str(tmp_path_factory.mktemp("reference"))
    Simulation(_scene("hydrostatic", 0.5, 20, every=600.0), "cpu").run(out_dir=out, progress=False)
    return out


def _start_and_signal(out, sig, frames_before=3, while_live=None, scene="hydrostatic", name="hydrostatic",
                      extra=("--t-end", "0.5", "--frames", "20")):
    """Start `warpsph run SCENE` in a subprocess, wait for a checkpoint and some frames, signal it
    (``while_live(out)``: called first, while the run is still writing)."""
    cmd = [sys.executable, "-m", "warpsph.cli", "run", scene, "--out", out, *extra, "--checkpoint-every", "0",
           "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    h5, ck = os.path.join(out, name + ".h5"), ckp.checkpoint_path(out, name)
    deadline = time.monotonic() + 120.0
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if os.path.exists(ck):
                try:
                    if len(load_h5(h5)) >= frames_before:
                        break
                except OSError:  # the writer is between two opens of the file
                    pass
            time.sleep(0.005)
        assert proc.poll() is None, "the run ended before it could be signalled"
        if while_live is not None:
            while_live(out)
            assert proc.poll() is None, "the run ended before it could be signalled"
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err


def test_sigkill_keeps_checkpoint_and_frames_then_resume_completes(tmp_path, hydrostatic_reference, capsys):
    """SIGKILL mid-run: the last checkpoint loads, every frame written is readable and equals the
    reference's; `warpsph run --resume` then completes the run, equal to the reference bit for bit."""
    out = str(tmp_path / "killed")
    refused = []

    def resume_while_live(folder):  # the live run's lock: --resume (or a fresh run) there is refused
        h5 = os.path.join(folder, "hydrostatic.h5")
        before = os.stat(h5).st_ino
        for argv in (["run", "--resume", folder, "--quiet"], ["run", "hydrostatic", "--out", folder, "--quiet"]):
            refused.append((main(argv), capsys.readouterr().err))
        assert os.stat(h5).st_ino == before  # the live run's file was not replaced

    code, _ = _start_and_signal(out, signal.SIGKILL, while_live=resume_while_live)
    assert code == -signal.SIGKILL
    for rc, err in refused:
        assert rc == 2 and "a run is writing this folder's output" in err and "Traceback" not in err, err
    assert os.path.exists(os.path.join(out, "hydrostatic.lock"))  # left by the killed run: stale
    ck = ckp.read_checkpoint(ckp.checkpoint_path(out, "hydrostatic"))
    killed, ref = load_h5(os.path.join(out, "hydrostatic.h5")), load_h5(os.path.join(hydrostatic_reference,
                                                                                     "hydrostatic.h5"))
    assert 1 <= ck.point.frame_count <= len(killed) < 21
    for k in range(len(killed)):
        for name, value in killed.frame(k).layers["water"].items():
            np.testing.assert_array_equal(value, ref.frame(k).layers["water"][name])
    assert main(["run", "--resume", out, "--quiet"]) == 0  # the stale lock is taken over
    assert "frames       20" in capsys.readouterr().out
    assert not os.path.exists(os.path.join(out, "hydrostatic.lock"))  # released at the end
    _assert_same_output(hydrostatic_reference, out, "hydrostatic", 20)


def test_sigint_stops_cleanly_with_checkpoint(tmp_path, hydrostatic_reference, capsys):
    """Ctrl-C: exit code 130 after a checkpoint that counts every frame in a cleanly closed HDF5
    file (opens without SWMR, XDMF written); resumed, the run equals the reference."""
    out = str(tmp_path / "stopped")
    code, err = _start_and_signal(out, signal.SIGINT)
    assert code == 130, err
    assert "checkpoint" in err and f"warpsph run --resume {out}" in err
    ck = ckp.read_checkpoint(ckp.checkpoint_path(out, "hydrostatic"))
    with h5py.File(os.path.join(out, "hydrostatic.h5"), "r") as f:  # closed by its writer
        assert len(f["frames/time"]) == ck.point.frame_count < 21
    assert os.path.isfile(os.path.join(out, "hydrostatic.xmf"))
    assert not os.path.exists(ckp.checkpoint_path(out, "hydrostatic") + ".tmp")
    assert main(["run", "--resume", out, "--quiet"]) == 0
    capsys.readouterr()
    _assert_same_output(hydrostatic_reference, out, "hydrostatic", 20)


@pytest.fixture(scope="module")
def three_layer_reference(tmp_path_factory):
    """sheet-pile-air at dx = 1 cm (water, deforming soil, air, reservoirs), 24 frames to 0.024 s, as a
    scene file, and its uninterrupted run."""
    from warpsph import scene_to_toml

    sc = _scene("sheet-pile-air", 0.024, 24, every=600.0)
    sc.solver.dx = 0.01
    base = tmp_path_factory.mktemp("three")
    path = base / "sheet-pile-air.toml"
    path.write_text(scene_to_toml(sc))
    Simulation(sc, "cpu").run(out_dir=str(base / "ref"), progress=False)
    return str(path), str(base / "ref")


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_signals_in_a_three_layer_run(tmp_path, three_layer_reference, capsys, sig):
    """SIGKILL or Ctrl-C in a run of water, soil and air: the last checkpoint loads, every frame
    written is readable for all three layers and equals the uninterrupted run's (SIGINT: exit 130,
    a cleanly closed file); `warpsph run --resume` completes the run, equal to it bit for bit."""
    scene, ref = three_layer_reference
    out = str(tmp_path / "run")
    code, err = _start_and_signal(out, sig, scene=scene, name="sheet-pile-air", extra=())
    assert code == (-signal.SIGKILL if sig == signal.SIGKILL else 130), err
    ck = ckp.read_checkpoint(ckp.checkpoint_path(out, "sheet-pile-air"))
    part, full = load_h5(os.path.join(out, "sheet-pile-air.h5")), load_h5(os.path.join(ref, "sheet-pile-air.h5"))
    assert 1 <= ck.point.frame_count <= len(part) < 25
    assert sorted(part.layers) == ["air", "soil", "water"]
    for k in range(len(part)):
        for layer in part.layers:
            for f, value in part.frame(k).layers[layer].items():
                np.testing.assert_array_equal(value, full.frame(k).layers[layer][f], err_msg=f"{k} {layer}.{f}")
    assert main(["run", "--resume", out, "--quiet"]) == 0
    capsys.readouterr()
    _assert_same_output(ref, out, "sheet-pile-air", 24)


def test_hdf5_continue_keeps_the_first_frames(tmp_path):
    """RecorderHDF5(keep_frames=2) on a file of 4 frames: rows 2, 3 go (with a field and a ledger
    that first appeared in frame 2); new frames 2, 3 follow, read back exactly."""
    from test_io import assert_frames_equal, make_frame, make_info

    from warpsph.io import RecorderHDF5

    info = make_info()
    old = [make_frame(info, k) for k in range(4)]
    new = [make_frame(info, 10 + k) for k in range(2)]
    for frame in old[2:]:
        frame.layers["water"]["late"] = np.full(7, 5.0, np.float32)
        frame.ledger = {"water": {"start": 1.0, "stored": 1.0, "in": 0.0, "out": 0.0}}
    path = tmp_path / "run.h5"
    with RecorderHDF5(path, info) as recorder:
        for frame in old:
            recorder.write(frame)
    with RecorderHDF5(path, info, keep_frames=2) as recorder:
        assert recorder.frame_count == 2
        assert len(load_h5(path)) == 2 and "late" not in load_h5(path)._groups["water"][1]
        for frame in new:
            recorder.write(frame)
    run = load_h5(path)
    assert len(run) == 4 and not run.ledgers
    for k, frame in enumerate(old[:2] + new):
        assert_frames_equal(run.frame(k), frame)
    with pytest.raises(ValueError, match="holds 4 frames, fewer than the 5"):
        RecorderHDF5(path, info, keep_frames=5)


def test_failed_checkpoint_write_keeps_the_previous_one(tmp_path, monkeypatch):
    """A checkpoint that fails while being written (a full disk at fsync) leaves the previous one
    as it was and no temporary file."""
    sim = Simulation(_scene("hydrostatic", 0.01, 1), "cpu")
    path = str(tmp_path / "hydrostatic.ckpt.h5")
    point = ckp.RunPoint(out_dir=str(tmp_path), frame_count=1, frames=1, t_end=0.01)
    ckp.write_checkpoint(sim, path, point)
    before = open(path, "rb").read()
    sim.advance_to(0.005)

    def full(path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ckp, "fsync_path", full)
    with pytest.raises(OSError, match="No space"):
        ckp.write_checkpoint(sim, path, point)
    assert open(path, "rb").read() == before and not os.path.exists(path + ".tmp")
    assert ckp.read_checkpoint(path).time == 0.0


def test_output_folder_checked_at_start(tmp_path, monkeypatch, capsys):
    """A missing parent, a path under a file, a file as folder, or a disk without room for the
    estimated output: a ConfigError naming the path before anything is written."""
    sim = Simulation(_scene("hydrostatic", 0.01, 1), "cpu")
    missing = str(tmp_path / "no" / "such")
    with pytest.raises(ConfigError, match="parent folder .* does not exist") as err:
        sim.run(out_dir=missing, progress=False)
    assert missing in str(err.value) and not (tmp_path / "no").exists()
    afile = tmp_path / "file"
    afile.write_text("x")
    with pytest.raises(ConfigError, match="is not a folder") as err:
        sim.run(out_dir=str(afile / "out"), progress=False)
    assert str(afile / "out") in str(err.value)
    with pytest.raises(ConfigError, match="exists and is not a folder"):
        sim.run(out_dir=str(afile), progress=False)
    assert main(["run", "hydrostatic", "--out", missing, "--quiet"]) == 2
    assert missing in capsys.readouterr().err
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=10_000))
    out = tmp_path / "full"
    with pytest.raises(ConfigError, match=r"0\.0 MB free on its disk, the run's output needs about") as err:
        sim.run(out_dir=str(out), progress=False)
    assert str(out) in str(err.value) and not any(out.iterdir())
    assert sim.state.step == 0  # nothing ran


def test_output_estimate_covers_a_three_layer_run(tmp_path, monkeypatch):
    """The disk check's estimate (run_output.output_bytes) for sheet-pile-air (water, soil with its
    stress and plastic strain, air; 6 frames) is at least what the run writes (HDF5, XDMF and the
    checkpoint) and within 2x + 1 MB of it; a disk with less room than the estimate is refused before
    a step, naming the folder."""
    from warpsph import run_output

    sc = _scene("sheet-pile-air", 0.006, 6)
    sc.solver.dx = 0.01
    sim = Simulation(sc, "cpu")
    need = run_output.output_bytes(sim, sim.frame(), 6, False, True, 1)
    out = tmp_path / "out"
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=int(0.9 * need)))
    with pytest.raises(ConfigError, match=r"MB free on its disk, the run's output needs about") as err:
        sim.run(out_dir=str(out), progress=False)
    assert str(out) in str(err.value) and sim.state.step == 0
    monkeypatch.setattr(shutil, "disk_usage", real)
    sim.run(out_dir=str(out), progress=False)
    written = sum(f.stat().st_size for f in out.iterdir())
    assert written <= need <= 2 * written + 2**20, (written, need)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes through chmod")
def test_unwritable_folder(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(ConfigError, match="cannot write there") as err:
            Simulation(_scene("hydrostatic", 0.01, 1), "cpu").run(out_dir=str(locked), progress=False)
        assert str(locked) in str(err.value)
    finally:
        locked.chmod(0o700)


def test_resume_errors(tmp_path, capsys):
    """No checkpoint, several, arguments that would change the run, a bad checkpoint_every."""
    with pytest.raises(ConfigError, match="no checkpoint"):
        Simulation.resume(str(tmp_path))
    Simulation(_scene("hydrostatic", 0.005, 1), "cpu").run(out_dir=str(tmp_path), progress=False)
    sim = Simulation.resume(str(tmp_path))
    with pytest.raises(ConfigError, match="frames = 3: this run continues a checkpoint with frames = 1"):
        sim.run(frames=3, progress=False)
    shutil.copy(ckp.checkpoint_path(str(tmp_path), "hydrostatic"), ckp.checkpoint_path(str(tmp_path), "other"))
    with pytest.raises(ConfigError, match=r"several scenes \(hydrostatic, other\)"):
        Simulation.resume(str(tmp_path))
    assert Simulation.resume(str(tmp_path), name="hydrostatic").state.step > 0
    assert main(["run", "--resume", str(tmp_path), "hydrostatic", "--t-end", "1", "--quiet"]) == 2
    assert "--t-end cannot change a run being continued" in capsys.readouterr().err
    assert main(["run", "--quiet"]) == 2
    assert "--resume DIR" in capsys.readouterr().err
    text = warpsph.scene_to_toml(_scene("hydrostatic", 0.005, 1)).replace("checkpoint_every = 0.0",
                                                                         "checkpoint_every = -1.0")
    with pytest.raises(ConfigError, match=r"output.checkpoint_every = -1.0 \[s\]: must be >= 0.0"):
        warpsph.load_scene(text, is_text=True)


def test_resume_without_its_frames_is_a_config_error(tmp_path, capsys):
    """`warpsph run --resume DIR` where the run's HDF5 output holds fewer frames than the
    checkpoint counts (3: the initial one and frames 1, 2), cannot be read, or is missing: exit
    code 2 with a message naming the file, what is wrong and what to do, no traceback; the
    files stay as they were."""
    out = str(tmp_path)
    Simulation(_scene("hydrostatic", 0.01, 4), "cpu").run(out_dir=out, progress=False, stop_after_frame=2)
    h5, ck = os.path.join(out, "hydrostatic.h5"), ckp.checkpoint_path(out, "hydrostatic")
    assert ckp.read_checkpoint(ck).point.frame_count == 3
    with h5py.File(h5, "a") as f:  # cut to 2 frames (the frame index: what counts a frame)
        for key in ("frames/step", "frames/time"):
            f[key].resize(2, axis=0)
    assert main(["run", "--resume", out, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{h5!r} holds 2 frame(s), fewer than the 3 the checkpoint {ck!r} counts" in err
    assert "start the run afresh" in err and "Traceback" not in err
    assert len(load_h5(h5)) == 2
    with open(h5, "wb") as fh:  # damaged beyond reading
        fh.write(b"not HDF5 " * 100)
    assert main(["run", "--resume", out, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{h5}: cannot read the frames of this HDF5 output" in err and "Traceback" not in err
    os.remove(h5)
    assert main(["run", "--resume", out, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"the HDF5 output {h5!r} is missing" in err and ck in err and "Traceback" not in err
    assert not os.path.exists(h5) and os.path.isfile(ck)


@pytest.fixture
def sigint_original():
    """A SIGINT handler of the caller's (recording, so a stray SIGINT does not end pytest)."""
    calls = []

    def original(signum, frame):
        calls.append(signum)

    previous = signal.signal(signal.SIGINT, original)
    try:
        yield original, calls
    finally:
        signal.signal(signal.SIGINT, previous)


def test_sigint_handler_put_back_however_run_ends(tmp_path, sigint_original):
    """run() with HDF5 output installs its own SIGINT handler; after it returns, raises an error
    or stops on Ctrl-C (sent here at frame 1 of 2), the caller's handler is back."""
    original, calls = sigint_original

    def scene():
        return _scene("hydrostatic", 0.005, 2, every=600.0)

    Simulation(scene(), "cpu").run(out_dir=str(tmp_path / "end"), progress=False)
    assert signal.getsignal(signal.SIGINT) is original

    sim = Simulation(scene(), "cpu")
    check = sim.check_frame

    def fail_at_frame_1(frame):
        check(frame)
        if frame.time > 0.0:
            raise RuntimeError("disk gone")

    sim.check_frame = fail_at_frame_1
    with pytest.raises(RuntimeError, match="disk gone"):
        sim.run(out_dir=str(tmp_path / "error"), progress=False)
    assert signal.getsignal(signal.SIGINT) is original

    sim = Simulation(scene(), "cpu")

    def ctrl_c_at_frame_1(frame):
        check(frame)
        if 0.0 < frame.time < 0.005:
            assert signal.getsignal(signal.SIGINT) is not original  # the run's own
            signal.raise_signal(signal.SIGINT)

    sim.check_frame = ctrl_c_at_frame_1
    with pytest.raises(ckp.RunInterrupted, match="after frame 1 of 2"):
        sim.run(out_dir=str(tmp_path / "stopped"), progress=False)
    assert signal.getsignal(signal.SIGINT) is original and calls == []  # the run's handler took it


@pytest.mark.parametrize("where", ["last batch", "last frame"])
def test_ctrl_c_with_the_last_frame_completes(tmp_path, sigint_original, where):
    """Ctrl-C in the batch of steps that reaches t_end, or while the last frame is checked and
    written: the run still writes every frame and its final checkpoint, so it reports completion
    (a summary of all 2 frames, exit code 0 from the CLI), not an interruption."""
    original, _ = sigint_original
    t_end, frames = 0.005, 2
    sim = Simulation(_scene("hydrostatic", t_end, frames, every=600.0), "cpu")
    if where == "last batch":
        check = sim.solver.check

        def hook(state):
            check(state)
            if state.time_host() >= t_end * (1 - 1e-9):
                signal.raise_signal(signal.SIGINT)

        sim.solver.check = hook
    else:
        check_frame = sim.check_frame

        def hook(frame):
            check_frame(frame)
            if frame.time >= t_end * (1 - 1e-9):
                signal.raise_signal(signal.SIGINT)

        sim.check_frame = hook
    out = str(tmp_path)
    try:
        summary = sim.run(out_dir=out, progress=False)
    except ckp.RunInterrupted as exc:  # a KeyboardInterrupt: uncaught, it would end the test session
        pytest.fail(f"a completed run reported as interrupted: {exc}")
    assert summary.frames == frames and not summary.stopped
    assert len(load_h5(os.path.join(out, "hydrostatic.h5"))) == frames + 1
    ck = ckp.read_checkpoint(ckp.checkpoint_path(out, "hydrostatic"))
    assert ck.point.frame_count == frames + 1 and ck.time == pytest.approx(t_end, abs=1e-9)  # t_end to 1e-6 dt
    assert signal.getsignal(signal.SIGINT) is original


def test_resume_refuses_a_checkpoint_of_another_precision(tmp_path):
    """A checkpoint holds the raw state arrays; one written by the float64 copy (benchmarks/float64_build.py)
    and resumed by this build (or the reverse) would be cast silently and no longer continue bit for bit."""
    import h5py  # noqa: PLC0415

    Simulation(_scene("hydrostatic", 0.005, 1), "cpu").run(out_dir=str(tmp_path), progress=False)
    path = ckp.checkpoint_path(str(tmp_path), "hydrostatic")
    with h5py.File(path, "r+") as f:  # as the float64 copy writes it
        dt = f["state/dt"][()]
        del f["state/dt"]
        f.create_dataset("state/dt", data=dt.astype(np.float64))
    with pytest.raises(ConfigError, match=r"state/dt in .* is float64, this build's state is float32 "
                                          r"\(warpsph.PRECISION = 'float32'\)"):
        Simulation.resume(str(tmp_path))
