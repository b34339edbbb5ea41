"""Sheet-pile piping: the scene's geometry, Terzaghi's reference critical head, heave
measurement and the critical head by a slow ramp of the head difference.

Onset criterion (documented for ``warpsph critical-head``): the heave of Terzaghi's
prism — the mean upward displacement of the soil particles that start within 2 dx of
the ground surface over the strip x_p + t/2 <= x <= x_p + t/2 + D/2 next to the
downstream face of the pile (t the pile thickness) — exceeds ``threshold`` (default
D/150, 0.5 mm for D = 0.075 m: 25x the elastic heave of the dense scene at 0.9 H_c,
0.02 mm, and below the 1-3 mm the loose prism heaves at 1.1 H_c; measured in
benchmarks/RESULTS.md). The critical head is the head difference H = h_u - h_d
(free-water heads of the two reservoirs, warpsph.reservoir.free_water_heads) at the
time the heave crosses the threshold (interpolated between the two frames that bracket
it), read off a least-squares line through the heads measured at the frames from 0.3 s
into the ramp (its start transient: the upstream head settles) up to the first frame past
onset (the per-frame head scatters by a few mm with the reservoirs' sloshing; all frames
where fewer than four lie past 0.3 s): :func:`heave_onset_gradient`, the rule of
benchmarks/piping_sweep.py's series and of upward seepage; the reading's standard error
comes with it (:func:`heave_onset_reading`). The onset lags the head by the time the heave
takes to grow, so the ramp's rate matters: the default ramp (ramp_plan) runs from 0.9 H_ref
at 0.020 m/s. Measured at dx = 5 mm with the default forms (benchmarks/RESULTS.md session
24): 0.5 mm of heave at -1.3 +- 0.4 % (loose) and +13.8 +- 0.3 % (dense) of the reference;
0.040-0.048 m/s, the former 4 s default, put the dense onset at +16.5 % (session 7,
"difference" gradient).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dc_field

import numpy as np

from .params import ConfigError


@dataclass
class PileGeometry:
    """A sheet pile in a soil layer 0 <= x <= W, 0 <= y <= T (2-D; in 3-D the pile spans
    z_range, and the prism is the part of the strip next to it within that range)."""

    W: float  # soil width [m]
    T: float  # soil thickness (ground surface height) [m]
    x_p: float  # pile mid-line [m]
    D: float  # embedment depth [m]
    thickness: float  # pile thickness [m]
    z_range: tuple[float, float] | None = None  # 3-D: the pile's z-range [m]; None in 2-D
    depth: float | None = None  # 3-D: the soil's z-extent [m] (from z = 0); None in 2-D

    @classmethod
    def from_scene(cls, scene) -> "PileGeometry":
        soil = [b for b in scene.block if b.layer == "soil"]
        plates = [w for w in scene.wall if w.kind == "plate"]
        if not soil or not plates:
            raise ConfigError(f"scene {scene.scene.name!r}: piping needs a scene with a soil block and a "
                              "plate wall (the sheet pile)")
        T = max(b.hi[1] for b in soil)
        lo = min(b.lo[0] for b in soil)
        W = max(b.hi[0] for b in soil) - lo
        pl = plates[0]
        tip = min(pl.p0[1], pl.p1[1])
        if not (0.0 < tip < T):
            raise ConfigError(f"wall plate: its tip y = {tip} must lie inside the soil (0, {T}) [m]")
        z_range = depth = None
        if scene.dim == 3:
            if min(b.lo[2] for b in soil) != 0.0:
                raise ConfigError(f"scene {scene.scene.name!r}: in 3-D piping needs the soil to start at z = 0 (the "
                                  "pile's width and the reference are measured from there)")
            z_range = tuple(pl.width) if pl.width is not None else (scene.domain.lo[2], scene.domain.hi[2])
            depth = max(b.hi[2] for b in soil) - min(b.lo[2] for b in soil)
        return cls(W=W, T=T, x_p=pl.p0[0] - lo, D=T - tip, thickness=pl.thickness, z_range=z_range, depth=depth)


def slab_3d(dx: float = 0.005, depth: float | None = None, width=None, rigid: bool = False):
    """The built-in sheet-pile-3d, optionally cut to a slab ``depth`` deep [m] with the
    embedded pile over ``width`` = (z0, z1) [m] (CPU sizes). Where the scene's 5 mm pile has
    its faces off the dx lattice (e.g. dx = 1 cm), the pile is put on it (pile_on_lattice).
    ``rigid``: soil law "rigid" (the seepage field alone)."""
    from .config import rechecked  # noqa: PLC0415
    from .scenes import builtin_scene  # noqa: PLC0415

    sc = builtin_scene("sheet-pile-3d")
    sc.solver.dx = dx
    if depth is not None:
        sc.domain.hi[2] = depth
        for item in list(sc.block) + [w for w in sc.wall if w.kind == "box"]:
            item.hi[2] = depth
    if width is not None:
        [w for w in sc.wall if w.kind == "plate"][0].width = list(width)
    pile_on_lattice(sc)
    if rigid:
        sc.soil.law = "rigid"
    return rechecked(sc)


def section_2d(dx: float = 0.005, rigid: bool = False):
    """The 2-D section of sheet-pile-3d (the built-in sheet-pile-loose) at ``dx``, its pile put on the
    lattice as slab_3d's (pile_on_lattice): the 2-D counterpart of a full-width slab."""
    from .config import rechecked  # noqa: PLC0415
    from .scenes import builtin_scene  # noqa: PLC0415

    sc = builtin_scene("sheet-pile-loose")
    sc.solver.dx = dx
    pile_on_lattice(sc)
    if rigid:
        sc.soil.law = "rigid"
    return rechecked(sc)


