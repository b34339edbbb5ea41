"""The instability guard (issue 7): non-finite values or a runaway speed stop a run with a
message naming the layer, the particle, the time, the step and the quantity, and the last
state that passed the guard is written as a checkpoint that loads and resumes.

The reference for "the last good state" is the uninterrupted run without the fault: on the
CPU (Warp kernels run serially) a run resumed from the last good state takes the same steps
as that run, so its frames and final state equal it bit for bit (tolerance zero, as in
tests/test_checkpoint.py). Faults are injected through the API: a NaN put into one particle's
velocity just before a chosen step (the step then produces non-finite positions, densities
and accelerations, as a blow-up would), and a speed bound (solver.speed_limit) set below the
dam break's front speed.
"""

import os

import h5py
import numpy as np
import pytest

import warpsph
from warpsph import checkpoint as ckp
from warpsph.cli import main
from warpsph.io import load_h5
from warpsph.params import ConfigError
from warpsph.simulation import Simulation

BAD_STEP = 150  # the NaN goes in before this step (inside the second batch: batches end at frames)
BAD_ID = 300  # a particle inside the column, away from walls and surface


def _dam_break(t_end=0.02, frames=4, **solver):
    sc = warpsph.builtin_scene("dam-break")
    sc.solver.t_end = t_end
    sc.output.frames = frames
    for key, value in solver.items():
        setattr(sc.solver, key, value)
    return sc


def _poison_before(sim, step, pid, layer="water", field="particle_velocity"):
    """Make the solver put NaN into particle ``pid``'s ``field`` of ``layer`` just before ``step``."""
    real = sim.solver.step

    def step_with_fault(si, so, dt=None):
        if si.step == step:
            ls = si.layers[layer]
            arr = getattr(ls, field)
            v = arr.numpy()
            v[int(np.flatnonzero(ls.particle_id.numpy() == pid)[0])] = np.nan
            arr.assign(v)
        real(si, so, dt)

    sim.solver.step = step_with_fault


def _assert_same_run(dir_a, dir_b, name, frames):
    ra, rb = load_h5(os.path.join(dir_a, name + ".h5")), load_h5(os.path.join(dir_b, name + ".h5"))
    assert len(ra) == len(rb) == frames + 1
    np.testing.assert_array_equal(ra.times, rb.times)
    np.testing.assert_array_equal(ra.steps, rb.steps)
    for f in sorted(ra._groups["water"][1]):
        np.testing.assert_array_equal(ra.field("water", f), rb.field("water", f), err_msg=f)
    ca = ckp.read_checkpoint(ckp.checkpoint_path(dir_a, name))
    cb = ckp.read_checkpoint(ckp.checkpoint_path(dir_b, name))
    assert sorted(ca.arrays) == sorted(cb.arrays) and ca.step == cb.step
    for key in ca.arrays:
        np.testing.assert_array_equal(ca.arrays[key], cb.arrays[key], err_msg=key)


def test_nan_mid_run_names_the_particle_and_the_last_good_state_resumes(tmp_path):
    """dam-break, 4 frames of 0.005 s (~67 steps each). A NaN put into particle 300's velocity
    before step 150 (in frame 3's batch, which starts at step 135) spreads one support
    radius per step, so at the batch's end dozens of particles are non-finite; the guard
    replays the batch from its start and names particle 300 at step 151, the first state
    with a non-finite value. The last good state is the batch's start (step 135, t = 0.01 s,
    frame count 3): it is written, holds only finite values, and `warpsph run --resume FILE`
    from it gives every frame and the final state of the uninterrupted run bit for bit. The
    folder's own --resume finds no regular checkpoint and names the file; a fresh run in the
    folder removes the stale file."""
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    Simulation(_dam_break(), "cpu").run(out_dir=a, progress=False)
    sim = Simulation(_dam_break(), "cpu")
    _poison_before(sim, BAD_STEP, BAD_ID)
    with pytest.raises(warpsph.InstabilityError) as info:
        sim.run(out_dir=b, progress=False)
    e = info.value
    assert (e.layer, e.particle, e.step) == ("water", BAD_ID, BAD_STEP + 1)
    ref = load_h5(os.path.join(a, "dam-break.h5"))
    assert ref.times[2] < e.time < ref.times[3]  # inside frame 3
    msg = str(e)
    for part in ("layer 'water'", f"particle {BAD_ID}", f"step {BAD_STEP + 1}", f"t = {e.time:.6g} s", "velocity",
                 "position", "last good state", "--resume"):
        assert part in msg, (part, msg)
    path = ckp.last_good_path(b, "dam-break")
    assert e.last_good == path and path in msg and os.path.isfile(path)
    good = ckp.read_checkpoint(path)
    assert good.step == ref.steps[2] and good.time == ref.times[2] and good.point.frame_count == 3
    assert good.step < BAD_STEP
    for key, arr in good.arrays.items():
        assert np.isfinite(arr).all(), key
    assert len(load_h5(os.path.join(b, "dam-break.h5"))) == 3  # frames 0..2; frame 3 failed
    with pytest.raises(ConfigError, match="last good state is there"):
        Simulation.resume(b)  # no regular checkpoint yet (checkpoint_every = 600 s)
    assert main(["run", "--resume", path, "--quiet"]) == 0
    _assert_same_run(a, b, "dam-break", 4)
    assert ckp.find_checkpoint(b) == ckp.checkpoint_path(b, "dam-break")  # not the last good one
    Simulation(_dam_break(), "cpu").run(out_dir=b, progress=False)
    assert not os.path.exists(path)  # a fresh run overwrote the frames that file belonged to


