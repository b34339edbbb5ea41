"""Register budgets of the GPU neighbour passes (benchmarks/registers.py), checked without a GPU.

A neighbour pass waits on memory, so its speed follows the warps resident per SM. An H100 SM has
65,536 registers, so at Warp's 256 threads per block a kernel of <= 128 registers keeps 2 blocks
resident and one of 129-255 keeps 1. In session 25, on an H100, the water momentum pass of a scene
without soil cost 1.90 times its session-2 time (0.895 -> 1.70 ns per particle). It held 162
registers (counted here with warp 1.20.1's NVRTC; the H100 ran warp 1.19): the coupling sums, switched
off at run time, still took registers, the likely cause (its GPU gain not yet measured). The kernel is
now specialised at compile time (kernels_water.make_water_momentum), which brings it to 94 registers.
These tests keep it there, and keep the soil momentum's 2-D stack frame (local memory, spills
included; kernels_soil.make_soil_momentum: 200 -> 32 bytes) from growing back. Session 26: the soil
momentum without stress diffusion (zeta = 0, the piping scenes) is its own variant, 122 registers with
no stack frame against 255 with the diffusion's sums.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import load_script

pytest.importorskip("elftools")
BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def tool():
    return load_script(BENCH / "registers.py")


@pytest.fixture(scope="module")
def regs(tool):
    import warp as wp  # noqa: PLC0415

    wp.init()
    runtime = getattr(getattr(getattr(wp, "_src", None), "context", None), "runtime", None)  # warp >= 1.10 layout
    if 90 not in (getattr(runtime, "nvrtc_supported_archs", None) or ()):
        pytest.skip("this Warp build has no NVRTC for sm_90: nothing to compile here")
    return tool, {m: tool.kernel_registers(m, 90) for m in ("kernels_water", "kernels_soil")}


def test_blocks_per_sm_closed_form(tool):
    regs = (32, 64, 94, 128, 129, 162, 255)
    assert [tool.blocks_per_sm(r) for r in regs] == [8, 4, 2, 2, 1, 1, 1]
    # at 128 threads (solver.block_dim's default): floor(65,536 / (ceil8(r) * 128)), at most 16 blocks
    assert [tool.blocks_per_sm(r, 128) for r in regs] == [16, 8, 5, 4, 3, 3, 2]


def test_water_passes_keep_two_blocks_per_sm(regs):
    tool, r = regs
    w = r["kernels_water"]
    for k in ("water_momentum", "water_continuity", "water_wall_ghosts"):
        assert tool.blocks_per_sm(w[k]["registers"]) >= 2, (k, w[k])
        assert w[k]["frame_bytes"] == 0, (k, w[k])  # no stack frame (so no spill)
    # the specialisation is what keeps it: the variant with the coupling sums holds more registers
    assert w["water_momentum_soil"]["registers"] > w["water_momentum"]["registers"] + 32


def test_soil_momentum_2d_stack_smaller_than_3d(regs):
    _, r = regs
    s = r["kernels_soil"]
    assert s["soil_momentum"]["frame_bytes"] <= 64, s["soil_momentum"]  # stack frame; 200 B before the 2-D variant
    assert s["soil_momentum_3d"]["frame_bytes"] > s["soil_momentum"]["frame_bytes"]


def test_soil_momentum_without_diffusion_keeps_two_blocks_per_sm(regs):
    tool, r = regs
    s = r["kernels_soil"]
    for k in ("soil_momentum_plain", "soil_momentum_3d_plain"):
        assert tool.blocks_per_sm(s[k]["registers"]) >= 2, (k, s[k])
        assert s[k]["frame_bytes"] == 0, (k, s[k])
    assert s["soil_momentum"]["registers"] > s["soil_momentum_plain"]["registers"] + 64