def pile_on_lattice(sc) -> None:
    """Where the pile's faces are off the scene's dx lattice (whole dx from the soil's left edge), make
    the pile a whole number of dx thick (at least one) from its upstream face (0.2 m in the built-in
    tanks), so that check_lattice
    holds, every plate at the pile's x with it, and end the reservoirs' x-ranges dx/2 from its faces.
    In place; a scene whose pile is on the lattice is left as it is."""
    dx = sc.solver.dx
    plates = [w for w in sc.wall if w.kind == "plate"]
    x0 = min(b.lo[0] for b in sc.block if b.layer == "soil")  # the lattice's origin, as check_lattice's
    face = plates[0].p0[0] - 0.5 * plates[0].thickness - x0
    off = lambda v: abs(v / dx - round(v / dx)) > 1e-4  # noqa: E731
    if not (off(face) or off(face + plates[0].thickness)):
        return
    t = max(1, round(plates[0].thickness / dx)) * dx
    face = x0 + round(face / dx) * dx
    for w in plates:
        w.p0[0] = w.p1[0] = face + 0.5 * t
        w.thickness = t
    sc.reservoir.upstream = [sc.reservoir.upstream[0], face - 0.5 * dx]
    sc.reservoir.downstream = [face + t + 0.5 * dx, sc.reservoir.downstream[1]]


def check_lattice(scene) -> None:
    """The pile's two faces must lie on lattice lines (whole multiples of dx from the soil
    block's left edge), so that the particle columns next to the pile sit dx/2 from its
    faces as at every other wall. Otherwise a column can start on a face (dx = 10 mm in the
    built-in tanks: it is pushed off and reads as heave). Raises ConfigError naming solver.dx."""
    geom = PileGeometry.from_scene(scene)
    dx = scene.solver.dx
    for end in geom.z_range or ():  # 3-D: the pile's ends on lattice planes too (whole columns in the gaps)
        if abs(end / dx - round(end / dx)) > 1e-4:
            raise ConfigError(f"solver.dx = {dx:g}: the pile's end z = {end:g} m (wall width) is not a whole number "
                              "of dx; use a dx that divides the plate's width ends")
    for face in (geom.x_p - 0.5 * geom.thickness, geom.x_p + 0.5 * geom.thickness):
        k = face / dx
        if abs(k - round(k)) > 1e-4:
            raise ConfigError(f"solver.dx = {dx:g}: the pile face x = {face:g} m (from the soil's left edge) is "
                              f"not a whole number of dx; use a dx that divides {geom.thickness:g} m and "
                              f"{geom.x_p - 0.5 * geom.thickness:g} m (e.g. {geom.thickness:g}/n)")


def reference_field(geom: PileGeometry, dx: float):
    """The Laplace head field (per unit H) of the scene's geometry (the pile with its
    thickness), on a grid that fits it; in 3-D the pile's width (warpsph.seepage3d, whose
    pile spans the whole depth above the ground)."""
    from .seepage import solve_sheet_pile  # noqa: PLC0415

    step = dx
    sizes = (geom.W, geom.T, geom.D, geom.x_p - 0.5 * geom.thickness, geom.x_p + 0.5 * geom.thickness)
    if geom.z_range is not None:
        sizes += (geom.depth, *geom.z_range)
    for _ in range(8):  # a spacing that divides them all
        if all(abs(v / step - round(v / step)) < 1e-6 for v in sizes):
            break
        step /= 2.0
    if geom.z_range is not None:
        from .seepage3d import solve_sheet_pile_3d  # noqa: PLC0415

        return solve_sheet_pile_3d(geom.W, geom.T, geom.x_p, geom.D, geom.depth, geom.z_range, H=1.0, dx=step,
                                   thickness=geom.thickness)
    return solve_sheet_pile(geom.W, geom.T, geom.x_p, geom.D, H=1.0, dx=step, thickness=geom.thickness)


def reference_critical_head(scene, field=None) -> float:
    """Terzaghi's prism method on the independent head field: H_c = gamma' D/(gamma_w h_a/H),
    gamma'/gamma_w = (G_s - 1)/(1 + e) (VALIDATION.md case 11)."""
    from .seepage import critical_head_for_void_ratio  # noqa: PLC0415

    geom = PileGeometry.from_scene(scene)
    field = field or reference_field(geom, reference_step(scene))
    return critical_head_for_void_ratio(field, geom.D, scene.soil.void_ratio, scene.soil.specific_gravity)


def reference_step(scene) -> float:
    """Grid spacing of the Laplace reference: dx/4, but not below D/120 (converged there:
    the prism head changes by 0.12 % from D/60 to D/120). In 3-D dx/2, not below D/30 (the
    cost; the prism head there: benchmarks/RESULTS.md, session 19)."""
    D = PileGeometry.from_scene(scene).D
    if scene.dim == 3:
        return max(scene.solver.dx / 2.0, D / 30.0)
    return max(scene.solver.dx / 4.0, D / 120.0)


