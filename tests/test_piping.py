"""Sheet-pile piping tools (warpsph.piping) and the piping / critical-head commands."""

import numpy as np
import pytest

import warpsph
from warpsph import ConfigError, cli
from warpsph import seepage
from warpsph.piping import PileGeometry, prism_mask, ramp_scene, reference_critical_head


def test_geometry_and_reference_from_the_scene():
    """The built-in piping scenes' geometry, and Terzaghi's reference on the Laplace field of
    it (the pile with its 5 mm thickness, grid dx/4): the loose and dense critical heads,
    0.2016 and 0.2394 m (0.2013 / 0.2391 at dx/8), bracket the scenes' head difference
    (0.22 m), and their ratio is the ratio of buoyant unit weights, (1 + 0.9)/(1 + 0.6) = 1.1875."""
    loose, dense = warpsph.builtin_scene("sheet-pile-loose"), warpsph.builtin_scene("sheet-pile-dense")
    g = PileGeometry.from_scene(loose)
    assert (g.W, g.T, g.x_p, g.D) == pytest.approx((0.4, 0.15, 0.2025, 0.075))
    hl, hd = reference_critical_head(loose), reference_critical_head(dense)
    assert hl < 0.22 < hd and hl == pytest.approx(0.2016, abs=2e-4) and hd == pytest.approx(0.2394, abs=2e-4)
    assert hd / hl == pytest.approx(1.9 / 1.6, rel=1e-9)
    field = seepage.solve_sheet_pile(0.4, 0.15, 0.2025, 0.075, dx=0.00125, thickness=0.005)
    assert hl == pytest.approx(seepage.critical_head_for_void_ratio(field, 0.075, 0.9), rel=1e-12)


def test_prism_mask_selects_the_strip_next_to_the_downstream_face():
    g = PileGeometry(W=0.4, T=0.15, x_p=0.2, D=0.08, thickness=0.01)
    pts = np.array([[0.206, 0.148, 0], [0.244, 0.145, 0], [0.246, 0.145, 0], [0.194, 0.148, 0],
                    [0.22, 0.13, 0]])
    np.testing.assert_array_equal(prism_mask(pts, g, 0.005), [True, True, False, False, False])


def test_ramp_scene_sets_levels_and_checks_range():
    """Equal reservoir widths: the downstream level drops by half the head increase."""
    sc = warpsph.builtin_scene("sheet-pile-loose")
    r = ramp_scene(sc, 0.1, 0.2, 1.5)
    wu = 0.1975
    wd = 0.4 - 0.2075
    assert r.reservoir.level_end == pytest.approx(0.25 - 0.1 / (1 + wd / wu))
    assert r.block[0].hi[1] == pytest.approx(0.35) and r.solver.t_end == 1.5
    assert sc.block[0].hi[1] == pytest.approx(0.47)  # the original is untouched
    with pytest.raises(ConfigError, match="--h-end"):
        ramp_scene(sc, 0.1, 0.5, 1.0)  # the downstream level would fall into the soil
    with pytest.raises(ConfigError, match="h_start < h_end"):
        ramp_scene(sc, 0.2, 0.1, 1.0)
    with pytest.raises(ConfigError, match="piping needs"):
        PileGeometry.from_scene(warpsph.builtin_scene("submerged-soil"))


@pytest.mark.parametrize("scene", ["sheet-pile-loose", "sheet-pile-dense", "sheet-pile-air", "sheet-pile-3d"])
@pytest.mark.parametrize("dx", [0.005, 0.0025, 0.00125, 0.000625])
def test_ramp_scene_at_finer_dx(scene, dx):
    """At any --dx the upstream block (x-midpoint in reservoir.upstream) is the one raised: its top is
    level + h_start, the downstream block's is the level (at dx 1.25 mm the upstream block, which ends
    at the pile face 0.2 m, lay 1.25 mm past the range's end + dx and no block was found)."""
    sc = warpsph.builtin_scene(scene)
    sc.solver.dx = dx
    r = ramp_scene(sc, 0.19, 0.25, 3.0)
    water = [b for b in r.block if b.layer == "water"]
    up = [b for b in water if b.hi[0] <= 0.2 + 1e-12]
    down = [b for b in water if b.lo[0] >= 0.2 - 1e-12]
    assert len(up) == 1 and len(down) == 1
    assert up[0].hi[1] == pytest.approx(r.reservoir.level + 0.19)
    assert down[0].hi[1] == pytest.approx(sc.reservoir.level)


