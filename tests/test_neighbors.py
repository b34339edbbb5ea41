"""Neighbour search and cross-layer interpolation (warpsph/neighbors.py, kernels_neighbors.py)
against O(N^2) NumPy references.

Reference for the lists: b is a neighbour of destination point a iff
|x_a - x_b| < R, with the minimum-image distance along periodic axes, and the
segment x_a -> x_b does not cross a plate's mid-line. The kernel works in
float32, the reference in float64 on the same (float32-rounded) positions, so
pairs within 1e-5 R of the radius (or within 1e-6 of touching a plate line) may
go either way; every other pair must agree exactly. With the seeds used here
there are none or a handful of such pairs.

Reference for the interpolation: value_a = sum_b V_b f_b W(|x_a - x_b|, h),
shepard_a = sum_b V_b W_ab (cubic_w_np), returned as (value/shepard, shepard).
"""

import math

import numpy as np
import pytest
import warp as wp

from warpsph.builder import ModelBuilder
from warpsph.config import MaterialWater
from warpsph.neighbors import build_grid, interpolate, neighbor_lists
from warpsph.smoothing import cubic_w_np

wp.set_module_options({"enable_backward": False})

DX = 0.05
H = 1.3 * DX
R = 2.0 * H  # the model's search radius (support 2h)
TIE = 1e-5  # relative distance band around R where float32 and float64 may disagree


def make_model(dim, device, lo, hi, periodic=None, plates=()):
    """A water model over [lo, hi] (one block filling it), with optional thin plates (p0, p1, t)."""
    b = ModelBuilder(dim, DX, lo, hi, h_factor=1.3, gravity=[0.0] * dim, periodic=periodic)
    b.add_water(MaterialWater(sound_speed=10.0))
    b.add_block("water", lo, hi, pressure="zero")
    for p0, p1, t in plates:
        b.add_wall_plate(p0, p1, t)
    return b.finalize(device)


def random_points(rng, n, lo, hi, dim):
    """n uniform points in [lo, hi] as float64 (N, 3), z = 0 in 2-D, already rounded to float32."""
    x = np.zeros((n, 3))
    x[:, :dim] = rng.uniform(lo, hi, size=(n, dim))
    return x.astype(np.float32).astype(np.float64)


def to_wp(x, device):
    return wp.array(np.asarray(x, np.float32), dtype=wp.vec3, device=device)


def _cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def segments_cross(a, b, p, q):
    """(crosses, ambiguous) for segments a-b (arrays (..., 2)) and p-q (one segment), 2-D.

    Plain orientation test: they cross iff a, b lie strictly on opposite sides of
    line pq and p, q lie on opposite sides (or on) line ab. Ambiguous: one of the
    orientations is within 1e-6 of zero (float32 may decide either way).
    """
    o1 = _cross2(q - p, a - p)
    o2 = _cross2(q - p, b - p)
    o3 = _cross2(b - a, p - a)
    o4 = _cross2(b - a, q - a)
    crosses = (o1 * o2 < 0.0) & (o3 * o4 <= 0.0)
    eps = 1e-6
    amb = (np.abs(o1) < eps) | (np.abs(o2) < eps) | (np.abs(o3) < eps) | (np.abs(o4) < eps)
    return crosses, amb


def brute_force(src, dst, radius, length=None, periodic=(False, False, False), plates=()):
    """(expected, ambiguous) neighbour masks (Nd, Ns) by O(N^2) search."""
    d = dst[:, None, :] - src[None, :, :]
    for k in range(3):
        if periodic[k]:
            d[..., k] -= length[k] * np.round(d[..., k] / length[k])  # minimum image
    r = np.linalg.norm(d, axis=-1)
    expected = r < radius
    amb = np.abs(r - radius) < TIE * radius
    for p0, p1, _ in plates:
        xa = src[None, :, :2] + d[..., :2]  # the image of x_a nearest to x_b
        xb = np.broadcast_to(src[None, :, :2], xa.shape)
        cross, a2 = segments_cross(xa, xb, np.asarray(p0, float), np.asarray(p1, float))
        expected &= ~cross
        amb |= a2 & (r < radius * (1 + TIE))
    return expected, amb


