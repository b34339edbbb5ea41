"""benchmarks/float64_build.py (issue 6, float32 against float64): the float64 copy of the package retypes
every literal, float constant and float type of the device code, leaves host Python alone, and runs a
coupled scene in float64 to the float32 run's answer within float32 rounding."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, load_script

BENCH = REPO / "benchmarks"

SOURCE = '''
import numpy as np
import warp as wp
C = 9.81
K = 3

@wp.struct
class P:
    a: float
    n: int

@wp.func
def f(x: float, v: wp.vec3) -> wp.vec3:
    y = x * 0.5 + C
    return v * y + wp.vec3(float(K))

@wp.kernel
def k(a: wp.array(dtype=float), m: wp.array(dtype=wp.mat33)):
    i = wp.tid()
    C = 2.0
    a[i] = C * a[i] - 1.5

def host(r: float, n: int) -> float:
    g = wp.HashGrid(4, 4, 4, device="cpu")
    b = wp.zeros(n, dtype=float)
    c = np.asarray([r], np.float32)
    return float(r) * 0.5
'''


@pytest.fixture(scope="module")
def fb():
    return load_script(BENCH / "float64_build.py")


def _defs(tree):
    return {n.name: n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.ClassDef))}


def test_build_replaces_only_an_earlier_copy(fb, tmp_path):
    """OUT_DIR/warpsph is deleted before the copy is written: only if it is an earlier float64 copy, never
    another package (the source itself, were OUT_DIR the repository)."""
    (tmp_path / "warpsph").mkdir()
    (tmp_path / "warpsph" / "__init__.py").write_text("PRECISION = 'float32'\n")
    with pytest.raises(RuntimeError, match="exists and is not an earlier float64 copy"):
        fb.build(tmp_path)
    assert (tmp_path / "warpsph" / "__init__.py").read_text() == "PRECISION = 'float32'\n"


def test_device_code_is_retyped_and_host_code_is_not(fb):
    out = ast.parse(fb.convert_source(SOURCE, {"C"}))
    d = {name: ast.unparse(node) for name, node in _defs(out).items()}
    # the struct's float field, the func's literals, its module float constant and its types
    assert "a: wp.float64" in d["P"] and "n: int" in d["P"]
    assert "def f(x: wp.float64, v: wp.vec3d) -> wp.vec3d" in d["f"]
    assert "y = x * wp.float64(0.5) + wp.float64(C)" in d["f"]
    assert "wp.vec3d(wp.float64(K))" in d["f"]  # float() is a cast to the float type; K stays an int
    # in the kernel, C is a local (assigned there), so it is not wrapped as the module's constant
    assert "wp.array(dtype=wp.float64)" in d["k"] and "wp.array(dtype=wp.mat33d)" in d["k"]
    assert "C = wp.float64(2.0)" in d["k"] and "a[i] = C * a[i] - wp.float64(1.5)" in d["k"]
    # host code: Python floats stay (annotations, float(), literals); arrays and grids become float64
    assert "def host(r: float, n: int) -> float" in d["host"]
    assert "return float(r) * 0.5" in d["host"]
    assert "wp.zeros(n, dtype=wp.float64)" in d["host"] and "np.float64" in d["host"]
    assert "wp.HashGrid(4, 4, 4, device='cpu', dtype=wp.float64)" in d["host"]
    assert "C = 9.81" in ast.unparse(out)  # the module constant itself stays a Python float


def test_float_globals_lists_only_python_floats(fb):
    names = fb.float_globals("warpsph.kernels_coupling")
    assert {"SUPPORT_RAW", "SUPPORT_FULL"} <= names  # read by porosity_scale, a wp.func
    assert "wp" not in names and "CouplingParams" not in names


LITERALS = '''
import warp as wp
THIRD = 1.0 / 3.0

@wp.kernel
def literals(out: wp.array(dtype=float)):
    out[0] = 0.1
    out[1] = THIRD
    out[2] = 0.1 * 3.0 - 0.3
'''


def test_a_retyped_literal_keeps_its_double_digits(fb, tmp_path):
    """wp.float64(c) of a Python constant is folded from the Python value: 0.1 is the double 0.1, not the
    float32 0.1 widened (which differs by 1.5e-9), and arithmetic on literals is done in double."""
    path = tmp_path / "literals64.py"
    path.write_text(fb.convert_source(LITERALS, {"THIRD"}))
    mod = load_script(path)
    import warp as wp  # noqa: PLC0415

    out = wp.zeros(3, dtype=wp.float64, device="cpu")
    wp.launch(mod.literals, dim=1, inputs=[out], device="cpu")
    got = out.numpy()
    assert got[0] == 0.1 and got[1] == 1.0 / 3.0 and got[2] == 0.1 * 3.0 - 0.3
    assert float(np.float32(0.1)) != 0.1  # the check can tell the two apart


RUN = r'''
import json, sys
import numpy as np
import warp as wp
wp.config.quiet = True
import warpsph
from warpsph.simulation import Simulation
scene = warpsph.builtin_scene("submerged-soil")
sim = Simulation(scene, device="cpu")
FIELDS = ("particle_position", "particle_density")
start = {(name, f): getattr(ls, f).numpy()[np.argsort(ls.particle_id.numpy())].copy()
         for name, ls in sim.state.layers.items() for f in FIELDS}
sim.advance_to(float(sys.argv[1]))
out = {"file": warpsph.__file__, "precision": warpsph.PRECISION, "steps": int(sim.state.step)}
for name, ls in sim.state.layers.items():
    order = np.argsort(ls.particle_id.numpy())
    for f in FIELDS:
        a = getattr(ls, f)
        out[f"{name}.{f}"] = [str(a.dtype.__name__), a.numpy()[order].tolist(), start[(name, f)].tolist()]
# every kernel module compiles in this build, also those the scene does not launch (air, reservoirs, probes)
import importlib, pkgutil
for m in pkgutil.iter_modules(warpsph.__path__):
    if m.name.startswith("kernels_"):
        wp.load_module(importlib.import_module("warpsph." + m.name), device="cpu")
out["dt"] = str(sim.state.dt.dtype.__name__)
json.dump(out, open(sys.argv[2], "w"))
'''


def _run(tmp_path, pythonpath, tag, t_end):
    script = tmp_path / "run_small.py"
    script.write_text(RUN)
    out = tmp_path / f"{tag}.json"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (pythonpath, str(REPO)) if p))
    done = subprocess.run([sys.executable, str(script), str(t_end), str(out)], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{tag} run failed:\n{done.stderr[-4000:]}"
    return json.loads(out.read_text())


def test_float64_copy_runs_a_coupled_scene_to_the_float32_answer(fb, tmp_path):
    """submerged-soil (water, soil, coupling, walls) to t = 0.005 s in both builds.

    The float64 copy must hold every state array in float64 (and values a float32 cannot hold), and
    differ from the float32 run only by float32 rounding. Each of the N steps rounds a particle's
    position and density by at most half an ulp, so N ulp/2 is what the rounding itself can add up
    to; it is not a bound once differences are amplified (pressure feeds back through c0^2 drho), so
    the window is kept short and near static: 88 steps of a submerged layer at rest, where the
    measured differences are 2-50 % of it. A wrongly retyped literal or term differs by far more
    (the literal 0.5 off by 1e-4: 16 times the bound)."""
    t_end = 0.005
    fb.build(tmp_path / "f64")
    r32 = _run(tmp_path, "", "f32", t_end)
    r64 = _run(tmp_path, str(tmp_path / "f64"), "f64", t_end)
    assert Path(r64["file"]).is_relative_to(tmp_path / "f64") and not Path(r32["file"]).is_relative_to(tmp_path)
    assert (r32["precision"], r64["precision"]) == ("float32", "float64")
    assert r32["dt"] == "float32" and r64["dt"] == "float64"
    steps = r32["steps"]
    assert steps > 0 and r64["steps"] == steps  # the same fixed step in both
    for key in ("water.particle_position", "water.particle_density", "soil.particle_position",
                "soil.particle_density"):
        (t32, a32, _), (t64, a64, s64) = r32[key], r64[key]
        assert t32 in ("float32", "vec3f") and t64 in ("float64", "vec3d"), key
        a32, a64, s64 = np.asarray(a32), np.asarray(a64), np.asarray(s64)
        ulp = np.spacing(np.float32(np.abs(a64).max()))
        diff = np.abs(a64 - a32).max()
        assert diff <= steps * ulp / 2, (key, diff, steps * ulp / 2)
        assert diff > 0, key  # the precision really changed
        # what the run changed was computed in double: a float32 sum stored in float64 would leave changes
        # that are differences of nearby float32 values, all exact in float32 (Sterbenz)
        change = (a64 - s64)[a64 != s64]
        assert change.size > 0.5 * a64.size, key
        not_f32 = np.mean(change.astype(np.float32).astype(np.float64) != change)
        assert not_f32 > 0.9, (key, not_f32)
