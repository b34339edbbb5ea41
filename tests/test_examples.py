"""Every example runs as a script for a few frames on the CPU, writes its files, stays finite."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name,extra", [("dam_break", ["--t-end", "0.01"]), ("sheet_pile_tank", [])])
def test_example_runs(name, extra, tmp_path):
    pytest.importorskip("pxr")
    from warpsph.io import load_h5

    h5 = tmp_path / f"{name}.h5"
    usd = tmp_path / f"{name}.usdc"
    args = ["--num-frames", "2", "--quiet", "--h5", str(h5), "--usd", str(usd)] + extra
    if name == "sheet_pile_tank":
        # keep the CI run short: two frames of the 1 s scene are enough to exercise it
        mod = _load(name)
        scene = mod.make_scene()
        scene.solver.t_end = 0.02
        mod.make_scene = lambda dx=0.025, _s=scene: _s
    else:
        mod = _load(name)
    sim = mod.main(args)
    run = load_h5(h5)
    assert len(run) == 3
    for layer in run.frame(-1).layers.values():
        assert np.isfinite(layer["position"]).all() and np.isfinite(layer["pressure"]).all()
    assert usd.exists()
    assert sim.state.step > 0
