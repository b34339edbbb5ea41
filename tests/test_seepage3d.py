"""The 3-D Laplace reference round a sheet pile of finite width (warpsph.seepage3d)."""

import numpy as np
import pytest

from warpsph import seepage, seepage3d

pytest.importorskip("scipy")

TANK = dict(W=0.4, T=0.15, x_p=0.2025, D=0.075, thickness=0.005)


def test_full_width_is_the_2d_solution():
    """A pile across the whole depth: the field is the 2-D one at every z (to the CG
    tolerance), and so is Terzaghi's prism head (the same quadrature in x, trapezoid in z)."""
    f2 = seepage.solve_sheet_pile(dx=0.005, **TANK)
    f3 = seepage3d.solve_sheet_pile_3d(L=0.02, width=(0.0, 0.02), dx=0.005, **TANK)
    assert max(np.abs(f3.h[k] - f2.h).max() for k in range(f3.h.shape[0])) < 1e-8
    assert f3.prism_excess_head() == pytest.approx(f2.prism_excess_head(), abs=1e-8)


def _small(width):
    return seepage3d.solve_sheet_pile_3d(W=0.2, T=0.1, x_p=0.105, D=0.05, L=0.1, width=width, dx=0.01,
                                         thickness=0.01)


def test_open_ends_balance_symmetry_and_the_stencil():
    """Ends open: what enters upstream leaves downstream; the field is symmetric about the
    pile's centre plane; every soil cell away from the surface and the pile satisfies the
    7-point stencil (6 h = sum of its neighbours, the faces it shares with the walls closed)."""
    f = _small((0.03, 0.07))
    q_in, q_out = f.surface_flux()
    assert q_in > 0 and q_out == pytest.approx(q_in, rel=1e-7)
    np.testing.assert_allclose(f.h, f.h[::-1], atol=1e-9)
    h = f.h
    nz, ny, nx = h.shape
    pad = np.pad(h, 1, mode="edge")  # a closed wall: the ghost equals the cell (no flux)
    lap = sum(np.roll(pad, s, a) for a in range(3) for s in (1, -1))[1:-1, 1:-1, 1:-1] - 6 * h
    near_pile = np.zeros_like(h, bool)  # the pile's cells (column 10, top 5 rows, z cells 3-6) and their neighbours
    near_pile[2:8, ny - 6:, 9:12] = True
    free = ~near_pile
    free[:, -1, :] = False  # the surface row (Dirichlet faces)
    assert free.sum() > 1500 and np.abs(lap[free]).max() < 1e-8


def test_water_round_the_ends_raises_the_prism_head():
    """Seepage round the ends shortens the path to the prism: its base head rises as the pile
    narrows, above the full-width (2-D) value, so Terzaghi's critical head falls."""
    heads = [_small(w).prism_excess_head() for w in ((0.0, 0.1), (0.02, 0.08), (0.03, 0.07))]
    assert heads[0] < heads[1] < heads[2], heads
    with pytest.raises(ValueError, match="width"):
        _small((0.07, 0.03))
