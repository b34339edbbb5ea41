"""The command line (warpsph/cli.py) in-process: list, show, run, errors and exit codes.

Exit codes (cli.main): 0 success, 2 configuration error (message on stderr,
naming the field), 3 instability. Runs are the hydrostatic tank cut to a few
steps (t_end = 0.02 s, 400 water particles: well under a second once the
solver kernels are compiled); their output is read back (HDF5 with load_h5,
USD with pxr) and checked against the scene: frame times t_k = t_end k/frames,
and the initial pressure against the hydrostatic reference p = rho0 g (H - y).
"""

import subprocess
import sys

import numpy as np
import pytest
import warp as wp

from warpsph import builtin_names, builtin_scene, load_scene
from warpsph.cli import main
from warpsph.scenes import builtin_text
from warpsph.io import load_h5

RHO0, G, DEPTH = 1000.0, 9.81, 0.5  # the hydrostatic scene: water of depth H = 0.5 m
WATER_COUNT = 400  # (0.5 m / 0.025 m)^2 particles


def test_list(capsys):
    """`list` prints every built-in scene with its description."""
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == builtin_names()
    for line, name in zip(lines, builtin_names()):
        assert builtin_scene(name).scene.description in line


@pytest.mark.parametrize("name", ["poiseuille", "dam-break"])
def test_show_reads_back(capsys, name):
    """`show NAME` prints TOML that load_scene reads back equal to the built-in scene."""
    assert main(["show", name]) == 0
    out = capsys.readouterr().out
    assert load_scene(out, is_text=True) == builtin_scene(name)


def test_show_unknown_scene(capsys):
    assert main(["show", "no-such-scene"]) == 2
    err = capsys.readouterr().err
    assert "no-such-scene" in err and "built-in: " in err and "hydrostatic" in err


