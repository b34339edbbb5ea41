"""benchmarks/float32_steps.py (issue 6, float32 against float64): it counts the increments a float32
step rounds away, and a compensated field (the position and its remainder) is frozen only where both stay."""

from pathlib import Path

import numpy as np
import pytest
from conftest import load_script

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def fs():
    return load_script(BENCH / "float32_steps.py")


def test_compare_counts_lost_increments_and_their_size(fs):
    """Four float32 values at 0.2: one gets 3 ulp, one a quarter ulp (rounded away), two nothing. The
    remainder of the compensated field keeps the quarter ulp: that value is unchanged but not frozen."""
    a0 = np.full((4, 1), 0.2, np.float32)
    ulp = np.spacing(np.float32(0.2))
    a1 = a0.copy()
    a1[0, 0] += 3 * ulp
    a1[1, 0] = np.float32(a1[1, 0] + np.float32(0.25) * ulp)  # rounds back to 0.2
    assert a1[1, 0] == a0[1, 0]
    r0 = np.zeros_like(a0)
    r1 = r0.copy()
    r1[1, 0] = 0.25 * ulp
    before = {"soil": {"position": (a0, r0), "density": (a0, None)}}
    after = {"soil": {"position": (a1, r1), "density": (a1, None)}}
    rows = fs.compare(before, after)
    pos, rho = rows["soil.position"], rows["soil.density"]
    assert pos["unchanged"] == pytest.approx(0.75) and rho["unchanged"] == pytest.approx(0.75)
    assert pos["frozen"] == pytest.approx(0.5)  # the remainder moved: not frozen
    assert rho["frozen"] == pytest.approx(0.75)
    assert pos["median_ulp"] == pytest.approx(3.0, rel=1e-6)


class _Arr:
    def __init__(self, a):
        self.a = np.asarray(a)

    def numpy(self):
        return self.a


def test_snapshot_orders_by_id_and_takes_the_independent_components(fs):
    """snapshot: rows in particle-id order whatever the storage order; in 2-D positions, remainders and
    velocities cut to (x, y); the stress as xx, yy, zz, xy (xz, yz only in 3-D); no stress for water."""
    from types import SimpleNamespace

    ids = np.array([2, 0, 1], np.int32)  # storage order: particle 2, 0, 1
    pos = np.array([[2.0, 20.0, 0.0], [0.0, 0.0, 0.0], [1.0, 10.0, 0.0]], np.float32)
    sig = np.array([np.arange(9).reshape(3, 3) + 100 * i for i in ids], np.float32)
    soil = SimpleNamespace(particle_id=_Arr(ids), particle_position=_Arr(pos), particle_position_residual=_Arr(pos / 1e9),
                           particle_velocity=_Arr(-pos), particle_density=_Arr(ids.astype(np.float32)),
                           particle_stress=_Arr(sig))
    water = SimpleNamespace(**{**vars(soil), "particle_stress": None})
    for dim, cols in ((2, [0, 4, 8, 1]), (3, [0, 4, 8, 1, 2, 5])):
        sim = SimpleNamespace(scene=SimpleNamespace(dim=dim), state=SimpleNamespace(layers={"soil": soil, "water": water}))
        snap = fs.snapshot(sim)
        x, r = snap["soil"]["position"]
        width = 2 if dim == 2 else 3
        np.testing.assert_array_equal(x, pos[[1, 2, 0], :width])
        np.testing.assert_array_equal(r, (pos / 1e9)[[1, 2, 0], :width])
        np.testing.assert_array_equal(snap["soil"]["velocity"][0], -pos[[1, 2, 0], :width])
        np.testing.assert_array_equal(snap["soil"]["density"][0][:, 0], [0.0, 1.0, 2.0])
        np.testing.assert_array_equal(snap["soil"]["stress"][0], sig[[1, 2, 0]].reshape(3, 9)[:, cols])
        assert snap["soil"]["stress"][1] is None and "stress" not in snap["water"]
