"""The Wendland C2 smoothing function (warpsph/smoothing.py) against its definition, and the
run-time kernel choice (``solver.kernel``, ``Space.kind``).

Reference (Wendland 1995; Dehnen & Aly 2012, table 1), support 2h, q = r/h, u = 1 - q/2:

    W = A_d / h^d u^4 (1 + 2q)   (d = 2, 3),   W = A_1 / h u^3 (1 + 3q/2)   (d = 1)
    A_1 = 5/8, A_2 = 7/(4 pi), A_3 = 21/(16 pi);   F = (1/r) dW/dr.

The @wp.func versions run in float32: ROUND_WP = 2e-6 in units of A_d/h^d (W) and
A_d/h^(d+2) (F), as for the cubic B-spline (tests/test_smoothing.py).
"""

import math

import numpy as np
import pytest
import warp as wp
from scipy import integrate, special

from warpsph.builder import ModelBuilder
from warpsph.config import ConfigError, MaterialWater, SolverConfig
from warpsph.params import from_dict
from warpsph.kernels_space import Space, kernel_f, kernel_w
from warpsph.smoothing import (KERNELS, cubic_f_np, cubic_norm, cubic_w_np, kernel_index, kernel_norm, wendland_f_np,
                               wendland_norm, wendland_w_np)

wp.set_module_options({"enable_backward": False})

ROUND_WP = 2e-6
DIMS = [1, 2, 3]
SOLID_ANGLE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}


@wp.kernel
def eval_space(space: Space, r: wp.array(dtype=float), h: float, w: wp.array(dtype=float), f: wp.array(dtype=float)):
    i = wp.tid()
    w[i] = kernel_w(space, r[i], h)
    f[i] = kernel_f(space, r[i], h)


def evaluate(kernel: str, r, h: float, dim: int, device="cpu"):
    """(W, F) through Space.kind dispatch, the way every neighbour loop calls them."""
    space = Space()
    space.dim = dim
    space.kind = kernel_index(kernel)
    space.norm = kernel_norm(kernel, dim)
    ra = wp.array(np.asarray(r, np.float32), dtype=float, device=device)
    w = wp.zeros(ra.shape[0], dtype=float, device=device)
    f = wp.zeros(ra.shape[0], dtype=float, device=device)
    wp.launch(eval_space, dim=ra.shape[0], inputs=[space, ra, float(h)], outputs=[w, f], device=device)
    return w.numpy().astype(np.float64), f.numpy().astype(np.float64)


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("kernel", KERNELS)
def test_dispatch_matches_numpy(kernel, dim):
    """kernel_w / kernel_f with Space.kind give the NumPy float64 formula of that kernel on [0, 3h]
    to float32 rounding (a wrong kind, norm or branch is off by O(1) in these units)."""
    h = 0.7
    ref_w, ref_f = {"cubic": (cubic_w_np, cubic_f_np), "wendland-c2": (wendland_w_np, wendland_f_np)}[kernel]
    c = kernel_norm(kernel, dim)
    r = np.linspace(0.0, 3.0 * h, 2001).astype(np.float32).astype(np.float64)
    w, f = evaluate(kernel, r, h, dim)
    np.testing.assert_allclose(w, ref_w(r, h, dim), rtol=0, atol=ROUND_WP * c / h**dim)
    np.testing.assert_allclose(f, ref_f(r, h, dim), rtol=0, atol=ROUND_WP * c / h ** (dim + 2))


@pytest.mark.parametrize("dim", DIMS)
def test_wendland_normalisation(dim):
    """int W dV = 1 and int x_k d_k W dV = -1 (by parts; radially (1/d) r^2 F), by scipy quad on the
    single polynomial piece [0, 2h]: exact up to its ~1e-15 error estimate; bound 1e-12."""
    h = 1.3
    om = SOLID_ANGLE[dim]
    val, err = integrate.quad(lambda r: om * r ** (dim - 1) * wendland_w_np(r, h, dim), 0.0, 2.0 * h)
    assert err < 1e-12 and abs(val - 1.0) < 1e-12, val
    mom, err = integrate.quad(lambda r: om * r ** (dim + 1) * wendland_f_np(r, h, dim) / dim, 0.0, 2.0 * h)
    assert err < 1e-12 and abs(mom + 1.0) < 1e-12, mom