def reference_or_nan(scene, field=None) -> float:
    """reference_critical_head, or nan where scipy (the reference solver's) is missing."""
    try:
        return reference_critical_head(scene, field)
    except ImportError:
        return math.nan


AIR_CAVEAT = (
    "note: this scene has air in the soil. The reference is the saturated sand's (Terzaghi's prism), and the onset "
    "threshold counts the air's own lift of the prism as heave (sheet-pile-air: ~0.35 mm at any head, 0.02 m "
    "included), so the onset above is no failure head. Hold the head instead (benchmarks/piping_sweep.py hold) and "
    "read the heave rate: with air the sand creeps at a rate that grows with the head, with no sharp threshold "
    "(benchmarks/RESULTS.md, session 21).")


def air_caveat(scene) -> str | None:
    """AIR_CAVEAT where ``scene`` has an air layer (the ramp's onset is then not a failure head), else None."""
    return AIR_CAVEAT if getattr(scene, "air", None) is not None else None


def prism_mask(initial_position: np.ndarray, geom: PileGeometry, dx: float) -> np.ndarray:
    """Soil particles that start in the top 2 dx of Terzaghi's prism (see module doc)."""
    return _strip(initial_position, geom) & (initial_position[:, 1] > geom.T - 2.0 * dx)


def _strip(pos: np.ndarray, geom: PileGeometry) -> np.ndarray:
    """Points over the width D/2 of Terzaghi's prism next to the downstream pile face (in
    3-D, within the pile's z-range)."""
    x0 = geom.x_p + 0.5 * geom.thickness
    m = (pos[:, 0] >= x0) & (pos[:, 0] <= x0 + 0.5 * geom.D)
    if geom.z_range is not None:
        m &= (pos[:, 2] >= geom.z_range[0]) & (pos[:, 2] <= geom.z_range[1])
    return m


def prism_base_weights(pos: np.ndarray, geom: PileGeometry, dx: float) -> np.ndarray:
    """Weights of points ``pos`` (N, 3) on the prism's base: in the strip (_strip),
    max(0, 1 - |y - y_b|/dx) about y_b = T - D, else 0. On rows dx apart
    they interpolate linearly between the two rows about y_b, whatever the rows' offset, and
    a particle enters or leaves with weight 0. (A flat band |y - y_b| < dx held rows at
    exactly +-dx where the base lies on a row, e.g. dx = 1 cm, by rounding; and as the pore
    water seeps up by a fraction of dx, its mean height moved off y_b and rows jumped in and
    out: jumps of 5 % in the 2-D prism head, benchmarks/NOTES.md session 21.)"""
    return _strip(pos, geom) * np.clip(1.0 - np.abs(pos[:, 1] - (geom.T - geom.D)) / dx, 0.0, None)


def prism_base_stress(frame, geom: PileGeometry, dx: float) -> float:
    """Mean vertical effective stress (compression positive) [Pa] of the soil particles
    that start within dx of the prism's base (y = T - D; weighted by prism_base_weights): Terzaghi's
    prism fails when the uplift on its base equals its buoyant weight, i.e. when this falls to zero
    (gamma' D at rest, gamma' D (1 - H/H_c) by the prism method without side friction)."""
    s = frame.layers["soil"]
    x0 = s["position"] - s["displacement"]
    w = prism_base_weights(x0, geom, dx)
    return float(-np.sum(w * s["stress"].reshape(-1, 3, 3)[:, 1, 1]) / w.sum()) if w.any() else math.nan


def prism_base_head(frame, geom: PileGeometry, dx: float, rho_w: float, h_d: float, g: float = 9.81) -> float:
    """Mean excess head h_a = p/(rho_w g) + y - h_d [m] on the prism's base: the pore water
    within dx of it, weighted by prism_base_weights (the SPH counterpart of
    SeepageField.prism_excess_head times H)."""
    w = frame.layers["water"]
    y = w["position"][:, 1]
    wt = prism_base_weights(w["position"], geom, dx)
    return float(np.sum(wt * (w["pressure"] / (rho_w * g) + y)) / wt.sum() - h_d) if wt.any() else math.nan


def prism_heave(frame, geom: PileGeometry, dx: float) -> float:
    """Mean upward displacement of the prism's surface particles [m]."""
    s = frame.layers["soil"]
    init = s["position"] - s["displacement"]
    m = prism_mask(init, geom, dx)
    return float(np.mean(s["displacement"][m, 1])) if m.any() else math.nan


@dataclass
class CriticalHeadResult:
    """What ``critical_head`` found: series per frame and the onset."""

    times: list
    heads: list  # H = h_u - h_d [m]
    heaves: list  # prism heave [m]
    threshold: float  # onset heave [m]
    critical_head: float  # H at onset [m]; nan if no onset
    onset_time: float
    reference: float  # Terzaghi prism on the Laplace field of the same geometry [m]
    wall_time: float = 0.0
    critical_head_error: float = math.nan  # standard error of the H reading [m] (fitted_line); nan if unknown

    def text(self) -> str:
        if math.isnan(self.critical_head):
            found = (f"no onset: the prism heave stayed below {self.threshold * 1e3:.2g} mm up to "
                     f"H = {max(self.heads):.4g} m")
        else:
            err = (f" +- {self.critical_head_error * 1e3:.2g} mm (the head reading's standard error)"
                   if math.isfinite(self.critical_head_error) else "")
            found = (f"critical head H_c = {self.critical_head:.4g} m{err} (prism heave > "
                     f"{self.threshold * 1e3:.2g} mm at t = {self.onset_time:.3g} s)")
        ratio = self.critical_head / self.reference if self.reference else math.nan
        return (f"{found}\nreference (Terzaghi prism on the Laplace head field of this geometry): "
                f"H_c = {self.reference:.4g} m; ratio {ratio:.3f}\nwall time {self.wall_time:.1f} s")


