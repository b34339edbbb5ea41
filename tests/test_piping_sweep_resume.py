"""piping_sweep.py in parts: --checkpoint, --wall-limit and --resume give the uninterrupted series.

A dx 1.25 mm ramp takes longer than one GPU call (600 s), so the run must stop after a frame and go on
in the next call. On the CPU Warp runs kernels serially and a checkpoint holds the whole state, so the
series resumed twice must equal the one run through, frame for frame and bit for bit (wall times
aside); the step counts must match too, also where a kill fell between the checkpoint and the record.
Resuming with other arguments must refuse, naming them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import load_script

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
ARGS = ["hold", "sheet-pile-loose", "--device", "cpu", "--direct", "--t-end", "0.0015", "--frames", "3"]


@pytest.fixture(scope="module")
def sweep():
    return load_script(BENCH / "piping_sweep.py")


def _series(path):
    rec = json.loads(Path(path).read_text())
    rec.pop("wall")
    return rec


def test_resumed_series_equals_the_uninterrupted_one(sweep, tmp_path):
    whole, parts = tmp_path / "whole.json", tmp_path / "parts.json"
    sweep.main(ARGS + ["--json", str(whole)])
    sweep.main(ARGS + ["--json", str(parts), "--checkpoint", "--wall-limit", "0"])  # stops after frame 1
    assert len(_series(parts)["t"]) == 1
    sweep.main(ARGS + ["--json", str(parts), "--checkpoint", "--wall-limit", "0", "--resume"])  # frame 2
    assert len(_series(parts)["t"]) == 2
    # a kill between the checkpoint's write and the record's rename: the checkpoint is at frame 2, the
    # record of frame 2 is in parts.json.tmp, parts.json still at frame 1; the resume must take the .tmp
    two = json.loads(parts.read_text())
    parts.with_name(parts.name + ".tmp").write_text(json.dumps(two))
    parts.write_text(json.dumps({k: v[:1] if isinstance(v, list) and len(v) == 2 else v for k, v in two.items()}))
    sweep.main(ARGS + ["--json", str(parts), "--resume"])  # frame 3, the end
    a, b = _series(whole), _series(parts)
    assert len(a["t"]) == 3
    assert a == b  # every recorded series, the step counts included, bit for bit


def test_resume_with_other_arguments_refuses(sweep, tmp_path):
    out = tmp_path / "run.json"
    sweep.main(ARGS + ["--json", str(out), "--checkpoint", "--wall-limit", "0"])
    with pytest.raises(SystemExit, match="seed"):
        sweep.main(ARGS + ["--json", str(out), "--resume", "--jitter", "1e-4", "--seed", "3"])
    with pytest.raises(SystemExit, match="another scene"):
        sweep.main(ARGS + ["--json", str(out), "--resume", "--dx", "0.0025"])
    with pytest.raises(SystemExit, match="not found"):
        sweep.main(ARGS + ["--json", str(tmp_path / "none.json"), "--resume"])
