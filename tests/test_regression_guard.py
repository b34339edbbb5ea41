"""The throughput no-regression guard (benchmarks/regression.py, issue 6): each new figure is
compared with the last one recorded for the same case, card and size, and no other."""

import json
from pathlib import Path

import pytest
from conftest import load_script

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def reg():
    return load_script(BENCH / "regression.py")


def row(n, ms, device="NVIDIA H100 80GB HBM3"):
    return {"device": device, "particles": n, "step_ms": ms, "ns_per_particle_step": ms / n * 1e6}


def test_compares_with_the_latest_figure_of_the_same_card_case_and_size(reg, tmp_path):
    path = str(tmp_path / "h.json")
    reg.record([row(1_000_000, 2.0), row(4_000_000, 7.5)], "water", path, rev="aaa")
    reg.record([row(1_000_000, 1.8)], "water", path, rev="bbb")  # the later figure is the baseline
    reg.record([row(1_000_000, 1.0, "NVIDIA H200")], "water", path, rev="ccc")  # another card
    reg.record([row(1_000_000, 3.0)], "soil", path, rev="ddd")  # another case
    hist = reg.load(path)
    assert len(hist) == 5 and hist[0]["commit"] == "aaa"
    lines = reg.compare([row(1_020_000, 1.9), row(4_000_000, 9.0), row(100_000, 0.4)], hist, "water")
    # 1.9 / 1.8 (bbb, not aaa, not the H200's 1.0): within 10 %, no flag
    assert "ratio 1.056" in lines[0] and "bbb" in lines[0] and "REGRESSION" not in lines[0]
    assert "ratio 1.200" in lines[1] and "REGRESSION" in lines[1]  # 9.0 / 7.5
    assert "no figure recorded" in lines[2]  # 1e5 is not within 5 % of any recorded size
    assert "ratio 3.000" in reg.compare([row(1_000_000, 3.0, "NVIDIA H200")], hist, "water")[0]
    direct = dict(row(1_000_000, 1.9), graph=False)  # direct launches are not compared with captured figures
    assert "no figure recorded" in reg.compare([direct], hist, "water")[0]
    reg.record([direct], "water", path, rev="eee")
    assert "ratio 1.000" in reg.compare([direct], reg.load(path), "water")[0]
    assert "bbb" in reg.compare([row(1_000_000, 1.8)], reg.load(path), "water")[0]  # captured: still bbb
    # other block sizes and the float64 build are their own series (a 128-thread or fp64 row is never
    # compared with the 256-thread float32 figures above)
    for other in (dict(row(1_000_000, 1.7), block_dim=128), dict(row(1_000_000, 3.4), dtype="fp64")):
        assert "no figure recorded" in reg.compare([other], reg.load(path), "water")[0]
        reg.record([other], "water", path, rev="fff")
        assert "ratio 1.000" in reg.compare([other], reg.load(path), "water")[0]
    assert "bbb" in reg.compare([row(1_000_000, 1.8)], reg.load(path), "water")[0]


def test_record_keeps_the_history_whole(reg, tmp_path):
    path = tmp_path / "h.json"
    reg.record([row(10, 1.0, "cpu")], "coupled", str(path), rev="x")
    assert not (tmp_path / "h.json.tmp").exists()
    assert json.loads(path.read_text())[0]["case"] == "coupled"
    assert reg.load(str(tmp_path / "missing.json")) == []


def test_the_recorded_gpu_figures_are_in_the_history(reg):
    """The figures of RESULTS.md's throughput tables are the guard's first baselines."""
    hist = reg.load()
    h100 = {(e["case"], e["commit"], e["particles"]): e["step_ms"] for e in hist
            if e["device"] == "NVIDIA H100 80GB HBM3"}
    assert h100[("water", "325bea0", 999_698)] == pytest.approx(1.99, abs=0.005)
    assert h100[("water", "21f5ede", 3_998_792)] == pytest.approx(7.59, abs=0.005)
    assert h100[("soil", "09d8952", 999_698)] == pytest.approx(3.11, abs=0.005)