ONSET_HEAVE_PER_D = 1.0 / 150.0  # default onset heave / embedment depth (module docstring)


def onset_heave(geom: PileGeometry) -> float:
    """Default onset heave of the prism [m]: D/150 (module docstring)."""
    return ONSET_HEAVE_PER_D * geom.D


def crossing_time(times, values, threshold: float) -> tuple[int, float]:
    """First frame k with values[k] > threshold and the time of the crossing, interpolated
    linearly between frames k-1 and k (times[0] if the first frame is already past it);
    (-1, nan) if it is never crossed."""
    for k, v in enumerate(values):
        if v > threshold:
            if k == 0:
                return 0, float(times[0])
            v0, t0, t1 = values[k - 1], times[k - 1], times[k]
            return k, float(t0 + (t1 - t0) * (threshold - v0) / (v - v0))
    return -1, math.nan


def heave_onset_gradient(times, gradients, heaves, threshold: float, t_min: float = 0.3
                         ) -> tuple[float, float]:
    """(t_c, i) of :func:`heave_onset_reading` (without its standard error)."""
    tc, value, _ = heave_onset_reading(times, gradients, heaves, threshold, t_min)
    return tc, value


def heave_onset_reading(times, gradients, heaves, threshold: float, t_min: float = 0.3
                        ) -> tuple[float, float, float]:
    """Onset of heave on a ramp of the gradient (or of the head difference): (t_c, i, se) with
    t_c the time the heave passes ``threshold`` (:func:`crossing_time`) and i the gradient there,
    read off a least-squares line (:func:`fitted_line`) through the measured gradients of the
    frames from ``t_min`` to the crossing frame (they scatter frame to frame; all frames up to
    it where fewer than four finite values lie past t_min); (nan, nan, nan) if never crossed. se
    is the standard error of the line at t_c."""
    k, tc = crossing_time(times, heaves, threshold)
    if k < 0:
        return math.nan, math.nan, math.nan
    late = [j for j in range(k + 1) if times[j] >= t_min and math.isfinite(gradients[j])]
    if len(late) < 4:  # a line with an error needs four finite values
        late = list(range(k + 1))
    return (tc, *fitted_line([times[j] for j in late], [gradients[j] for j in late], tc))


def default_local_window(t_end: float, frames: int) -> float:
    """local_onset_reading's window for a run of ``frames`` frames over ``t_end`` [s]: the larger of
    0.1 s and three frame intervals (so that at least six frames fall within it)."""
    return max(0.1, 3.0 * t_end / frames)


def local_onset_reading(times, values, heaves, threshold: float, window: float = 0.1
                        ) -> tuple[float, float, float]:
    """Onset of heave read locally: (t_c, value, se) with t_c as in :func:`heave_onset_reading` and the
    value at t_c of a least-squares line (:func:`fitted_line`) through the frames within ``window``
    seconds of t_c on either side. Use it where the measured quantity is a response, not the imposed
    ramp: in upward seepage the gradient across the column stops rising as the column loosens (0.01 s
    frames, benchmarks/RESULTS.md session 26: the slope of e = 0.9's gradient falls from 0.34/s over the
    ramp to 0.29/s after 2 s), so a line through the whole ramp extrapolates its early slope past the
    bend and reads high, where the gradient the soil carries at onset is the one near t_c. Needs frames
    after the crossing; (t_c, nan, nan) with fewer than four frames in the window, (nan, nan, nan) if the
    heave never crosses."""
    k, tc = crossing_time(times, heaves, threshold)
    if k < 0:
        return math.nan, math.nan, math.nan
    near = [j for j in range(len(times)) if abs(times[j] - tc) <= window and math.isfinite(values[j])]
    if len(near) < 4:
        return tc, math.nan, math.nan
    return (tc, *fitted_line([times[j] for j in near], [values[j] for j in near], tc))


def fitted_line(times, values, t: float) -> tuple[float, float]:
    """(value, standard error) at time t of the least-squares line through the finite (time,
    value) pairs (:func:`fitted_head`). The error is the residuals' s = sqrt(sum r^2/(n - 2))
    times sqrt(1/n + (t - mean t)^2 / sum (t_j - mean t)^2), the textbook standard error of a
    regression line's mean at t: it counts the frame-to-frame scatter as independent, so where
    the scatter is correlated over frames (the reservoirs' slow sloshing) it is a lower bound.
    nan with fewer than four pairs (two residual degrees of freedom); the value as fitted_head's."""
    tt, vv = np.asarray(times, float), np.asarray(values, float)
    ok = np.isfinite(vv)
    n = int(ok.sum())
    if n < 3:
        return (float(vv[ok][-1]) if n else math.nan), math.nan
    tt, vv = tt[ok], vv[ok]
    slope, icpt = np.polyfit(tt, vv, 1)
    value = float(slope * t + icpt)
    if n < 4:
        return value, math.nan
    s = math.sqrt(float(np.sum((vv - (slope * tt + icpt)) ** 2)) / (n - 2))
    sxx = float(np.sum((tt - tt.mean()) ** 2))
    return value, s * math.sqrt(1.0 / n + (t - tt.mean()) ** 2 / sxx)


