"""The bubble's shape measure (warpsph.bubble.bubble_shape) against closed forms: a disc and an
ellipse cut from a particle lattice (host side only, no kernels)."""

import numpy as np
import pytest

from warpsph.bubble import bubble_shape
from warpsph.geometry import lattice


def _cut(dx, a, b, centre=(0.5, 0.5)):
    x = lattice([0, 0], [1, 2], dx, 2)[:, :2]
    inside = ((x[:, 0] - centre[0]) / a) ** 2 + ((x[:, 1] - centre[1]) / b) ** 2 < 1
    return x[inside], x[~inside]


def _ellipse_circularity(a, b):
    """pi d_a / P for an ellipse: d_a = 2 sqrt(ab), P by Ramanujan's approximation (relative error
    below 1e-5 at b/a = 1/2)."""
    perimeter = np.pi * (3 * (a + b) - np.sqrt((3 * a + b) * (a + 3 * b)))
    return 2 * np.pi * np.sqrt(a * b) / perimeter


@pytest.mark.parametrize("dx", [0.025, 0.0125])
def test_circularity_of_a_disc_and_an_ellipse(dx):
    """Hysing et al.'s (2009) circularity of lattice cuts of R/dx = 10 and 20. The lattice's staircase
    is smoothed by the h = 2 dx colour (measured: 0.997 for the disc at both; the 2:1 ellipse (its
    closed form 0.9172) 0.9176 and 0.9142). Bounds: 0.5 % on circularity, a third of the change from
    1 to Hysing's minimum 0.9013 for case 1, and 1 % on the area (the staircase's dx/R first-order
    error at R/10 is ~1.5 % of area per dx of offset, the cut is centred so it is smaller); the centre
    and extents within dx/2."""
    for a, b in ((0.25, 0.25), (0.35, 0.175)):
        light, heavy = _cut(dx, a, b)
        s = bubble_shape(light, heavy, dx)
        assert s["loops"] == 1, s
        assert abs(s["circularity"] - _ellipse_circularity(a, b)) < 0.005, (a, b, s)
        assert abs(s["area"] / (np.pi * a * b) - 1) < 0.01, (a, b, s)
        assert abs(s["x_max"] - s["x_min"] - 2 * a) < dx and abs(s["y_max"] - s["y_min"] - 2 * b) < dx, s
        assert abs(0.5 * (s["y_min"] + s["y_max"]) - 0.5) < 0.5 * dx, s


def test_circularity_falls_as_the_bubble_deforms_and_ignores_a_stray_particle():
    """Circularity decreases monotonically with the aspect ratio (closed form within 0.5 % at R/dx = 20;
    measured -0.3 % at each aspect ratio), a stray light particle away from the bubble is its own small
    region (or below the colour's 1/2, if alone) and does not count, and no light particle is an error. At R/10 the 2.1:1 ellipse reads
    +0.6 % high: the radius of curvature at its ends, b^2/a = 3.3 dx, is as small as the colour's
    support (4 dx), which rounds them off."""
    dx = 0.0125
    values = [bubble_shape(*_cut(dx, 0.25 * s, 0.25 / s), dx)["circularity"] for s in (1.0, 1.2, 1.45)]
    assert values[0] > values[1] > values[2]
    for s, v in zip((1.0, 1.2, 1.45), values):
        assert abs(v - _ellipse_circularity(0.25 * s, 0.25 / s)) < 0.005, (s, v)
    light, heavy = _cut(dx, 0.25, 0.25)
    for radius, loops in ((0.4 * dx, 1), (4 * dx, 2)):  # one stray particle (below c = 1/2), a small blob
        far = np.linalg.norm(heavy - [0.5, 1.2], axis=1) < radius
        s = bubble_shape(np.vstack([light, heavy[far]]), heavy[~far], dx)
        assert s["loops"] == loops and abs(s["circularity"] - values[0]) < 1e-6 and s["y_max"] < 0.8, (radius, s)
    with pytest.raises(ValueError, match="no region"):
        bubble_shape(np.empty((0, 2)), heavy, dx)


def test_hysing_reference_curves_are_consistent():
    """The digitized centroid and velocity curves (warpsph/data/hysing_case1.csv) agree with each other:
    the centroid's rise from t = 0.25 to 2.75 is the velocity's integral (trapezoids) within 1 % (the
    digitizing's reading error; per segment the slope scatters by 2 %, 5 % over the peak), and they extend to the paper's tabulated y_c(3) = 1.0813 within 0.005
    at the last velocity. A BubbleRise equal to the curves has zero curve errors in its summary."""
    from warpsph.bubble import HYSING1, BubbleRise, hysing_curves

    t_y, y_c, t_v, v_c = hysing_curves()
    assert len(t_y) == len(t_v) == 11 and np.all(np.diff(t_y) > 0)
    tt = np.linspace(t_y[0], t_y[-1], 2001)
    vv = np.interp(tt, t_v, v_c)
    rise = float(np.sum(0.5 * (vv[1:] + vv[:-1]) * np.diff(tt)))
    assert abs(rise / (y_c[-1] - y_c[0]) - 1) < 0.01, rise / (y_c[-1] - y_c[0])
    assert abs(y_c[-1] + v_c[-1] * (3.0 - t_y[-1]) - HYSING1["y_end"]) < 0.005
    t = np.linspace(0.05, 3.0, 6000)
    r = BubbleRise(t, np.interp(t, t_y, y_c), np.interp(t, t_v, v_c), 1, 1, 1.0)
    s = r.summary()
    assert abs(s["y_curve_max"]) < 1e-4 and s["v_curve_rms"] < 1e-4 and abs(s["v_curve_late"]) < 1e-4


def test_rising_bubble_overrides_are_checked_before_any_kernel():
    """rising_bubble's scene overrides: an unknown field and an out-of-range value are ConfigErrors
    naming the field, raised before the model is built."""
    from warpsph.bubble import rising_bubble
    from warpsph.params import ConfigError

    with pytest.raises(ConfigError, match="air.nope: no such scene field"):
        rising_bubble(overrides={"air.nope": 1.0})
    with pytest.raises(ConfigError, match=r"air\.surface_tension = -1\.0"):
        rising_bubble(overrides={"air.surface_tension": -1.0})
    with pytest.raises(ConfigError, match=r"air\.surface_tension = 'strong': must be a float"):
        rising_bubble(overrides={"air.surface_tension": "strong"})
    with pytest.raises(ConfigError, match=r"solver\.kernel = 'gaussian'"):
        rising_bubble(overrides={"solver.kernel": "gaussian"})
    with pytest.raises(ConfigError, match=r"solver\.variable_h = 'no': must be a bool"):
        rising_bubble(overrides={"solver.variable_h": "no"})
    with pytest.raises(ConfigError, match=r"solver\.h_factor = 1\.3: must be >= 1\.5 with solver\.kernel"):
        rising_bubble(overrides={"solver.kernel": "wendland-c2"})
