"""Every example runs as a script for a few frames on the CPU, writes its files, stays finite."""

from pathlib import Path

import numpy as np
import pytest
from conftest import load_script

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name):
    return load_script(EXAMPLES / f"{name}.py")


@pytest.mark.parametrize("name,extra", [("dam_break", ["--t-end", "0.01"]), ("sheet_pile_tank", []),
                                        ("column_collapse", ["--t-end", "0.01", "--dx", "0.01"])])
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


def test_column_collapse_example_writes_soil_fields(tmp_path):
    """Stress (9 components), plastic strain and displacement reach both outputs."""
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom

    from warpsph.io import load_h5

    h5, usd = tmp_path / "cc.h5", tmp_path / "cc.usda"
    _load("column_collapse").main(["--num-frames", "2", "--t-end", "0.01", "--dx", "0.01", "--quiet",
                                   "--h5", str(h5), "--usd", str(usd)])
    soil = load_h5(h5).frame(-1).layers["soil"]
    assert soil["stress"].shape[1] == 9 and soil["plastic_strain"].ndim == 1
    # sigma_yy < 0 under gravity (tension-positive), and the displacement is position - initial position
    assert (soil["stress"][:, 4] <= 0).mean() > 0.9
    stage = Usd.Stage.Open(str(usd))
    prim = stage.GetPrimAtPath("/World/soil")
    assert prim, [str(p.GetPath()) for p in stage.Traverse()]
    names = [p.GetPrimvarName() for p in UsdGeom.PrimvarsAPI(prim).GetPrimvars()]
    assert {"stress", "plastic_strain", "displacement"} <= set(names)