def fitted_head(times, heads, t: float) -> float:
    """The value at time t of a least-squares line through the finite (time, value) pairs
    measured so far — here the head difference H [m] along a ramp (also used for the measured
    gradient of benchmarks/upward_seepage.py); the last finite value where fewer than three
    (:func:`fitted_line` without its error)."""
    return fitted_line(times, heads, t)[0]


def max_ramp_head(scene, h_start: float) -> float:
    """The largest head difference a ramp from h_start can reach before the downstream level
    falls to the soil surface + 3 dx (see ramp_scene)."""
    res = scene.reservoir
    geom = PileGeometry.from_scene(scene)
    wu = res.upstream[1] - res.upstream[0]
    wd = res.downstream[1] - res.downstream[0]
    return h_start + (res.level - (geom.T + 3.0 * scene.solver.dx)) * (1.0 + wd / wu)


RAMP_RATE = 0.020  # [m/s] critical-head's default rate of the head difference (module docstring)
RAMP_START = 0.9  # critical-head's default start head, x the reference
RAMP_END = 1.4  # critical-head's default end head, x the reference (capped by the downstream reservoir)


def ramp_plan(scene, h_start: float | None = None, h_end: float | None = None, ramp_time: float | None = None,
              rate: float | None = None, reference: float | None = None) -> tuple[float, float, float]:
    """(h_start, h_end, ramp_time) of critical-head's ramp, each from its argument when given.

    Defaults: h_start = RAMP_START x the reference, h_end = RAMP_END x it or, if lower, 0.999 x the
    largest head the downstream reservoir allows (max_ramp_head); ramp_time = (h_end - h_start)/rate
    with rate = RAMP_RATE, so the rate is the same for every scene (give ramp_time or rate, not both).
    ``reference``: the Terzaghi critical head [m] (default: reference_critical_head, needs scipy).
    """
    if ramp_time is not None and rate is not None:
        raise ConfigError(f"--ramp-time = {ramp_time} and --rate = {rate}: give one of them, not both")
    if rate is not None and not (math.isfinite(rate) and rate > 0.0):
        raise ConfigError(f"--rate = {rate}: must be > 0 [m/s]")
    if ramp_time is not None and not (math.isfinite(ramp_time) and ramp_time > 0.0):
        raise ConfigError(f"--ramp-time = {ramp_time}: must be > 0 [s]")
    if h_start is None or h_end is None:
        ref = reference_critical_head(scene) if reference is None else reference
        h_start = RAMP_START * ref if h_start is None else h_start
        if h_end is None:
            h_end = RAMP_END * ref
            if scene.reservoir is not None:
                h_end = min(h_end, 0.999 * max_ramp_head(scene, h_start))
    if not h_end > h_start > 0.0:
        raise ConfigError(f"--h-start = {h_start}, --h-end = {h_end}: need 0 < h_start < h_end [m]")
    if ramp_time is None:
        ramp_time = (h_end - h_start) / (RAMP_RATE if rate is None else rate)
    return float(h_start), float(h_end), float(ramp_time)


def with_head(scene, head: float):
    """A copy of a sheet-pile scene whose upstream water starts at head difference ``head``
    above the downstream level (the upstream reservoir's water blocks are raised or lowered)."""
    import copy  # noqa: PLC0415

    sc = copy.deepcopy(scene)
    res = sc.reservoir
    if res is None:
        raise ConfigError(f"scene {sc.scene.name!r}: a head difference needs a [reservoir] table")
    if not head > 0.0:
        raise ConfigError(f"head = {head}: must be > 0 [m]")
    # the upstream water: blocks whose x-midpoint lies in the range and that end before the downstream
    # range starts (a block may reach the pile face, past the range's end: the range ends dx/2 short of
    # the face at the scene's own dx, which --dx changes)
    ups = [b for b in sc.block if b.layer == "water"
           and res.upstream[0] <= 0.5 * (b.lo[0] + b.hi[0]) <= res.upstream[1]
           and b.lo[0] >= res.upstream[0] - 1e-9 and b.hi[0] <= res.downstream[0] + 1e-9]
    if not ups:
        raise ConfigError(f"reservoir.upstream = {list(res.upstream)}: no water block has its x-midpoint in "
                          f"this range and ends before reservoir.downstream starts ({res.downstream[0]} m)")
    if sc.domain.hi[1] < res.level + head + 2.0 * sc.solver.dx:
        raise ConfigError(f"head = {head}: the upstream level would be {res.level + head:.4g} m, above the "
                          f"domain top {sc.domain.hi[1]} m")
    for b in ups:
        b.hi[1] = res.level + head
    return sc