@pytest.mark.parametrize("dim", DIMS)
def test_wendland_gradient_is_finite_difference(dim):
    """r F equals the central difference of W (float64, step 1e-4 h): truncation (d/h)^2/6 max|f'''|
    with |f'''| <= 15 in units A_d/h^(d+1) -> 2.5e-8, rounding 1e-12/1e-4; bound 1e-7."""
    h = 0.2
    d = 1e-4 * h
    r = np.linspace(0.0, 2.2 * h, 221)
    fd = (wendland_w_np(r + d, h, dim) - wendland_w_np(np.abs(r - d), h, dim)) / (2 * d)
    err = np.abs(r * wendland_f_np(r, h, dim) - fd) * h ** (dim + 1) / wendland_norm(dim)
    assert err.max() < 1e-7, err.max()


@pytest.mark.parametrize("dim", DIMS)
def test_wendland_sign_and_support(dim):
    """W > 0 and F < 0 on [0, 2h), W = F = 0 from 2h on (float32 dispatch)."""
    h = 0.05
    w, f = evaluate("wendland-c2", np.linspace(0.0, 2.0 * h * (1 - 1e-3), 1001), h, dim)
    assert np.all(w > 0.0) and np.all(f < 0.0)
    w, f = evaluate("wendland-c2", np.linspace(2.0 * h, 10.0 * h, 200), h, dim)
    assert np.all(w == 0.0) and np.all(f == 0.0)


def hankel_2d(w_np, h: float, k: float) -> float:
    """2-D Fourier transform of a radial W: What(k) = 2 pi int_0^2h W(r) J0(k r) r dr."""
    val, _ = integrate.quad(lambda r: 2.0 * math.pi * r * w_np(r, h, 2) * special.j0(k * r), 0.0, 2.0 * h,
                            limit=400)
    return val


def test_fourier_transform_sign_decides_pairing():
    """Dehnen & Aly (2012, section 3.3): a kernel whose Fourier transform goes negative has a pairing
    instability; Wendland functions' transforms are positive. In 2-D at h = 1: the cubic B-spline's
    transform goes negative (measured min -6.4e-4 of What(0) = 1, at k h = 7.35; bound -1e-4), the
    Wendland C2 transform stays > 0 on k h in (0, 25] (it decays as (kh)^-5: measured 7.6e-6 at the
    end; bound 1e-9, far above quad's rounding, ~1e-12)."""
    ks = np.linspace(0.05, 25.0, 500)
    cub = np.array([hankel_2d(cubic_w_np, 1.0, k) for k in ks])
    wen = np.array([hankel_2d(wendland_w_np, 1.0, k) for k in ks])
    assert abs(hankel_2d(wendland_w_np, 1.0, 0.0) - 1.0) < 1e-12
    assert cub.min() < -1e-4, cub.min()  # it changes sign: the bound is not rounding
    assert wen.min() > 1e-9, wen.min()


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernels_share_support_and_unit_mass_on_the_lattice(kernel):
    """Both kernels vanish from 2h on and carry unit mass: on a 2-D lattice with h = 2 dx the sum
    dx^2 sum_b W is 1 within the Poisson-summation error (measured 0.99996 cubic, 1.0012 Wendland;
    bound 0.2 %), and W(2h) = 0. A norm swapped between them (A_2/C_2 = 0.82) fails by 18 %."""
    h = 2.0
    k = np.arange(-6, 7)
    gx, gy = np.meshgrid(k, k)
    w, _ = evaluate(kernel, np.hypot(gx, gy).ravel(), h, 2)
    assert abs(w.sum() - 1.0) < 2e-3, w.sum()
    w_edge, f_edge = evaluate(kernel, [2.0 * h, 2.0 * h * (1 + 1e-6)], h, 2)
    assert np.all(w_edge == 0.0) and np.all(f_edge == 0.0)


def test_every_neighbour_loop_goes_through_the_dispatch():
    """No Warp kernel module calls cubic_w / cubic_f directly: each must use kernel_w / kernel_f, so
    that solver.kernel reaches every layer (water, soil, coupling, interface, interpolation). Only
    kernels_space.py, which defines the dispatch, names them."""
    import re
    from pathlib import Path

    import warpsph

    root = Path(warpsph.__file__).parent
    for path in sorted(root.glob("kernels_*.py")):
        if path.name == "kernels_space.py":
            continue
        direct = re.findall(r"\b(?:cubic|wendland)_[wf]\(", path.read_text())
        assert not direct, (path.name, direct)


