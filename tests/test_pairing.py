"""Pairing of fluid particles under a positive pressure (benchmarks/pairing.py, session 17): a
periodic box of one fluid at a uniform gauge pressure, its lattice jittered by 5 % dx, run for 0.6 s
with no forcing, should keep its spacing. Swegle et al. (1995): with the cubic B-spline, pairs closer
than 2h/3 (0.87 dx at h = 1.3 dx) are unstable under compression, at a rate ~ sqrt(p/rho)/h
against the viscous damping nu/h^2."""

from pathlib import Path

import pytest
from conftest import load_script

pairing = load_script(Path(__file__).resolve().parents[1] / "benchmarks" / "pairing.py")


@pytest.mark.parametrize("case", ["bubble's heavy fluid", "same, h = 1.0 dx", "same, at p0 = 0", "same, nu x 3"])
def test_spacing_holds_where_the_pairing_is_damped_or_absent(case):
    """Measured median nearest-neighbour spacing after 0.6 s: 0.96, 1.00, 0.95 (the jittered start),
    0.78 dx, with no particle closer than dx/2. Bound: median above 0.7 dx and no pair below dx/2 (the
    paired runs read 0.09-0.43 dx and 68-89 % below dx/2)."""
    row = next(c for c in pairing.CASES if c[0] == case)
    median, close, _ = pairing.run_case(*row[1:])
    assert median > 0.7 and close == 0.0, (case, median, close)


@pytest.mark.xfail(strict=True, reason="known defect: the cubic B-spline's compressive pairing (Swegle et al. "
                   "1995) in the rising bubble's light fluid (p/rho = 14.7 m^2/s^2); measured median 0.43 dx, "
                   "68 % of particles within dx/2 of another, with the default cubic kernel; solver.kernel = "
                   "wendland-c2 cures it (next test)")
def test_light_fluid_under_pressure_keeps_its_spacing():
    row = next(c for c in pairing.CASES if c[0] == "bubble's light fluid")
    median, close, _ = pairing.run_case(*row[1:])
    assert median > 0.7 and close == 0.0, (median, close)


@pytest.mark.parametrize("case", ["light fluid, Wendland C2, h = 1.6 dx", "same, Wendland C2, h = 2.0 dx",
                                  "heavy fluid, p0 x 10, Wendland C2, h = 1.6 dx"])
def test_wendland_kernel_holds_the_spacing_where_the_cubic_pairs(case):
    """The same boxes with solver.kernel = 'wendland-c2' (its Fourier transform is positive: no
    pairing mode, Dehnen & Aly 2012; h >= 1.5 dx, its smallest allowed). The cubic at 1.6 dx reads
    0.09 dx with 89 % below dx/2, and at 1.3 dx 0.43 dx for the light fluid and for the heavy one at
    10x the pressure. Measured with Wendland C2: 0.97, 1.00 and 0.97 dx, none below dx/2
    (benchmarks/results/cpu_pairing_s18.md). Bound as above: median above 0.7 dx, no pair below dx/2."""
    row = next(c for c in pairing.CASES if c[0] == case)
    median, close, _ = pairing.run_case(*row[1:])
    assert median > 0.7 and close == 0.0, (case, median, close)