def ramp_scene(scene, h_start: float, h_end: float, ramp_time: float):
    """A copy of a sheet-pile scene that starts at head difference h_start and ramps the
    downstream level so that H reaches h_end at ramp_time (reservoirs of widths W_u,
    W_d: the level drops by (h_end - h_start)/(1 + W_d/W_u)); t_end = ramp_time."""
    if scene.reservoir is None:
        raise ConfigError(f"scene {scene.scene.name!r}: critical-head needs a [reservoir] table")
    if not h_end > h_start > 0.0:
        raise ConfigError(f"--h-start = {h_start}, --h-end = {h_end}: need 0 < h_start < h_end [m]")
    if not ramp_time > 0.0:
        raise ConfigError(f"--ramp-time = {ramp_time}: must be > 0 [s]")
    sc = with_head(scene, h_start)
    res = sc.reservoir
    geom = PileGeometry.from_scene(sc)
    wu = res.upstream[1] - res.upstream[0]
    wd = res.downstream[1] - res.downstream[0]
    res.level_end = res.level - (h_end - h_start) / (1.0 + wd / wu)
    lowest = geom.T + 3.0 * sc.solver.dx
    if res.level_end < lowest:
        raise ConfigError(f"--h-end = {h_end}: the downstream level would fall to {res.level_end:.4g} m, below the "
                          f"soil surface + 3 dx ({lowest:.4g} m); lower h_end or raise reservoir.level")
    res.ramp_time = ramp_time
    sc.solver.t_end = ramp_time
    if sc.domain.hi[1] < res.level_end + h_end + 2.0 * sc.solver.dx:  # the upstream level at the end
        raise ConfigError(f"--h-end = {h_end}: the upstream level would reach {res.level_end + h_end:.4g} m, above "
                          f"the domain top {sc.domain.hi[1]} m")
    return sc


def critical_head(scene, device=None, threshold: float | None = None, stop_at_onset: bool = True,
                  progress=None, graph: bool | None = None) -> CriticalHeadResult:
    """Ramp the head difference (the scene's reservoir ramp) and find the onset of heave.

    ``progress``: optional callable(t, H, heave) per frame; ``graph``: as for ``Simulation``.
    """
    import time as _time  # noqa: PLC0415

    from .reservoir import free_water_heads  # noqa: PLC0415
    from .simulation import Simulation  # noqa: PLC0415

    res = scene.reservoir
    if res is None or res.level_end is None or res.level_end >= res.level:  # (see ramp_scene)
        raise ConfigError(f"scene {scene.scene.name!r}: critical-head needs a [reservoir] with a ramp "
                          "(level_end < level, ramp_time > 0)")
    check_lattice(scene)
    geom = PileGeometry.from_scene(scene)
    dx = scene.solver.dx
    threshold = onset_heave(geom) if threshold is None else threshold
    t0 = _time.perf_counter()
    sim = Simulation(scene, device, graph=graph)
    times, heads, heaves = [], [], []
    onset_t, h_c, h_err = math.nan, math.nan, math.nan
    n = scene.output.frames
    for k in range(1, n + 1):
        t = scene.solver.t_end * k / n
        sim.advance_to(t)
        fr = sim.frame()
        hu, hd = free_water_heads(fr, res, dx, scene.water.density, y_min=geom.T)
        heave = prism_heave(fr, geom, dx)
        times.append(t)
        heads.append(hu - hd)
        heaves.append(heave)
        if progress is not None:
            progress(t, hu - hd, heave)
        if math.isnan(h_c) and heave > threshold:
            onset_t, h_c, h_err = heave_onset_reading(times, heads, heaves, threshold)
            if stop_at_onset:
                break
    return CriticalHeadResult(times=times, heads=heads, heaves=heaves, threshold=threshold, critical_head=h_c,
                              onset_time=onset_t, reference=reference_or_nan(scene),
                              wall_time=_time.perf_counter() - t0, critical_head_error=h_err)


