"""solver.block_dim reaches every launch of a step, the reorder and the reservoirs (session 26: 128
threads per block ran the sheet-pile step 12 % faster than warp's 256 on an H100, benchmarks/RESULTS.md).

Warp's launch defaults to 256 when a launch names no block size, so a launch that forgot the field would
run at 256 without a sign; the test records each launch's block size over a step, a reorder and a
reservoir exchange of the sheet-pile scene (water, soil, coupling, reservoirs) and of the air pocket
(the interface passes). On the CPU the block size changes nothing: the states after a step at 64 and at
128 threads per block are bit-identical there."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

import warpsph
from warpsph.config import scene_from_dict, tomllib
from warpsph.params import ConfigError
from warpsph.scenes import builtin_text
from warpsph.simulation import Simulation


def _recorded_block_dims(sim):
    seen = []
    orig = wp.launch

    def recording(kernel, *args, **kwargs):
        seen.append((kernel.key, kwargs.get("block_dim")))
        return orig(kernel, *args, **kwargs)

    wp.launch = recording
    try:
        sim._one_step()
        sim.solver.reorder(sim.state)
        if sim.reservoirs is not None:
            sim.reservoirs.transfer(sim.state)
    finally:
        wp.launch = orig
    return seen


@pytest.mark.parametrize("scene", ["sheet-pile-loose", "air-pocket"])
def test_every_launch_runs_at_the_configured_block_size(scene):
    sc = warpsph.builtin_scene(scene)
    sc.solver.block_dim = 64
    sim = Simulation(sc, "cpu", graph=False)
    seen = _recorded_block_dims(sim)
    assert len(seen) > 10, seen
    wrong = sorted({k for k, bd in seen if bd != 64})
    assert not wrong, f"launches not at solver.block_dim = 64: {wrong}"


def test_default_block_size_is_128():
    assert warpsph.builtin_scene("dam-break").solver.block_dim == 128


@pytest.mark.parametrize("bad", [100, 16, 2048])
def test_block_size_must_be_whole_warps_within_cuda_limit(bad):
    data = tomllib.loads(builtin_text("dam-break"))
    data["solver"]["block_dim"] = bad
    with pytest.raises(ConfigError, match=r"solver\.block_dim = \d+.*(multiple of 32|>= 32|<= 1024)"):
        scene_from_dict(data)


def test_cpu_results_do_not_depend_on_the_block_size():
    out = []
    for bd in (64, 128):
        sc = warpsph.builtin_scene("dam-break")
        sc.solver.block_dim = bd
        sim = Simulation(sc, "cpu", graph=False)
        for _ in range(3):
            sim._one_step()
        out.append(sim.state.layers["water"].particle_position.numpy())
    assert np.array_equal(out[0], out[1])
