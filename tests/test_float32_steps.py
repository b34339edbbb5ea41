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