def test_speed_limit_stops_at_the_first_step_above_it(tmp_path):
    """dam-break with solver.speed_limit = 0.5 m/s: the front passes it at t ~ 0.024 s. The
    error names the fastest particle and the first step whose speed exceeds the bound; the
    reference is a brute-force replay from the last good state with the speeds read after
    every step (the guard itself reads them once per batch, then replays that batch)."""
    out = str(tmp_path / "out")
    limit = 0.5
    with pytest.raises(warpsph.InstabilityError) as info:
        Simulation(_dam_break(t_end=0.1, frames=5, speed_limit=limit), "cpu").run(out_dir=out, progress=False)
    e = info.value
    assert e.quantity == "speed" and e.layer == "water"
    assert "solver.speed_limit" in str(e) and f"particle {e.particle}" in str(e)
    sim = Simulation.resume(e.last_good)
    speed = lambda: np.linalg.norm(sim.state.layers["water"].particle_velocity.numpy(), axis=1)
    assert speed().max() <= limit  # the last good state is good
    point = sim.resume_point  # the run's next frame time, as advance_to would set it
    sim.solver.set_stop_time(sim.state, point.t_end * point.frame_count / point.frames)
    while speed().max() <= limit:
        sim._step_in_batch()
    assert sim.state.step == e.step and sim.state.time_host() == e.time
    ids = sim.state.layers["water"].particle_id.numpy()
    assert ids[np.argmax(speed())] == e.particle


def test_guard_defaults_and_initial_state(tmp_path):
    """The default bound is each layer's wave speed (water c0, soil P-wave speed; none for a
    rigid skeleton). A state that fails at t = 0 (every particle moving at 2 c0) stops at the
    initial frame with no last good state written."""
    sc = warpsph.builtin_scene("submerged-soil")
    sim = Simulation(sc, "cpu")
    assert sim.solver.speed_limits() == [sc.water.sound_speed, pytest.approx(sc.soil.wave_speed)]
    assert Simulation(warpsph.builtin_scene("darcy-column"), "cpu").solver.speed_limits()[1] == np.inf
    fast = _dam_break()
    fast.block[0].velocity = [2.0 * fast.water.sound_speed, 0.0]
    with pytest.raises(warpsph.InstabilityError, match="no last good state was written") as info:
        Simulation(fast, "cpu").run(out_dir=str(tmp_path), progress=False)
    assert info.value.step == 0 and info.value.quantity == "speed" and info.value.last_good == ""
    assert not os.path.exists(ckp.last_good_path(str(tmp_path), "dam-break"))
    with h5py.File(os.path.join(str(tmp_path), "dam-break.h5"), "r") as f:
        assert f["parameters"].attrs["solver.speed_limit"] == 0.0  # the bound is recorded with the run


def _short(name, t_end, frames):
    sc = warpsph.builtin_scene(name)
    sc.solver.t_end = t_end
    sc.output.frames = frames
    sc.output.usd = False
    return sc


@pytest.mark.parametrize("name,layer,field,quantity,pid,t_end", [
    # soil alone: a NaN stress in the collapsing column (particle 1000 inside it)
    ("column-collapse", "soil", "particle_stress", "stress", 1000, 0.004),
    # water + air: a NaN velocity in the 1000:1 pocket's air (air particle 50, the pocket's middle); it
    # has moved the particle (position, named first), and reached the water's neighbours in that step
    ("air-pocket", "air", "particle_velocity", "position", 50, 0.002),
    # water + soil: a NaN stress in the submerged sand (the coupling's drag and buoyancy pass it on)
    ("submerged-soil", "soil", "particle_stress", "stress", 200, 0.004),
    # a NaN velocity in the soil: it moves its own particle (position) and, in the same step, turns
    # the neighbours' stress non-finite, so the stress alone would name the wrong particle
    ("column-collapse", "soil", "particle_velocity", "position", 1000, 0.004),
    # three layers: a NaN stress in sheet-pile-air's sand under the pocket
    ("sheet-pile-air", "soil", "particle_stress", "stress", 1300, 0.002),
])
def test_guard_names_the_layer_the_particle_and_the_quantity_in_every_layer(tmp_path, name, layer, field, quantity,
                                                                          pid, t_end):
    """The same fault as the water test, put into the soil's stress or the air's velocity of a
    soil-only, water+air, water+soil and three-layer scene: the guard stops at the first step after
    the fault, names the layer, the particle it was put into and the quantity (the most upstream
    one: a faulty velocity has moved its particle, a faulty stress has not, while both reach the
    neighbours' stress or acceleration in the same step),
    and writes a last good state with only finite values, from before the fault."""
    sim = Simulation(_short(name, t_end, 2), "cpu")
    bad_step = 12
    _poison_before(sim, bad_step, pid, layer, field)
    with pytest.raises(warpsph.InstabilityError) as info:
        sim.run(out_dir=str(tmp_path), progress=False)
    e = info.value
    assert (e.layer, e.particle, e.step, e.quantity) == (layer, pid, bad_step + 1, quantity), str(e)
    assert f"layer {layer!r}" in str(e) and f"particle {pid}" in str(e) and quantity in str(e)
    assert field.removeprefix("particle_") in str(e)  # the faulty quantity itself is listed
    if name == "air-pocket":
        assert "also non-finite: layer 'water'" in str(e)
    good = ckp.read_checkpoint(e.last_good)
    assert good.step < bad_step
    for key, arr in good.arrays.items():
        assert np.isfinite(arr).all(), key
