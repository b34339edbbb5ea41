"""throughput.py --block-dim reaches every launch (benchmarks/throughput.use_block_dim).

A module's "block_dim" option does not: warp 1.20's launch resolves block_dim=None to 256 before it
reads the module default, so the option alone timed 256 threads per block under another label (found
in review, session 25). The probe kernel reports the block size it ran with (Warp's CPU blocks on)."""

from __future__ import annotations

from pathlib import Path

import pytest
import warp as wp
from conftest import load_script

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@wp.kernel
def block_size_probe(out: wp.array(dtype=int)):
    out[wp.tid()] = wp.block_dim()


def test_block_dim_reaches_the_launch(monkeypatch):
    monkeypatch.setattr(wp.config, "enable_cpu_blocks", True)
    monkeypatch.setattr(wp, "launch", wp.launch)  # restored after the test
    monkeypatch.syspath_prepend(str(BENCH))  # throughput.py imports regression.py beside it
    thr = load_script(BENCH / "throughput.py")
    a = wp.zeros(4, dtype=int, device="cpu")

    def ran_with(**kw):
        wp.launch(block_size_probe, dim=4, outputs=[a], device="cpu", **kw)
        return set(a.numpy().tolist())

    default = ran_with()
    if default == {1}:
        pytest.skip("this Warp runs CPU kernels one thread per block")
    assert default == {256}
    thr.use_block_dim(128)
    assert ran_with() == {128}
    assert ran_with(block_dim=64) == {64}  # a launch's own block size is kept