def check_lists(count, nb, expected, amb, capacity=128):
    """Every list equals the brute-force set, up to ambiguous pairs; no duplicates, no truncation."""
    assert count.max() <= capacity, "capacity too small for this test"
    for a in range(len(count)):
        got = nb[a, : count[a]]
        assert len(set(got.tolist())) == count[a], f"duplicates in the list of {a}"
        got_mask = np.zeros(expected.shape[1], bool)
        got_mask[got] = True
        bad = (got_mask != expected[a]) & ~amb[a]
        assert not bad.any(), f"point {a}: missing {np.flatnonzero(bad & expected[a])}, " \
                              f"extra {np.flatnonzero(bad & got_mask)}"
    assert amb.sum() <= 0.001 * expected.sum()  # ties are rare: the comparison is not vacuous


def test_within_layer_2d(device):
    """(a) 2-D, src = dst (a layer's own neighbours, itself included at r = 0)."""
    rng = np.random.default_rng(1)
    lo, hi = [0.0, 0.0], [1.0, 0.8]
    model = make_model(2, device, lo, hi)
    x = random_points(rng, 700, lo, hi, 2)
    count, nb = neighbor_lists(model, to_wp(x, device), to_wp(x, device), R)
    expected, amb = brute_force(x, x, R)
    check_lists(count, nb, expected, amb)
    assert count.mean() > 20  # ~ pi R^2 * 875 / m^2 = 46 away from the edges


def test_within_layer_3d(device):
    """(b) 3-D, src = dst."""
    rng = np.random.default_rng(2)
    lo, hi = [0.0, 0.0, 0.0], [0.6, 0.5, 0.4]
    model = make_model(3, device, lo, hi)
    x = random_points(rng, 1200, lo, hi, 3)
    count, nb = neighbor_lists(model, to_wp(x, device), to_wp(x, device), R)
    expected, amb = brute_force(x, x, R)
    check_lists(count, nb, expected, amb)
    assert count.mean() > 20


@pytest.mark.parametrize("dim", [2, 3])
def test_across_layers(device, dim):
    """(c) Destination points of one set (water) among source points of another (soil)."""
    rng = np.random.default_rng(3 + dim)
    lo, hi = [0.0] * dim, [0.6] * dim
    model = make_model(dim, device, lo, hi)
    dst = random_points(rng, 300, lo, hi, dim)
    src = random_points(rng, 450 if dim == 2 else 1500, lo, hi, dim)
    count, nb = neighbor_lists(model, to_wp(src, device), to_wp(dst, device), R)
    expected, amb = brute_force(src, dst, R)
    check_lists(count, nb, expected, amb)
    # a smaller radius than the grid's cell is also exact
    count, nb = neighbor_lists(model, to_wp(src, device), to_wp(dst, device), 0.6 * R)
    expected, amb = brute_force(src, dst, 0.6 * R)
    check_lists(count, nb, expected, amb)


@pytest.mark.parametrize("dim,periodic", [(2, [True, False]), (2, [True, True]), (3, [True, False, True])])
def test_periodic(device, dim, periodic):
    """(d) Periodic axes: the reference uses the minimum-image distance along them.

    Domain lengths (>= 0.4 m) exceed 2R = 0.26 m, so the minimum image is the
    only image within R and each neighbour appears once.
    """
    rng = np.random.default_rng(10 + dim + sum(periodic))
    lo = [0.1, -0.2, 0.0][:dim]
    hi = [0.9, 0.3, 0.4][:dim]
    model = make_model(dim, device, lo, hi, periodic=periodic)
    length = np.zeros(3)
    length[:dim] = np.subtract(hi, lo)
    per = tuple(periodic) + (False,) * (3 - dim)
    src = random_points(rng, 450 if dim == 2 else 900, lo, hi, dim)
    dst = np.concatenate([random_points(rng, 200, lo, hi, dim), src[:200]])
    count, nb = neighbor_lists(model, to_wp(src, device), to_wp(dst, device), R)
    expected, amb = brute_force(src, dst, R, length, per)
    check_lists(count, nb, expected, amb)
    # non-vacuous: many pairs exist only through a periodic image
    direct, _ = brute_force(src, dst, R)
    assert (expected & ~direct).sum() > 50