def test_with_head_refuses_a_block_across_the_pile():
    """A water block whose midpoint lies upstream but which reaches past the pile is not an upstream
    reservoir: raising it would flood the downstream side."""
    sc = warpsph.builtin_scene("sheet-pile-loose")
    up = next(b for b in sc.block if b.layer == "water" and b.hi[0] <= 0.2)
    up.hi[0] = 0.35  # midpoint 0.175 m, inside reservoir.upstream = [0, 0.1975]
    with pytest.raises(ConfigError, match="ends before reservoir.downstream"):
        ramp_scene(sc, 0.19, 0.25, 3.0)


def test_piping_command_writes_table_and_figures(tmp_path, capsys):
    """The main job end to end at a few steps (the physics runs are in benchmarks/)."""
    assert cli.main(["piping", "--out", str(tmp_path), "--t-end", "0.002", "--quiet"]) == 0
    for f in ("piping.md", "piping.png", "head_dense.png"):
        assert (tmp_path / f).stat().st_size > 1000 or f == "piping.md"
    table = (tmp_path / "piping.md").read_text()
    assert "sheet-pile-loose" in table and "sheet-pile-dense" in table
    assert list((tmp_path / "sheet-pile-loose").glob("*.h5"))


def test_critical_head_command_reports_no_onset_on_a_short_ramp(capsys):
    assert cli.main(["critical-head", "sheet-pile-loose", "--ramp-time", "0.002", "--frames", "2", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "no onset" in out and "Terzaghi" in out
    assert "below 0.5 mm" in out  # the default onset heave D/150 with D = 0.075 m
    assert cli.main(["critical-head", "submerged-soil", "--quiet"]) == 2  # not a sheet-pile scene


def test_default_ramp_fits_the_reservoir():
    """critical-head's default end head is capped so the downstream level stays above the soil."""
    from warpsph.piping import max_ramp_head

    sc = warpsph.builtin_scene("sheet-pile-dense")
    h0 = 0.6 * reference_critical_head(sc)
    hmax = max_ramp_head(sc, h0)
    assert hmax < 1.4 * reference_critical_head(sc)  # the cap applies to the dense scene
    r = ramp_scene(sc, h0, 0.999 * hmax, 1.0)
    assert r.reservoir.level_end >= 0.15 + 3 * sc.solver.dx
    with pytest.raises(ConfigError, match="--h-end"):
        ramp_scene(sc, h0, 1.001 * hmax, 1.0)


def test_default_ramp_runs_at_the_validated_rate():
    """critical-head's default ramp: from 0.9 H_ref at 0.020 m/s for every scene (the rate whose
    onsets benchmarks/RESULTS.md measured within 15 % of Terzaghi's for both sands; 0.04-0.048 m/s,
    the former 4 s default, put the dense onset at +16.5 %). The end head is 1.4 H_ref or the
    reservoir's cap; --ramp-time instead of --rate keeps the heads; both at once, or a rate <= 0,
    is an error naming the flag."""
    from warpsph.piping import max_ramp_head, ramp_plan

    for name in ("sheet-pile-loose", "sheet-pile-dense"):
        sc = warpsph.builtin_scene(name)
        ref = reference_critical_head(sc)
        h0, h1, t = ramp_plan(sc, reference=ref)
        assert h0 == pytest.approx(0.9 * ref)
        assert h1 == pytest.approx(min(1.4 * ref, 0.999 * max_ramp_head(sc, h0)))
        assert (h1 - h0) / t == pytest.approx(0.020)
        ramp_scene(sc, h0, h1, t)  # fits the tank
        assert ramp_plan(sc, ramp_time=3.0, reference=ref) == pytest.approx((h0, h1, 3.0))
        assert ramp_plan(sc, 0.19, 0.25, rate=0.01, reference=ref) == pytest.approx((0.19, 0.25, 6.0))
    for kw, flag in ((dict(rate=0.0), "--rate = 0.0"), (dict(rate=0.02, ramp_time=3.0), "not both"),
                     (dict(ramp_time=-1.0), "--ramp-time = -1.0"), (dict(h_start=0.3, h_end=0.2), "--h-start")):
        with pytest.raises(ConfigError, match=flag):
            ramp_plan(sc, reference=ref, **kw)
    assert cli.main(["critical-head", "sheet-pile-loose", "--rate", "-1", "--quiet"]) == 2


def test_pile_faces_must_lie_on_lattice_lines(capsys):
    """dx = 10 mm puts a particle column on the pile's downstream face (x = 0.205 m) in the
    built-in tanks: measured, that column is pushed off the face and reads as heave at any
    head. The tools refuse such a dx, naming the field; dx = 5/n mm passes."""
    from warpsph.piping import check_lattice

    sc = warpsph.builtin_scene("sheet-pile-loose")
    for dx in (0.005, 0.0025, 0.00125):
        sc.solver.dx = dx
        check_lattice(sc)
    sc.solver.dx = 0.01
    with pytest.raises(ConfigError, match=r"solver\.dx = 0\.01: the pile face x = 0\.205"):
        check_lattice(sc)
    assert cli.main(["critical-head", "sheet-pile-loose", "--dx", "0.01", "--quiet"]) == 2
    assert "solver.dx = 0.01" in capsys.readouterr().err
    assert cli.main(["piping", "--dx", "-1", "--quiet"]) == 2
    assert "--dx = -1" in capsys.readouterr().err


def test_prism_base_measures_at_rest():
    """The prism-base diagnostics on the built-in dense scene at t = 0, where both have closed
    forms: the soil starts from the buoyant geostatic stress, so the mean sigma'_v of the
    particle rows within dx of y = T - D (symmetric about it) is gamma' D = (G_s - 1)/(1 + e)
    gamma_w D = 758.7 Pa (to float32 round-off); the pore water starts hydrostatic below the
    downstream level, so its excess head there is 0 (bound 1 mm, 0.6 % of the 0.175 m of
    water above the base; measured 3e-6 m)."""
    from warpsph.piping import prism_base_head, prism_base_stress
    from warpsph.simulation import Simulation

    sc = warpsph.builtin_scene("sheet-pile-dense")
    g = PileGeometry.from_scene(sc)
    fr = Simulation(sc, "cpu").frame()
    gamma_d = (2.65 - 1.0) / (1.0 + 0.6) * 1000.0 * 9.81 * 0.075
    assert prism_base_stress(fr, g, sc.solver.dx) == pytest.approx(gamma_d, rel=1e-5)
    assert abs(prism_base_head(fr, g, sc.solver.dx, 1000.0, sc.reservoir.level)) < 1e-3


@pytest.mark.parametrize("offset", [0.0, 0.3, 0.5, 0.8])
def test_prism_base_head_interpolates_at_the_base_whatever_the_rows_offset(offset):
    """Pore water on rows dx apart, shifted by offset dx off the base (dx = 1 cm: the base
    y = 0.075 m lies on a row at offset 0), under a head linear in y (exit gradient 0.9) and
    in x: prism_base_head returns the head on the base line itself (to float32 round-off).
    A flat band |y - y_b| < dx read the mean of the rows inside it: 0 to 4.5 mm off (0.5 dx
    of 0.9) as the rows move, and at offset 0 the rows at +-dx fell in or out by rounding."""
    from warpsph.io.frame import Frame
    from warpsph.piping import prism_base_head

    dx, rho, g = 0.01, 1000.0, 9.81
    geom = PileGeometry(W=0.4, T=0.15, x_p=0.205, D=0.075, thickness=0.01)
    xs = np.arange(0.0, 0.4, dx) + 0.5 * dx
    ys = np.arange(-1, 16) * dx + 0.005 + offset * dx
    x, y = (a.ravel() for a in np.meshgrid(xs, ys))
    head = 0.30 - 0.9 * (y - 0.075) + 0.2 * (x - 0.23)  # [m]
    pos = np.stack([x, y, np.zeros_like(x)], axis=1).astype(np.float32)
    fr = Frame(step=0, time=0.0, layers={"water": {"position": pos,
                                                   "pressure": (rho * g * (head - y)).astype(np.float32)}})
    cols = xs[(xs >= 0.21) & (xs <= 0.2475)]
    want = 0.30 + 0.2 * (cols.mean() - 0.23)  # on y = 0.075, over the strip's columns
    assert prism_base_head(fr, geom, dx, rho, 0.0) == pytest.approx(want, abs=2e-6)


def test_critical_head_command_warns_that_an_air_scene_onset_is_no_failure_head(capsys, monkeypatch):
    """On a scene with air in the soil the ramp's onset counts the pocket's own lift (0.35 mm at
    0.02 m in sheet-pile-air, RESULTS session 21): critical-head prints the caveat there, and only
    there (the ramp itself replaced by a stand-in result; its physics is tested elsewhere)."""
    from warpsph import piping

    def fake(scene, **kwargs):
        return piping.CriticalHeadResult(times=[0.1], heads=[0.1], heaves=[0.0], threshold=5e-4,
                                         critical_head=float("nan"), onset_time=float("nan"), reference=0.2)

    monkeypatch.setattr(piping, "critical_head", fake)
    for scene, warned in (("sheet-pile-air", True), ("sheet-pile-loose", False)):
        assert cli.main(["critical-head", scene, "--quiet", "--h-start", "0.1", "--h-end", "0.12"]) == 0
        out = capsys.readouterr().out
        assert ("has air in the soil" in out) == warned, out
        assert "no onset" in out


def test_fitted_head_reads_the_ramp_through_the_scatter():
    """critical_head reads H off a least-squares line through the measured heads: on a ramp
    H = 0.14 + 0.04 t sampled at 40 frames with the reservoirs' measured scatter (s.d.
    0.0037 m, benchmarks/RESULTS.md), the fitted H at the last frame is within three standard
    errors of the line at its end point (one is sigma sqrt(1/n + 3(n-1)/(n(n+1))) ~ 2 sigma/sqrt(n)
    for n equally spaced frames: three are 3.5 mm), where a single frame's reading may be off by
    3 sigma = 11 mm."""
    from warpsph.piping import fitted_head

    rng = np.random.default_rng(7)
    t = np.linspace(0.1, 4.0, 40)
    h = 0.14 + 0.04 * t + rng.normal(0.0, 0.0037, t.size)
    assert abs(fitted_head(t, h, 4.0) - 0.30) < 3 * 2 * 0.0037 / np.sqrt(t.size)
    assert fitted_head([0.1, 0.2], [0.15, float("nan")], 0.2) == 0.15  # too few points: the last finite one


def test_fitted_line_error_is_the_scatter_of_the_reading():
    """fitted_line's standard error against the readings' own scatter: over 4,000 ramps of 8
    frames with independent noise (s.d. 2 mm, as the reservoirs' heads scatter), the s.d. of the
    reading at the crossing time equals sigma sqrt(1/n + (t - mean)^2/Sxx), and the mean of the
    squared errors equals its square; each within 5 % (the sampling error of 4,000 draws is
    ~1.1 % in the s.d. of the values; ~0.9 % in the mean of s^2, an average of 4,000 chi-square
    variables with 6 degrees of freedom). Without the lever arm of a crossing near the window's
    end the error would be 41 % short here (mean e^2 0.35 x), with n - 1 or n for n - 2 in s
    14 or 25 % short (in e^2). A non-finite value is left out of the line and the count."""
    from warpsph.piping import fitted_line

    rng = np.random.default_rng(11)
    t = 0.3 + 0.05 * np.arange(8)
    tc, sigma = 0.63, 0.002
    exact = sigma * np.sqrt(1 / t.size + (tc - t.mean()) ** 2 / np.sum((t - t.mean()) ** 2))
    reads = [fitted_line(t, 0.19 + 0.02 * t + rng.normal(0.0, sigma, t.size), tc) for _ in range(4000)]
    values, errors = np.array(reads).T
    assert np.std(values) == pytest.approx(exact, rel=0.05)
    assert np.mean(errors ** 2) == pytest.approx(exact ** 2, rel=0.05)
    v = 0.19 + 0.02 * t + rng.normal(0.0, sigma, t.size)
    with_nan = fitted_line(np.append(t, 0.7), np.append(v, np.nan), tc)
    assert with_nan == pytest.approx(fitted_line(t, v, tc), abs=1e-15)
    assert np.isnan(fitted_line(t[:3], [0.1, 0.2, 0.3], 0.5)[1])  # three points: no error


def test_crossing_time_interpolates_between_frames():
    """The onset time is where the heave line crosses the threshold between the two frames
    that bracket it (a frame-late reading costs up to one frame of ramp: 4 % of i_c at
    0.05 s frames of a 2 s upward-seepage ramp)."""
    from warpsph.piping import crossing_time

    t = [0.0, 0.1, 0.2, 0.3]
    assert crossing_time(t, [0.0, 1.0, 3.0, 5.0], 2.0) == (2, pytest.approx(0.15))
    assert crossing_time(t, [3.0, 4.0, 5.0, 6.0], 2.0) == (0, 0.0)
    k, tc = crossing_time(t, [0.0, 0.0, 0.0, 0.0], 2.0)
    assert k == -1 and tc != tc


def test_heave_onset_gradient_reads_the_line_at_the_crossing():
    """Upward seepage's onset: the heave passes the threshold between two frames; i is read
    off the line through the scattered gradients (s.d. 0.1, as measured at dx 5 mm) at the
    interpolated crossing time. On i = 0.375 t (a 4 s ramp to 1.5) with the heave crossing
    0.5 mm at t = 2.62 s, the reading is within three standard errors of the line's value
    there (~2 sigma/sqrt(n) for n frames from 0.3 s on), where one frame may be 0.3 off."""
    from warpsph.piping import heave_onset_gradient

    rng = np.random.default_rng(3)
    t = np.arange(1, 41) * 0.1
    i = 0.375 * t + rng.normal(0.0, 0.1, t.size)
    heave = np.where(t < 2.5, 0.0, 5e-4 * (t - 2.5) / 0.12)  # linear past 2.5 s: 0.5 mm at t = 2.62 s
    tc, ih = heave_onset_gradient(t, i, heave, 5e-4)
    assert tc == pytest.approx(2.62, abs=1e-9)  # exact: the heave is linear between the bracketing frames
    n = int(((t >= 0.3) & (t <= 2.7)).sum())
    assert abs(ih - 0.375 * 2.62) < 3 * 2 * 0.1 / np.sqrt(n)
    assert all(v != v for v in heave_onset_gradient(t, i, np.zeros_like(t), 5e-4))  # never crossed: nan


def test_local_onset_reading_follows_a_gradient_that_levels_off():
    """Upward seepage's gradient rises with the ramp and then levels off as the column loosens (0.01 s
    frames, session 26). On i = 0.34 t up to 2.5 s, flat at 0.85 after, with frame scatter s.d. 0.01 and
    the heave crossing at 2.6 s: the local reading (a line through the frames within 0.1 s of t_c) is
    the plateau within four of its standard errors (~sigma/sqrt(20)), while the line through the whole
    ramp from 0.3 s reads high by more than ten of its own. On a straight ramp both read the line's
    value at t_c. So the local reading does not widen anything: it reads the gradient at onset where
    the series bends, and the same value as the ramp line where it does not."""
    from warpsph.piping import heave_onset_reading, local_onset_reading

    rng = np.random.default_rng(7)
    t = np.round(np.arange(1, 301) * 0.01, 10)
    bent = np.minimum(0.34 * t, 0.85) + rng.normal(0.0, 0.01, t.size)
    heave = np.where(t < 2.5, 0.0, 5e-4 * (t - 2.5) / 0.1)  # 0.5 mm at t = 2.6 s
    tc, i_local, se_local = local_onset_reading(t, bent, heave, 5e-4)
    assert tc == pytest.approx(2.6, abs=1e-9)
    assert 0.0 < se_local < 0.01
    assert abs(i_local - 0.85) < 4 * se_local
    _, i_ramp, se_ramp = heave_onset_reading(t, bent, heave, 5e-4)
    assert i_ramp - 0.85 > 10 * se_ramp  # the ramp line extrapolates past the bend
    straight = 0.34 * t + rng.normal(0.0, 0.01, t.size)
    _, i1, se1 = local_onset_reading(t, straight, heave, 5e-4)
    _, i2, se2 = heave_onset_reading(t, straight, heave, 5e-4)
    assert abs(i1 - 0.34 * 2.6) < 4 * se1 and abs(i2 - 0.34 * 2.6) < 4 * se2
    assert np.isnan(local_onset_reading(t[:261], bent[:261], heave[:261], 5e-4, window=0.0)[1])  # < 4 frames
    assert all(v != v for v in local_onset_reading(t, bent, np.zeros_like(t), 5e-4))  # never crossed


def test_local_onset_reading_uses_the_frames_on_both_sides_within_the_window():
    """Noise-free and exact: a gradient that rises at 0.34 /s to the onset and falls at 0.5 /s after it, with
    frames just outside the window set to 100. The reading must be the least-squares line through exactly the
    frames within w of t_c on both sides (brute force with numpy), which neither side alone, a plain mean, nor
    a wider window gives; three frames in the window give nan."""
    from warpsph.piping import local_onset_reading

    t = np.round(np.arange(1, 301) * 0.01, 10)
    tc = 2.6035  # between frames, so the window is not symmetric about t_c (there a line's value is the mean)
    y = np.where(t <= tc, 0.34 * t, 0.34 * tc - 0.5 * (t - tc))
    w = 0.105  # no frame sits on the window's edge
    near = np.abs(t - tc) <= w
    y[(np.abs(t - tc) > w) & (np.abs(t - tc) <= w + 0.025)] = 100.0  # the next frames each side
    heave = np.where(t < 2.5, 0.0, 5e-4 * (t - 2.5) / (tc - 2.5))  # crosses 0.5 mm at t_c
    got = local_onset_reading(t, y, heave, 5e-4, window=w)
    expected = np.polyval(np.polyfit(t[near], y[near], 1), tc)
    assert got[0] == pytest.approx(tc, abs=1e-12)
    assert got[1] == pytest.approx(expected, abs=1e-12)
    for wrong in (np.mean(y[near]), np.polyval(np.polyfit(t[near & (t <= tc)], y[near & (t <= tc)], 1), tc),
                  np.polyval(np.polyfit(t[near & (t >= tc)], y[near & (t >= tc)], 1), tc)):
        assert abs(wrong - got[1]) > 1e-5
    assert np.isnan(local_onset_reading(t, y, heave, 5e-4, window=0.015)[1])  # 3 frames: 2.59, 2.60, 2.61


def test_heave_onset_gradient_uses_every_frame_when_the_onset_is_early():
    """An onset within 0.3 s of the ramp's start leaves fewer than four frames past t_min: the
    line then goes through every frame up to the crossing frame, and no later one. (Before, the
    frames past t_min alone: here the one at 0.3 s, read as its own value, 0.235.) Non-finite
    gradients don't count towards the four."""
    from warpsph.piping import heave_onset_gradient

    t = [0.1, 0.15, 0.2, 0.25, 0.3, 0.35]
    i = [0.20, 0.22, 0.21, 0.235, 0.235, 9.0]  # the frame past the crossing must not enter
    tc, h = heave_onset_gradient(t, i, [0.0, 0.0, 0.0, 0.0, 1e-3, 2e-3], 5e-4)
    assert tc == pytest.approx(0.275)
    assert h == pytest.approx(np.polyval(np.polyfit(t[:5], i[:5], 1), 0.275), abs=1e-12)
    # four frames from 0.3 s to the crossing frame (0.6 s), one of them nan: all frames again
    t2 = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    i2 = [0.20, 0.21, 0.22, float("nan"), 0.24, 0.26, 0.25]
    heave = [0.0] * 5 + [1e-3, 2e-3]
    ok = [k for k in range(6) if np.isfinite(i2[k])]
    expected = np.polyval(np.polyfit([t2[k] for k in ok], [i2[k] for k in ok], 1), 0.55)
    assert heave_onset_gradient(t2, i2, heave, 5e-4)[1] == pytest.approx(expected, abs=1e-12)


def test_critical_head_reads_the_head_at_the_interpolated_crossing(monkeypatch):
    """warpsph critical-head reads H by the rule of the benchmarks' ramp series
    (heave_onset_gradient): at the time the prism's heave crosses the threshold, interpolated
    between frames, on the line through the heads of the frames from 0.3 s. A scripted run
    (frames every 0.1 s; H = 0.19 + 0.02 t with a +-2 mm scatter alternating frame to frame, and
    5 mm low before 0.25 s, as the upstream head lags at a ramp's start; the heave 1 mm/s from
    0.15 s): 0.5 mm at t = 0.65 s, between the frames at 0.6 and 0.7 s. The former rule (the line
    through every frame, read at the first frame past onset, 0.7 s) and the line through every
    frame at 0.65 s read more than 0.5 mm away from it, so the exact comparison tells the rules
    apart."""
    from warpsph import piping, reservoir, simulation
    from warpsph.piping import fitted_line

    sc = ramp_scene(warpsph.builtin_scene("sheet-pile-loose"), 0.19, 0.25, 3.0)
    sc.output.frames = 30

    class Scripted:  # its frame is the time it was advanced to
        def __init__(self, scene, device=None, graph=None):
            self.t = 0.0

        def advance_to(self, t):
            self.t = t

        def frame(self):
            return self.t

    def head(t):
        return 0.19 + 0.02 * t + (0.002 if round(t / 0.1) % 2 else -0.002) - (0.005 if t < 0.25 else 0.0)

    monkeypatch.setattr(simulation, "Simulation", Scripted)
    monkeypatch.setattr(reservoir, "free_water_heads", lambda t, *a, **k: (head(t), 0.0))
    monkeypatch.setattr(piping, "prism_heave", lambda t, *a: max(0.0, t - 0.15) * 1e-3)
    r = piping.critical_head(sc, "cpu")
    assert r.onset_time == pytest.approx(0.65)
    assert r.times == pytest.approx([0.1 * k for k in range(1, 8)])  # it stops at the first frame past onset
    late = [0.3, 0.4, 0.5, 0.6, 0.7]
    assert r.critical_head == pytest.approx(np.polyval(np.polyfit(late, [head(t) for t in late], 1), 0.65),
                                            abs=1e-12)
    every = [0.1 * k for k in range(1, 8)]
    for t_read in (0.7, 0.65):  # the other rules differ from it by far more than round-off
        other = np.polyval(np.polyfit(every, [head(t) for t in every], 1), t_read)
        assert abs(other - r.critical_head) > 5e-4
    assert r.critical_head_error == pytest.approx(fitted_line(late, [head(t) for t in late], 0.65)[1])
    assert "+- " in r.text() and "standard error" in r.text()


@pytest.mark.parametrize("kw,match", [(dict(heave_threshold=0.0), "heave_threshold"),
                                      (dict(heave_threshold=-1e-3), "heave_threshold"),
                                      (dict(stop_factor=0.5), "stop_factor"),
                                      (dict(local_window=0.0), "local_window")])
def test_upward_seepage_onset_rejects_bad_criteria(kw, match):
    """A threshold that is not positive, a stop before the onset, or an empty window about it is an error
    before any run."""
    from warpsph.piping import upward_seepage_onset

    with pytest.raises(warpsph.params.ConfigError, match=match):
        upward_seepage_onset(warpsph.builtin_scene("upward-seepage"), "cpu", **kw)
