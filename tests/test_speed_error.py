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