def test_run_bad_scene_name(capsys, tmp_path):
    """A name that is neither a file nor a built-in scene: code 2, the name and the choices on stderr."""
    assert main(["run", "no-such-scene", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("warpsph: error: scene 'no-such-scene': neither a file nor a built-in scene")
    for name in builtin_names():
        assert name in err
    assert not any(tmp_path.iterdir())  # failed before writing anything


@pytest.mark.parametrize("args,needle", [(["--t-end", "-1"], "--t-end = -1.0: must be > 0"),
                                         (["--frames", "0"], "--frames = 0: must be >= 1")])
def test_run_bad_override(capsys, tmp_path, args, needle):
    assert main(["run", "hydrostatic", "--out", str(tmp_path), "--quiet", *args]) == 2
    assert needle in capsys.readouterr().err


def _check_hydrostatic_output(path, frames, t_end, count=WATER_COUNT):
    """Read an HDF5 run back: frame times, layer size, finite state, initial hydrostatic pressure."""
    run = load_h5(path)
    assert len(run) == frames + 1
    # advance_to stops within 1e-6 dt (dt ~ 3e-4 s) of each frame time
    np.testing.assert_allclose(run.times, t_end * np.arange(frames + 1) / frames, rtol=0, atol=1e-9)
    assert list(run.layers) == ["water"]
    assert run.layers["water"]["particle_count"] == count
    x = run.field("water", "position")
    p = run.field("water", "pressure")
    assert x.shape == (frames + 1, count, 3) and p.shape == (frames + 1, count)
    for name in ("position", "velocity", "pressure", "density"):
        assert np.isfinite(run.field("water", name)).all()
    # p(t = 0) = rho0 g (H - y) (Tait inverted at build time, re-evaluated in float32:
    # 7 B eps32 = 7 * 69143 Pa * 6e-8 = 0.03 Pa; we allow 0.1 Pa = 2e-5 rho0 g H)
    np.testing.assert_allclose(p[0], RHO0 * G * (DEPTH - x[0, :, 1]), rtol=0, atol=0.1)
    return run


def test_run_hydrostatic(capsys, tmp_path):
    """`run hydrostatic --t-end 0.02 --frames 2`: writes .h5 and .xmf, 3 frames at t = 0, 0.01, 0.02."""
    code = main(["run", "hydrostatic", "--out", str(tmp_path), "--t-end", "0.02", "--frames", "2", "--quiet"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert f"water {WATER_COUNT}" in captured.out and "frames       2" in captured.out
    h5, xmf = tmp_path / "hydrostatic.h5", tmp_path / "hydrostatic.xmf"
    assert h5.is_file() and xmf.is_file() and not (tmp_path / "hydrostatic.usdc").exists()
    assert str(h5) in captured.out
    _check_hydrostatic_output(h5, 2, 0.02)
    assert "Xdmf" in xmf.read_text()


def test_run_usd(capsys, tmp_path):
    """`--usd` also writes a .usdc whose points equal the HDF5 positions frame by frame."""
    from pxr import Usd, UsdGeom

    code = main(["run", "hydrostatic", "--out", str(tmp_path), "--t-end", "0.02", "--frames", "2", "--quiet",
                 "--usd"])
    assert code == 0, capsys.readouterr().err
    run = _check_hydrostatic_output(tmp_path / "hydrostatic.h5", 2, 0.02)
    stage = Usd.Stage.Open(str(tmp_path / "hydrostatic.usdc"))
    assert stage.GetStartTimeCode() == 0 and stage.GetEndTimeCode() == 2
    points = UsdGeom.Points(stage.GetPrimAtPath("/World/water"))
    assert points
    x = run.field("water", "position")
    for k in range(3):
        pts = np.array(points.GetPointsAttr().Get(k), dtype=np.float32)
        np.testing.assert_array_equal(pts, x[k])  # both float32: bit for bit


def test_run_no_h5(capsys, tmp_path):
    """`--no-h5` without `--usd` writes nothing but still runs."""
    assert main(["run", "hydrostatic", "--out", str(tmp_path), "--t-end", "0.005", "--frames", "1", "--quiet",
                 "--no-h5"]) == 0
    assert "steps" in capsys.readouterr().out
    assert not (tmp_path / "hydrostatic.h5").exists()


@pytest.mark.parametrize("every", ["10", "0"])
def test_run_checkpoint_every_needs_h5(capsys, tmp_path, every):
    """`--checkpoint-every` asks for checkpoints, which come with HDF5 output only: with `--no-h5`
    (or a scene with output.h5 = false) it is an error (exit 2) before anything runs, not ignored;
    0 (after every batch) too. The scene's own checkpoint_every (default 600 s) stays silent."""
    out = tmp_path / "out"
    assert main(["run", "hydrostatic", "--out", str(out), "--t-end", "0.005", "--frames", "1", "--quiet",
                 "--no-h5", "--checkpoint-every", every]) == 2
    err = capsys.readouterr().err
    assert "checkpoints need HDF5 output (--h5)" in err and "--no-h5" in err and "Traceback" not in err
    assert not out.exists()
    text = builtin_text("hydrostatic")
    assert "\n[output]\n" in text
    scene = tmp_path / "no_h5.toml"
    scene.write_text(text.replace("\n[output]\n", "\n[output]\nh5 = false\n", 1))
    assert main(["run", str(scene), "--out", str(out), "--t-end", "0.005", "--frames", "1", "--quiet",
                 "--checkpoint-every", every]) == 2
    assert "the scene's output.h5 = false" in capsys.readouterr().err
    assert main(["run", str(scene), "--out", str(out), "--t-end", "0.005", "--frames", "1", "--quiet"]) == 0
    assert "steps" in capsys.readouterr().out and not list(out.glob("*.h5"))


@pytest.mark.skipif(wp.is_cuda_available(), reason="cuda:7 may exist on a CUDA machine")
def test_run_missing_device(capsys, tmp_path):
    assert main(["run", "hydrostatic", "--out", str(tmp_path), "--device", "cuda:7", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "device = 'cuda:7': not available here" in err and "cpu" in err


def test_run_edited_file(capsys, tmp_path):
    """The workflow `show > file`, edit, `run file`: the run follows the edits."""
    assert main(["show", "hydrostatic"]) == 0
    text = capsys.readouterr().out
    for old in ('name = "hydrostatic"', "t_end = 2.0", "frames = 20"):
        assert old in text
    text = text.replace('name = "hydrostatic"', 'name = "edited"').replace("t_end = 2.0", "t_end = 0.01")
    text = text.replace("frames = 20", "frames = 1")
    path = tmp_path / "edited.toml"
    path.write_text(text)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    run = _check_hydrostatic_output(out / "edited.h5", 1, 0.01)
    assert load_scene(run.scene_toml, is_text=True) == load_scene(str(path))
    # a bad edit fails before running, naming the field
    path.write_text(text.replace("dx = 0.025", "dx = -0.025"))
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    assert "solver.dx = -0.025 [m]: must be > 0.0" in capsys.readouterr().err


def test_help_subprocess():
    """`python -m warpsph.cli --help` exits 0 and names the three commands."""
    res = subprocess.run([sys.executable, "-m", "warpsph.cli", "--help"], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    for word in ("list", "show", "run"):
        assert word in res.stdout


def test_run_help_in_process(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for opt in ("--out", "--device", "--t-end", "--frames", "--usd", "--quiet"):
        assert opt in out


def test_no_command_is_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
