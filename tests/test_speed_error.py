"""The speed-against-error report (benchmarks/speed_error.py, issue 6): the observed order and the
cost slope it prints are those of the series it reads."""

import json
from pathlib import Path

import pytest
from conftest import load_script

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def se():
    return load_script(BENCH / "speed_error.py")


def test_order_and_cost_slope_of_a_power_law(se, tmp_path):
    """e = 3 N^-2 with wall time w = N^3 (2-D, dt ~ dx): order 2 and error ~ wall^(-2/3) between
    every pair; a failed row (no error) is skipped; the two file formats give the same series."""
    rows = [dict(n=n, wall_s=float(n) ** 3, l2_steady=3.0 * n**-2.0) for n in (10, 20, 40)]
    rows.append(dict(error="blew up"))
    a = tmp_path / "a.json"
    a.write_text(json.dumps({"device": "cardA", "results": {"poiseuille": rows}}))
    b = tmp_path / "b.json"
    b.write_text(json.dumps({"device": "cardB", "rows": [dict(case="submerged-soil", dx=1.0 / n, wall_s=float(n) ** 3,
                                                                 pore_pressure=3.0 * n**-2.0) for n in (40, 10, 20)]}))
    c = tmp_path / "c.json"  # darcy_reservoirs.py --dx: a bare list of rows, each with its case, device and k
    c.write_text(json.dumps([dict(case="darcy-reservoirs", device="cpu", k=k, dx=1.0 / n, wall_s=float(n) ** 3,
                                  flux_error=s * n**-2.0) for n in (20, 10, 40) for k, s in ((1e-3, 3.0), (1e-4, 5.0))]))
    device, darcy = se.series(str(c))
    assert device == "cpu" and sorted(darcy) == ["darcy-reservoirs k=0.0001", "darcy-reservoirs k=0.001"]  # one series per k
    for path, case in ((a, "poiseuille"), (b, "submerged-soil"), (c, "darcy-reservoirs k=0.001"),
                       (c, "darcy-reservoirs k=0.0001")):
        _, cases = se.series(str(path))
        pts = cases[case]
        assert [round(p[0]) for p in pts] == [10, 20, 40]  # sorted by resolution, the failed row gone
        for p, s in se.orders(pts):
            assert p == pytest.approx(2.0) and s == pytest.approx(-2.0 / 3.0)
    text = se.table({"cardA": se.series(str(a))[1]})
    assert "| poiseuille | cardA | 20 | 8e+03 | 0.0075 | 2.00 | -0.67 |" in text
    se.main([str(a), str(b), "--md", str(tmp_path / "t.md"), "--png", str(tmp_path / "p.png")])
    assert (tmp_path / "t.md").read_text().count("\n") == 2 + 6
    assert (tmp_path / "p.png").stat().st_size > 1000  # matplotlib is a core dependency


def test_a_float64_series_is_its_own_line(se, tmp_path):
    """The same device in float32 (or a file from before the precision was recorded) and in float64 (a run of
    the benchmarks/float64_build.py copy) are two series, not one."""
    rows = [dict(n=n, wall_s=float(n) ** 3, l2_steady=3.0 * n**-2.0) for n in (10, 20)]
    for name, extra in (("old", {}), ("f32", {"precision": "float32"}), ("f64", {"precision": "float64"})):
        (tmp_path / f"{name}.json").write_text(json.dumps({"device": "cpu (1 thread)", **extra,
                                                            "results": {"poiseuille": rows}}))
    labels = [se.series(str(tmp_path / f"{name}.json"))[0] for name in ("old", "f32", "f64")]
    assert labels == ["cpu (1 thread)", "cpu (1 thread)", "cpu (1 thread), float64"]


def test_a_ramp_is_a_critical_head_point_and_files_join_into_a_series(se, tmp_path):
    """A piping_sweep.py ramp file is one point: |H/H_ref - 1| at 0.5 mm of prism heave, read by
    heave_onset_reading, at resolution 1/dx, costing its wall time or its particle-steps. Two files of one card
    make one series (order from the pair); with --cost particle-steps, files of two cards do too, and a later
    point replaces one at the same resolution."""
    def ramp(dx, err, device, particles, steps, wall):
        t = [0.1 * i for i in range(1, 21)]
        ref = 0.2
        # the heave passes 0.5 mm at t = 0.5 s, where the head (rising 0.01 m/s) is ref (1 + err)
        H = [ref * (1 + err) + 0.01 * (ti - 0.5) for ti in t]
        return dict(mode="ramp", scene="sheet-pile-dense", dx=dx, reference=ref, gpu=device, device="cuda:0",
                    particles=particles, t=t, H=H, heave=[1e-3 * ti for ti in t], wall=[wall] * 20,
                    steps=[steps] * 20)
    files = [(0.005, 0.08, "cardA", 100, 1000, 10.0), (0.0025, 0.02, "cardA", 400, 2000, 40.0),
             (0.00125, 0.005, "cardB", 1600, 4000, 90.0)]
    paths = []
    for k, f in enumerate(files):
        paths.append(tmp_path / f"r{k}.json")
        paths[-1].write_text(json.dumps(ramp(*f)))
    device, cases = se.series(str(paths[0]))
    (res, wall, err), = cases["critical-head sheet-pile-dense"]
    assert device == "cardA" and res == pytest.approx(200) and wall == 10.0 and err == pytest.approx(0.08, rel=1e-9)
    _, cases = se.series(str(paths[0]), "particle-steps")
    assert cases["critical-head sheet-pile-dense"][0][1] == 100 * 1000
    md = tmp_path / "t.md"
    se.main([str(p) for p in paths] + ["--md", str(md)])
    text = md.read_text()
    assert "| critical-head sheet-pile-dense | cardA | 400 | 40 | 0.02 | 2.00 |" in text  # log(0.08/0.02)/log(2)
    assert "| critical-head sheet-pile-dense | cardB | 800 | 90 | 0.005 |  |" in text
    se.main([str(p) for p in paths] + [str(paths[1]), "--md", str(md), "--cost", "particle-steps"])
    rows = [ln for ln in md.read_text().splitlines() if ln.startswith("| critical-head")]
    assert len(rows) == 3 and all("| any card |" in ln for ln in rows)
    assert "| 800 | 6.4e+06 | 0.005 | 2.00 |" in rows[2]