def test_plates_block_pairs(device):
    """(e) Pairs whose segment crosses a thin plate's mid-line are not neighbours (2-D).

    Two plates from ModelBuilder.add_wall_plate: a vertical one and a slanted
    one; the reference is a plain segment-segment intersection test.
    """
    rng = np.random.default_rng(5)
    lo, hi = [0.0, 0.0], [1.0, 1.0]
    plates = [((0.3, 0.1), (0.3, 0.6), 0.02), ((0.5, 0.4), (0.9, 0.8), 0.01)]
    model = make_model(2, device, lo, hi, plates=plates)
    assert model.plate_count == 2 and model.plates.count == 2
    src = random_points(rng, 800, lo, hi, 2)
    dst = random_points(rng, 400, lo, hi, 2)
    count, nb = neighbor_lists(model, to_wp(src, device), to_wp(dst, device), R)
    expected, amb = brute_force(src, dst, R, plates=plates)
    check_lists(count, nb, expected, amb)
    unblocked, _ = brute_force(src, dst, R)
    assert (unblocked & ~expected).sum() > 100  # the plates removed pairs: not vacuous


@pytest.mark.parametrize("dim,periodic", [(2, None), (2, [True, False]), (3, None)])
def test_interpolate_brute_force(device, dim, periodic):
    """(f) interpolate() equals the brute-force SPH sums with cubic_w_np.

    Random source points, volumes and values. Tolerance: float32 sums of ~30-60
    terms, each rounded to ~1e-7 relative: 1e-5 of sum_b |V_b f_b W_ab|.
    """
    rng = np.random.default_rng(20 + dim)
    lo, hi = [0.0] * dim, [0.6] * dim
    model = make_model(dim, device, lo, hi, periodic=periodic)
    n_src = 900 if dim == 2 else 1500
    src = random_points(rng, n_src, lo, hi, dim)
    vol = rng.uniform(0.5, 1.5, n_src) * DX**dim
    val = rng.normal(size=n_src)
    dst = random_points(rng, 250, lo, hi, dim)
    out, shep = interpolate(model, to_wp(src, device), vol.astype(np.float32), val.astype(np.float32), dst)
    d = dst[:, None, :] - src[None, :, :]
    per = tuple(periodic or ()) + (False,) * 3
    for k in range(dim):
        if per[k]:
            d[..., k] -= (hi[k] - lo[k]) * np.round(d[..., k] / (hi[k] - lo[k]))
    kw = vol * cubic_w_np(np.linalg.norm(d, axis=-1), H, dim)
    ref_shep = kw.sum(axis=1)
    ref_num = (kw * val).sum(axis=1)
    np.testing.assert_allclose(shep, ref_shep, rtol=0, atol=1e-5 * ref_shep.max())
    num = out * shep
    np.testing.assert_allclose(num, ref_num, rtol=0, atol=1e-5 * np.abs(kw * val).sum(axis=1).max() + 1e-12)


# Shepard-normalised interpolation of f = a + b.x from a full lattice (spacing dx,
# V = dx^d, h = 1.3 dx) has error b . m1 / m0 with m0 = sum_b V W_ab, m1 = sum_b V (x_b - x_a) W_ab
# (exact for constants). m1 vanishes at lattice nodes by symmetry; computed once over
# 41^2 (2-D) / 11^3 (3-D) offsets within a cell, max |m1_k|/m0 = 3.5e-3 dx (2-D) and
# 1.9e-3 dx (3-D). We allow 5e-3 dx * sum_k |b_k|, plus float32 rounding 1e-5 |f|max.
LINEAR_CONSISTENCY = 5e-3