def test_solver_kernel_is_validated():
    """solver.kernel in a scene is checked when read, naming the field and the allowed values; the
    builder refuses an unknown name too, and a built model's Space carries the kernel's index."""
    assert from_dict(SolverConfig, {"dx": 0.01, "kernel": "wendland-c2", "h_factor": 1.6}, "solver").kernel == "wendland-c2"
    with pytest.raises(ConfigError, match=r"solver\.kernel = 'gaussian'.*wendland-c2"):
        from_dict(SolverConfig, {"dx": 0.01, "kernel": "gaussian"}, "solver")
    with pytest.raises(ConfigError, match="kernel = 'gaussian'"):
        ModelBuilder(2, 0.01, [0, 0], [1, 1], kernel="gaussian")
    with pytest.raises(ConfigError, match=r"solver\.h_factor = 1\.3: must be >= 1\.5"):
        from_dict(SolverConfig, {"dx": 0.01, "kernel": "wendland-c2"}, "solver")
    with pytest.raises(ConfigError, match=r"h_factor = 1\.3: must be >= 1\.5"):
        ModelBuilder(2, 0.01, [0, 0], [1, 1], kernel="wendland-c2")
    b = ModelBuilder(2, 0.1, [0, 0], [1, 1], h_factor=1.6, kernel="wendland-c2")
    b.add_water(MaterialWater(density=1000.0, sound_speed=20.0))
    b.add_block("water", [0.0, 0.0], [0.5, 0.5])
    model = b.finalize("cpu")
    assert model.kernel == "wendland-c2" and model.space.kind == 1
    assert model.space.norm == pytest.approx(wendland_norm(2))


def _poiseuille_centre_excess(kernel: str, h_factor: float, n: int = 20) -> float:
    """Relative excess of u_x over the series solution in the middle fifth of the channel at t = 1 s
    (steady: 10 L^2/(pi^2 nu)), for the built-in poiseuille scene at dx = L/n."""
    import warpsph
    from warpsph import analysis as A
    from warpsph.simulation import Simulation

    sc = warpsph.builtin_scene("poiseuille")
    sc.solver.dx, sc.solver.h_factor, sc.solver.kernel = 1e-3 / n, h_factor, kernel
    sim = Simulation(sc, "cpu")
    sim.advance_to(1.0)
    f = sim.frame().layers["water"]
    y, u = f["position"][:, 1], f["velocity"][:, 0]
    mid = np.abs(y - 5e-4) < 1e-4
    return float(np.mean(u[mid] / A.poiseuille_velocity(y[mid], 1.0) - 1.0))


def test_poiseuille_floor_is_the_laplacian_lattice_gain():
    """At fixed h/dx the steady Poiseuille error does not vanish with dx: the Morris operator on a
    lattice has a gain G (smoothing.lattice_laplacian_gain, with eta^2 = 0.01 h^2), so the flow runs
    at 1/G of its speed. Measured centre excess at n = 20 (n = 40) against 1/G - 1:
    cubic 1.3 dx 0.49 % (0.18 %) / 0.02 %; cubic 1.6 dx 2.27 % (1.93 %) / 1.88 %;
    Wendland 1.6 dx 2.18 % (1.84 %) / 1.75 %; Wendland 2.0 dx 1.94 % (1.56 %) / 1.53 %. What is
    left, 0.39-0.47 % at n = 20 and 0.03-0.16 % at n = 40, falls with dx. Test: each case's excess
    minus 1/G - 1 equals the cubic h = 1.3 dx case's within 0.15 % (the spread of that remainder at
    n = 20 is 0.09 %); a gain off by a factor of two in (1 - G) fails by >= 0.75 %."""
    from warpsph.smoothing import lattice_laplacian_gain

    def rest(kernel, hf):
        return _poiseuille_centre_excess(kernel, hf) - (1.0 / lattice_laplacian_gain(kernel, hf) - 1.0)

    base = rest("cubic", 1.3)
    assert 0.0 < base < 0.006, base  # the discretisation's own part at n = 20 (measured 0.47 %)
    for kernel, hf in (("cubic", 1.6), ("wendland-c2", 1.6), ("wendland-c2", 2.0)):
        assert abs(rest(kernel, hf) - base) < 0.0015, (kernel, hf, rest(kernel, hf), base)