def compare_piping(out_dir: str, device=None, t_end: float | None = None, progress: bool = True,
                   names=("sheet-pile-loose", "sheet-pile-dense"), dx: float | None = None,
                   graph: bool | None = None) -> str:
    """Run the loose and the dense scene at the same head, write HDF5 (out_dir/NAME/),
    figures and a markdown table (out_dir/piping.md); return the table. ``dx`` overrides
    the scenes' particle spacing [m]; ``graph``: as for ``Simulation``."""
    import os  # noqa: PLC0415

    from . import plots  # noqa: PLC0415
    from .reservoir import free_water_heads  # noqa: PLC0415
    from .scenes import builtin_scene  # noqa: PLC0415
    from .simulation import Simulation  # noqa: PLC0415

    frames, rows = {}, []
    geom = field = None
    for name in names:
        sc = builtin_scene(name)
        if t_end is not None:
            sc.solver.t_end = t_end
        if dx is not None:
            sc.solver.dx = dx
        check_lattice(sc)
        geom = PileGeometry.from_scene(sc)
        if field is None:
            try:
                field = reference_field(geom, reference_step(sc))
            except ImportError:  # scipy missing: no reference column, no head contours
                field = False
        sim = Simulation(sc, device, graph=graph)
        summary = sim.run(out_dir=os.path.join(out_dir, name), progress=progress)
        fr = sim.frame()
        hu, hd = free_water_heads(fr, sc.reservoir, sc.solver.dx, sc.water.density, y_min=geom.T)
        heave = prism_heave(fr, geom, sc.solver.dx)
        dmax = float(np.linalg.norm(fr.layers["soil"]["displacement"], axis=1).max())  # largest |u|
        ref = reference_critical_head(sc, field) if field else math.nan
        weight_head = (sc.soil.specific_gravity - 1.0) / (1.0 + sc.soil.void_ratio) * geom.D  # gamma' D/gamma_w [m]
        fs = weight_head / prism_base_head(fr, geom, sc.solver.dx, sc.water.density, hd)  # prism method, SPH heads
        base = prism_base_stress(fr, geom, sc.solver.dx) / (weight_head * sc.water.density * 9.81)
        frames[f"{name} (e = {sc.soil.void_ratio:g})"] = fr
        rows.append((name, sc.soil.void_ratio, hu - hd, ref, fs, base, heave, dmax, summary))
        if name.endswith("dense") and plots.available() and field:
            plots.head_contours(fr, geom, field, hu, hd, os.path.join(out_dir, "head_dense.png"))
    if plots.available():
        plots.piping_figure(frames, geom, os.path.join(out_dir, "piping.png"), sc.solver.dx)
    lines = ["| scene | e | H [m] | Terzaghi H_c [m] | H/H_c | FS on SPH heads | base σ'/γ'D | prism heave [mm] | "
             "max displacement [mm] | steps | wall [s] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, e, h, ref, fs, base, heave, dmax, summ in rows:
        lines.append(f"| {name} | {e:g} | {h:.4f} | {ref:.4f} | {h / ref:.2f} | {fs:.2f} | {base:.2f} | "
                     f"{heave * 1e3:.2f} | {dmax * 1e3:.2f} | {summ.steps} | {summ.wall_time:.0f} |")
    lines.append("\nFS on SPH heads: Terzaghi's factor of safety gamma' D/(gamma_w h_a) with h_a the SPH pore "
                 "water's mean excess head on the prism base (< 1: the seepage lifts the prism); base σ'/γ'D: "
                 "the soil's mean vertical effective stress on the prism base over its value at rest (0 at failure).")
    if not plots.available():
        lines.append("\n(figures skipped: matplotlib is not installed)")
    text = "\n".join(lines) + "\n"
    with open(os.path.join(out_dir, "piping.md"), "w") as fh:
        fh.write(text)
    return text


@dataclass
class UpwardSeepageResult:
    """Upward seepage through a column of height L: series per frame and the onset."""

    times: list
    gradients: list  # i = -dh/dy, fitted to the pore water's head inside the column
    mean_stress: list  # mean effective vertical stress of the column [Pa], tension-positive
    heaves: list  # mean upward displacement of the top row [m]
    onset_gradient: float  # i where the mean effective stress reaches 0 (interpolated); nan if not reached
    critical_gradient: float  # (G_s - 1)/(1 + e)
    onset_by_heave: float = math.nan  # i (line fit) when the top heaves past heave_threshold; nan if not
    heave_threshold: float = math.nan  # [m]
    # Delta h / L across the column: the head of the free water just below it minus that just above,
    # over its height at rest (Terzaghi's i_c is this force balance: gamma_w Delta h = gamma' L)
    overall_gradients: list = dc_field(default_factory=list)
    overall_by_heave: float = math.nan  # Delta h / L (line fit) when the top heaves past heave_threshold
    # the same two read near the onset (local_onset_reading: within local_window of it), the gradient the
    # column carries when it heaves; the line through the ramp reads high where the gradient levels off
    local_by_heave: float = math.nan
    overall_local_by_heave: float = math.nan
    local_window: float = math.nan  # [s]

    def text(self) -> str:
        ic = self.critical_gradient
        return (f"onset of heave (top > {self.heave_threshold * 1e3:.3g} mm), read within {self.local_window:.3g} s "
                f"of it: across the column Delta h / L = {self.overall_local_by_heave:.4g}, error "
                f"{self.overall_local_by_heave / ic - 1.0:+.2%} (in the pore water i = {self.local_by_heave:.4g}, "
                f"{self.local_by_heave / ic - 1.0:+.2%}); off the line through the ramp: i = "
                f"{self.onset_by_heave:.4g} ({self.onset_by_heave / ic - 1.0:+.2%}), Delta h / L = "
                f"{self.overall_by_heave:.4g} ({self.overall_by_heave / ic - 1.0:+.2%}); mean effective stress 0 "
                f"at i = {self.onset_gradient:.4g}; i_c = (G_s - 1)/(1 + e) = {ic:.4g}")


def upward_seepage_onset(scene, device=None, progress=None, heave_threshold=None, stop_factor=4.0,
                         local_window=None) -> UpwardSeepageResult:
    """Run an upward-seepage scene (a soil column over a screen, reservoirs ramping H) and find the
    gradient at the onset of heave, by two criteria: the column's top heaves past
    ``heave_threshold`` (default L/200), and the column's mean effective vertical stress vanishes.

    The gradient is measured in the pore water itself: i = -dh/dy from a least-squares line
    through h = p/(rho_w g) + y of the water particles in the column, more than 2 dx from its
    bottom and top (so the lag of the pore pressure behind the reservoirs does not enter). Beside
    it the gradient across the column, Delta h / L, from the mean head of the water in bands
    1-4 dx below the screen under the column and above the column's top (the quantity of the force balance
    gamma_w Delta h = gamma' L that defines i_c, and what a laboratory's manometers read). It
    scatters frame to frame (~0.1 at dx 5 mm), so the heave onset reads i off a line through
    the gradients of the frames from 0.3 s (all frames where fewer than four lie past it) to the
    crossing, at the crossing time interpolated
    between frames (:func:`heave_onset_gradient`), and off a line through the frames within
    ``local_window`` of the crossing (:func:`local_onset_reading`; default the larger of 0.1 s and
    three frame intervals): the gradient levels off as the column loosens, so the ramp line reads
    high there (benchmarks/RESULTS.md, session 26) and the local reading is the onset's. The
    run stops once the heave passes ``stop_factor`` x the threshold (or at the scene's end);
    the stress criterion is reported if it was met by then (nan otherwise)."""
    from .simulation import Simulation  # noqa: PLC0415

    soil = [b for b in scene.block if b.layer == "soil"][0]
    dx = scene.solver.dx
    thr = 0.005 * (soil.hi[1] - soil.lo[1]) if heave_threshold is None else float(heave_threshold)
    if not thr > 0.0:
        raise ConfigError(f"heave_threshold = {heave_threshold!r} [m]: must be > 0")
    if local_window is not None and not local_window > 0.0:
        raise ConfigError(f"local_window = {local_window!r} [s]: must be > 0 (half-width of the window about the "
                          "onset)")
    if not stop_factor >= 1.0:
        raise ConfigError(f"stop_factor = {stop_factor!r}: must be >= 1 (the run stops past stop_factor x "
                          "the threshold)")
    # the free water below the column is under the screen (a plate only the soil sees), whose
    # underside is on the 5 mm geometry: bands whole dx from it and from the soil top fall between
    # lattice rows
    screens = [w for w in scene.wall if w.kind == "plate" and w.seen_by == ["soil"]
               and abs(w.p0[1] - w.p1[1]) < 1e-12 and w.p0[1] <= soil.lo[1] + 1e-9]
    foot = (max(w.p0[1] - 0.5 * w.thickness for w in screens) if screens else soil.lo[1])
    sim = Simulation(scene, device)
    out = UpwardSeepageResult([], [], [], [], math.nan,
                              (scene.soil.specific_gravity - 1.0) / (1.0 + scene.soil.void_ratio),
                              heave_threshold=thr)
    n = scene.output.frames
    for k in range(1, n + 1):
        t = scene.solver.t_end * k / n
        sim.advance_to(t)
        fr = sim.frame()
        w = fr.layers["water"]
        xw, yw = w["position"][:, 0], w["position"][:, 1]
        inside = ((xw > soil.lo[0]) & (xw < soil.hi[0]) & (yw > soil.lo[1] + 2 * dx) & (yw < soil.hi[1] - 2 * dx))
        head = w["pressure"][inside] / (scene.water.density * 9.81) + yw[inside]
        slope = float(np.polyfit(yw[inside], head, 1)[0]) if inside.sum() > 2 else math.nan
        h_all = w["pressure"] / (scene.water.density * 9.81) + yw
        across = (xw > soil.lo[0]) & (xw < soil.hi[0])
        below = across & (yw > foot - 4 * dx) & (yw < foot - dx)
        above = across & (yw > soil.hi[1] + dx) & (yw < soil.hi[1] + 4 * dx)
        overall = (float((np.mean(h_all[below]) - np.mean(h_all[above])) / (soil.hi[1] - soil.lo[1]))
                   if below.any() and above.any() else math.nan)
        s = fr.layers["soil"]
        top = (s["position"][:, 1] - s["displacement"][:, 1]) > soil.hi[1] - dx
        out.times.append(t)
        out.gradients.append(-slope)
        out.overall_gradients.append(overall)
        out.mean_stress.append(float(np.mean(s["stress"][:, 4])))
        out.heaves.append(float(np.mean(s["displacement"][top, 1])))
        if progress is not None:
            progress(t, out.gradients[-1], out.mean_stress[-1], out.heaves[-1], overall)
        if math.isnan(out.onset_gradient) and len(out.times) >= 2 and out.mean_stress[-1] >= 0.0 > out.mean_stress[-2]:
            i0, i1 = out.gradients[-2], out.gradients[-1]
            s0, s1 = out.mean_stress[-2], out.mean_stress[-1]
            out.onset_gradient = i0 + (i1 - i0) * (0.0 - s0) / (s1 - s0)
        if math.isnan(out.onset_by_heave) and out.heaves[-1] > thr:
            out.onset_by_heave = heave_onset_gradient(out.times, out.gradients, out.heaves, thr)[1]
            out.overall_by_heave = heave_onset_gradient(out.times, out.overall_gradients, out.heaves, thr)[1]
        if out.heaves[-1] > stop_factor * thr and not math.isnan(out.onset_by_heave):
            break
    out.local_window = (default_local_window(scene.solver.t_end, n) if local_window is None else float(local_window))
    out.local_by_heave = local_onset_reading(out.times, out.gradients, out.heaves, thr, out.local_window)[1]
    out.overall_local_by_heave = local_onset_reading(out.times, out.overall_gradients, out.heaves, thr,
                                                     out.local_window)[1]
    return out