@pytest.mark.parametrize("dim", [2, 3])
def test_interpolate_linear_field(device, dim):
    """A linear field on one layer's full lattice, read at interior points of another layer."""
    rng = np.random.default_rng(30 + dim)
    lo, hi = [0.0] * dim, [0.5] * dim
    model = make_model(dim, device, lo, hi)
    src = model.layers["water"].initial_position
    a = 2.0
    b = np.zeros(3)
    b[:dim] = [3.0, -1.5, 0.7][:dim]
    f_src = a + src @ b
    # interior: more than the support 2h from the block's faces
    dst = random_points(rng, 300, np.add(lo, R + 1e-3), np.subtract(hi, R + 1e-3), dim)
    out, shep = interpolate(model, to_wp(src, device), DX**dim, f_src, dst)
    err = np.abs(out - (a + dst @ b))
    tol = LINEAR_CONSISTENCY * DX * np.abs(b).sum() + 1e-5 * np.abs(f_src).max()
    assert err.max() < tol, (err.max(), tol)
    # the error is really the kernel's first-moment error, not zero by construction
    assert err.max() > 0.05 * LINEAR_CONSISTENCY * DX * np.abs(b).sum()
    # and the Shepard sum is the lattice sum: 1 +- 1.3e-3 (2-D) / 4.4e-3 (3-D) (cf. test_smoothing)
    assert np.abs(shep - 1.0).max() < (1.3e-3 if dim == 2 else 5e-3)


@wp.kernel
def far_candidates(grid: wp.uint64, x: wp.array(dtype=wp.vec3), r: float, out: wp.array(dtype=wp.int32)):
    """Per point: the query candidates farther than 2r along some axis (aliased cells)."""
    a = wp.tid()
    q = x[a]
    n = int(0)
    for b in wp.hash_grid_query(grid, q, r):
        d = x[b] - q
        if wp.max(wp.max(wp.abs(d[0]), wp.abs(d[1])), wp.abs(d[2])) > 2.0 * r:
            n += 1
    out[a] = n


@pytest.mark.parametrize("dim", [2, 3])
def test_grid_covers_domain(device, dim):
    """model.grid_dims x cell width covers the domain plus walls plus a query halo: no aliasing.

    Points span [lo - wall depth, hi + wall depth]; a query at p with radius
    r = cell width visits cells floor((p -+ r)/r), so distinct cells of the span
    plus one on each side must hash apart: dims_k >= span_k / r + 3. Checked
    directly too: no query candidate lies farther than 2r along an axis (a
    candidate from a cell next to the query's one is within 2r).
    """
    rng = np.random.default_rng(40 + dim)
    lo, hi = [-0.2, 0.0, 0.1][:dim], [0.5, 0.9, 0.6][:dim]
    b = ModelBuilder(dim, DX, lo, hi, h_factor=1.3, gravity=[0.0] * dim)
    b.add_water(MaterialWater(sound_speed=10.0))
    b.add_block("water", lo, hi, pressure="zero")
    b.add_wall_box(lo, hi)
    model = b.finalize(device)
    cell = model.space.radius
    walls = model.walls.position.numpy().astype(np.float64)
    span = walls.max(axis=0) - walls.min(axis=0)
    for k in range(dim):
        assert model.grid_dims[k] >= span[k] / cell + 3, (k, model.grid_dims, span)
    if dim == 2:
        assert model.grid_dims[2] == 1  # 2-D: 9 cells per query, not 27
    x = np.concatenate([random_points(rng, 1500, lo, hi, dim), walls])
    xw = to_wp(x, device)
    grid = build_grid(model, xw)
    out = wp.zeros(len(x), dtype=wp.int32, device=device)
    wp.launch(far_candidates, dim=len(x), inputs=[grid.id, xw, cell], outputs=[out], device=device)
    assert out.numpy().sum() == 0
    assert math.isclose(cell, 2.0 * 1.3 * DX, rel_tol=1e-12)
