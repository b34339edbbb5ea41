"""Scene configuration: typed dataclasses that a TOML scene file maps onto one to one.

A scene file has the tables ``[scene]``, ``[domain]``, ``[solver]``,
``[water]``, ``[output]`` and arrays of tables ``[[block]]`` (particle blocks) and
``[[wall]]`` (ghost-particle walls). Units are SI throughout; lengths in metres,
times in seconds. Vectors have ``dim`` entries (2 or 3). :func:`load_scene`
validates everything before any kernel runs and raises
:class:`~warpsph.params.ConfigError` naming the field, the value and the allowed
range.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .params import ConfigError, check_number, from_dict, param, to_toml

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

AXES = "xyz"
SIDES = ("x-", "x+", "y-", "y+", "z-", "z+")


@dataclass(kw_only=True)
class SceneInfo:
    """What the scene is."""

    name: str = param("scene", doc="short name")
    description: str = param("", doc="one line on what the scene shows")
    dim: int = param(2, doc="spatial dimension", ge=2, le=3)


@dataclass(kw_only=True)
class DomainConfig:
    """The region particles may occupy; it sizes the neighbour grid."""

    lo: list[float] = param(doc="lower corner", unit="m", length=(2, 3))
    hi: list[float] = param(doc="upper corner", unit="m", length=(2, 3))
    periodic: list[bool] = param(default_factory=lambda: [False, False], doc="periodic along each axis",
                                 length=(2, 3))

    def validate(self, path):
        for k, (a, b) in enumerate(zip(self.lo, self.hi)):
            if not b > a:
                raise ConfigError(f"{path}.hi[{k}] = {b}: must be > {path}.lo[{k}] = {a}")


KERNELS = ("cubic", "wendland-c2")
"""The smoothing functions by name (warpsph/smoothing.py); Space.kind is the index into this tuple."""

KERNEL_MIN_H = {"wendland-c2": 1.5}
"""Smallest h/dx per kernel: Wendland C2's lattice sum of W is 1.0105 at 1.3 dx, 1.005 at 1.5 dx."""


def check_kernel(kernel: str, h_factor: float, path: str = "") -> None:
    """ConfigError unless ``kernel`` is one of KERNELS and h_factor is at least its KERNEL_MIN_H;
    ``path`` prefixes the field names (e.g. "solver")."""
    pre = f"{path}." if path else ""
    if kernel not in KERNELS:
        raise ConfigError(f"{pre}kernel = {kernel!r}: must be one of {', '.join(KERNELS)}")
    lo = KERNEL_MIN_H.get(kernel, 0.0)
    if h_factor < lo:
        raise ConfigError(f"{pre}h_factor = {h_factor}: must be >= {lo} with {pre}kernel = {kernel!r} (below it "
                          f"the kernel's lattice sums are off by 0.5-1 %: porosity, summed density and the viscous "
                          f"term; docs/THEORY.md section 1)")


BLOCK_DIM_DEFAULT = 128
"""solver.block_dim's default: GPU threads per block (warp's own default is 256)."""


@dataclass(kw_only=True)
class SolverConfig:
    """Discretisation and time stepping."""

    dx: float = param(doc="initial particle spacing", unit="m", gt=0.0)
    h_factor: float = param(1.3, doc="smoothing length h = h_factor * dx (support 2h)", gt=0.5, le=3.0)
    kernel: str = param("cubic", doc="smoothing function: the paper's cubic B-spline, or Wendland C2 (no pairing "
                        "under pressure; h_factor >= 1.5; THEORY.md section 1)", choices=KERNELS)
    t_end: float = param(1.0, doc="end time", unit="s", gt=0.0)
    gravity: list[float] = param(default_factory=lambda: [0.0, -9.81], doc="body force per unit mass",
                                 unit="m/s^2", length=(2, 3))
    dt: float = param(0.0, doc="fixed time step, 0 = adaptive", unit="s", ge=0.0)
    cfl: float = param(0.25, doc="acoustic Courant number: dt <= cfl h/(c0 + |v|max)", gt=0.0, le=1.0)
    viscous_number: float = param(0.125, doc="dt <= viscous_number h^2/nu", gt=0.0, le=0.5)
    force_number: float = param(0.25, doc="dt <= force_number sqrt(h/|a|max)", gt=0.0, le=1.0)
    density: str = param("continuity", doc="density from", choices=("continuity", "summation"))
    variable_h: bool = param(False, doc="update h = h_factor (m/rho)^(1/d) every step")
    reorder_every: int = param(25, doc="sort particles by grid cell every N steps (0 = never)", ge=0)
    max_steps: int = param(0, doc="stop after this many steps (0 = no limit)", ge=0)
    speed_limit: float = param(0.0, doc="instability guard: the run stops when a particle's speed exceeds this "
                               "(0 = each layer's wave speed: water c0, soil P-wave speed, i.e. Mach 1 where the "
                               "model assumes Mach <= 0.1)", unit="m/s", ge=0.0)
    block_dim: int = param(BLOCK_DIM_DEFAULT, doc="GPU threads per block of every particle pass (a multiple of "
                           "32; the CPU ignores it). 128 keeps more warps resident than warp's 256 where a pass "
                           "needs up to 168 registers a thread (129-168: 12 warps per SM against 8; 94: 20 against "
                           "16): the sheet-pile step 12 % faster on an H100 (benchmarks/RESULTS.md, session 26)",
                           ge=32, le=1024)

    def validate(self, path):
        check_kernel(self.kernel, self.h_factor, path)
        if self.block_dim % 32:
            raise ConfigError(f"{path}.block_dim = {self.block_dim}: must be a multiple of 32 (a warp) from 32 to "
                              f"1024")


PORE_PRESSURE_GRADIENTS = ("symmetric", "difference", "consistent")
"""water.pore_pressure_gradient's forms (docs/THEORY.md section 10), in the order of
WaterParams.difference_form (0, 1, 2)."""
PORE_WATER_ONLY = PORE_PRESSURE_GRADIENTS[1:]  # they act on pore water: a ConfigError without soil
PORE_SHIFTING_DEFAULT = 2.0
"""water.pore_shifting's A where a scene with soil leaves it unset (Lind et al. 2012 use A = 2;
measured with it: benchmarks/RESULTS.md, session 16)."""


@dataclass(kw_only=True)
class MaterialWater:
    """Weakly compressible water: Tait equation of state and Newtonian viscosity."""

    density: float = param(1000.0, doc="reference density rho0", unit="kg/m^3", gt=0.0)
    sound_speed: float = param(doc="numerical sound speed c0 (>= 10 x the largest flow speed)",
                               unit="m/s", gt=0.0)
    gamma: float = param(7.0, doc="Tait exponent", ge=1.0, le=10.0)
    viscosity: float = param(1.0e-6, doc="kinematic viscosity nu", unit="m^2/s", ge=0.0)
    artificial_viscosity: float = param(0.0, doc="Monaghan alpha", ge=0.0, le=1.0)
    density_diffusion: float = param(0.0, doc="delta-SPH coefficient delta (0.1 typical)", ge=0.0, le=1.0)
    density_floor: float = param(0.9, doc="floor on a particle's intrinsic density rho/n as a fraction of rho0 "
                                 "(0 = none): weakly compressible water holds |rho/rho0 - 1| ~ 1 %, so only spray "
                                 "that has lost its neighbours falls below 0.9, where its Tait tension p/rho^2 "
                                 "would grow without bound (docs/THEORY.md section 2)", ge=0.0, lt=1.0)
    diffusion_correction: str = param("auto", doc="linear part of the density the diffusion leaves "
                                      "alone: hydrostatic (rho0 g/c0^2, Fourtakas et al. 2019) or renormalized "
                                      "(the local gradient, Antuono et al. 2010; one more pass; for seepage, "
                                      "whose pore pressure is not hydrostatic); auto: renormalized in a scene "
                                      "with soil, else hydrostatic",
                                      choices=("auto", "hydrostatic", "renormalized"))
    pore_pressure_gradient: str = param("auto", doc="pressure gradient of pore water in soil: symmetric "
                                        "(the SPH pair sum), difference (renormalised difference form on the "
                                        "water, exact for a linear pressure on any particle arrangement; the soil "
                                        "takes its reaction, so momentum is conserved to round-off), or consistent "
                                        "(the same form on the water, and the soil's buoyancy from the same "
                                        "gradient: the pair sum's 2 p sum V grad W, a particle-disorder force "
                                        "proportional to the absolute pressure, acts on neither layer; momentum "
                                        "is conserved to the gradient's truncation error; docs/THEORY.md section "
                                        "10); auto: consistent in a scene with soil, else symmetric",
                                        choices=("auto",) + PORE_PRESSURE_GRADIENTS)
    pore_shifting: float | None = param(None, doc="particle shifting of pore water, coefficient A of dr = -A h |v| "
                                        "dt grad C (0 = off; 2 is Lind et al.'s): keeps the arrangement of water "
                                        "that flows through soil regular (docs/THEORY.md section 10, 'Pore-water "
                                        "shifting'); leave it unset for the default: 2 in a scene with soil and no "
                                        "air layer, else 0",
                                        ge=0.0, le=10.0)

    def resolved(self, with_soil: bool, with_air: bool = False) -> "MaterialWater":
        """A copy with the 'auto' choices made: the seepage forms (renormalized diffusion
        correction, consistent pore-pressure gradient) where the water shares the domain with
        soil (the Darcy column's flux within 5 % at k = 1e-3, 1e-4 and 1e-5 m/s, and at 1e-2 with the
        pore-water shifting; upward seepage within 5 % of i_c across the column for e = 0.6 and, on an
        8 s ramp, 0.9: benchmarks/RESULTS.md), the plain WCSPH forms in free water (dam break, Poiseuille).
        Pore-water shifting, unset, is A = 2 with soil and no air (Darcy column at k = 1e-2 within 5 %),
        else 0: grad C counts water only, so where air shares the pores the water's support is cut at
        the air and the shift would push water into it (an air pocket in sand rose 12 % slower).
        'difference' or 'consistent', or pore_shifting > 0, without soil is a ConfigError (they
        act on pore water only; the scene check says the same for scene files)."""
        if not with_soil and self.pore_pressure_gradient in PORE_WATER_ONLY:
            raise ConfigError(f"water.pore_pressure_gradient = {self.pore_pressure_gradient!r}: acts on pore water "
                              "only, and the model has no soil layer; use 'symmetric' or 'auto' (the default)")
        if not with_soil and (self.pore_shifting or 0.0) > 0.0:
            raise ConfigError(f"water.pore_shifting = {self.pore_shifting}: shifts pore water only, and the model "
                              "has no soil layer; use 0 or leave it unset (the default)")
        return dataclasses.replace(
            self,
            diffusion_correction=(("renormalized" if with_soil else "hydrostatic")
                                  if self.diffusion_correction == "auto" else self.diffusion_correction),
            pore_pressure_gradient=(("consistent" if with_soil else "symmetric")
                                    if self.pore_pressure_gradient == "auto" else self.pore_pressure_gradient),
            pore_shifting=((PORE_SHIFTING_DEFAULT if with_soil and not with_air else 0.0)
                           if self.pore_shifting is None else self.pore_shifting))


@dataclass(kw_only=True)
class MaterialAir:
    """Air, a compressible gas: p = B ((rho/rho0)^gamma - 1) (gauge) with gamma = 1.4 and
    B = rho0 c^2/gamma (with the physical sound speed, B = 1.0e5 Pa: the ideal-gas adiabat
    about the atmosphere), and Newtonian viscosity (docs/THEORY.md section 11)."""

    density: float = param(1.2, doc="reference density rho0 (at the gauge pressure 0)", unit="kg/m^3", gt=0.0)
    sound_speed: float = param(340.0, doc="sound speed c (physical: 340; it sets the time step of a scene with air)",
                               unit="m/s", gt=0.0)
    gamma: float = param(1.4, doc="adiabatic exponent", ge=1.0, le=10.0)
    viscosity: float = param(1.5e-5, doc="kinematic viscosity nu", unit="m^2/s", ge=0.0)
    artificial_viscosity: float = param(0.0, doc="Monaghan alpha", ge=0.0, le=1.0)
    density_diffusion: float = param(0.1, doc="delta-SPH coefficient delta", ge=0.0, le=1.0)
    surface_tension: float = param(0.0, doc="water-air surface tension sigma (continuum surface force; 0 = off; "
                                   "clean water 0.0728)", unit="N/m", ge=0.0, le=1.0e3)


@dataclass(kw_only=True)
class MaterialSoil:
    """Elastic-perfectly plastic soil (Drucker-Prager matched to Mohr-Coulomb in plane strain).

    The ground's density enters through the void ratio e: porosity n = e/(1+e),
    dry density rho_d = G_s rho_w/(1+e) (used for the particles unless
    ``density`` overrides it). Stiffness and strength are the scene's values for
    that density; see warpsph.materials for documented presets.
    """

    specific_gravity: float = param(2.65, doc="G_s, grain density / water density", gt=1.0, le=10.0)
    void_ratio: float = param(0.7, doc="e = void volume / solid volume", gt=0.0, le=5.0)
    density: float = param(0.0, doc="particle density; 0 = dry density G_s rho_w/(1+e)", unit="kg/m^3", ge=0.0)
    youngs_modulus: float = param(doc="E", unit="Pa", gt=0.0)
    poisson_ratio: float = param(0.3, doc="nu", gt=0.0, lt=0.5)
    cohesion: float = param(0.0, doc="c", unit="Pa", ge=0.0)
    friction_angle: float = param(30.0, doc="phi", unit="deg", gt=0.0, lt=90.0)
    dilatancy_angle: float = param(0.0, doc="psi (<= phi)", unit="deg", ge=0.0, lt=90.0)
    permeability: float = param(1.0e-4, doc="hydraulic conductivity k (for coupling)", unit="m/s", gt=0.0)
    law: str = param("drucker-prager", doc="constitutive law; rigid: the soil does not move (a fixed porous "
                     "skeleton for seepage)", choices=("drucker-prager", "elastic", "rigid"))
    tension_cutoff: bool = param(True, doc="Drucker-Prager tension cut-off (Bui et al. 2008)")
    artificial_viscosity: float = param(0.1, doc="Monaghan alpha; its stress alpha c h mu scales with h, so a flow "
                                        "that it stops changes with dx (the column collapse's run-out is a "
                                        "function of alpha*dx: keep alpha*dx fixed to compare resolutions; "
                                        "benchmarks/RESULTS.md, session 16)", ge=0.0, le=1.0)
    artificial_stress: float = param(0.0, doc="Monaghan (2000) epsilon against tensile instability (0.3 typical)",
                                     ge=0.0, le=1.0)
    stress_diffusion: float = param(0.1, doc="delta-SPH-type stress diffusion zeta against the odd-even stress "
                                    "mode (0 = off; without it an elastic column drifts unstable)", ge=0.0, le=1.0)
    damping: float = param(0.0, doc="local damping xi: a = -xi sqrt(E/(rho h^2)) v (0.02 typical)", ge=0.0, le=1.0)
    damping_time: float = param(0.0, doc="damping acts for t < damping_time (geostatic stage); 0 = no time limit",
                                unit="s", ge=0.0)
    damping_until_speed: float = param(0.0, doc="or: damping ends once the layer's largest speed falls below this "
                                       "(kinetic energy < m N v^2/2); 0 = time only", unit="m/s", ge=0.0)

    def validate(self, path):
        if self.dilatancy_angle > self.friction_angle:
            raise ConfigError(f"{path}.dilatancy_angle = {self.dilatancy_angle}: must be <= friction_angle = "
                              f"{self.friction_angle} [deg]")

    @property
    def porosity(self) -> float:
        """n = e/(1+e)."""
        return self.void_ratio / (1.0 + self.void_ratio)

    @property
    def dry_density(self) -> float:
        """rho_d = G_s rho_w/(1+e), rho_w = 1000 kg/m^3."""
        return self.specific_gravity * 1000.0 / (1.0 + self.void_ratio)

    @property
    def particle_density(self) -> float:
        """The density soil particles carry: ``density`` if set, else the dry density."""
        return self.density if self.density > 0.0 else self.dry_density

    def buoyant_fraction(self, rho_w: float) -> float:
        """gamma'/gamma = 1 - (1 - n) rho_w/rho: the share of the weight the saturated
        skeleton carries as effective stress (the rest is buoyancy)."""
        return 1.0 - (1.0 - self.porosity) * rho_w / self.particle_density

    @property
    def bulk_modulus(self) -> float:
        return self.youngs_modulus / (3.0 * (1.0 - 2.0 * self.poisson_ratio))

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def wave_speed(self) -> float:
        """P-wave speed sqrt((K + 4G/3)/rho): the soil's acoustic time-step limit."""
        return ((self.bulk_modulus + 4.0 * self.shear_modulus / 3.0) / self.particle_density) ** 0.5


@dataclass(kw_only=True)
class BlockConfig:
    """A box of particles on the lattice of spacing dx."""

    lo: list[float] = param(doc="lower corner", unit="m", length=(2, 3))
    hi: list[float] = param(doc="upper corner", unit="m", length=(2, 3))
    layer: str = param("water", doc="layer the particles belong to", choices=("water", "soil", "air"))
    velocity: list[float] | None = param(None, doc="initial velocity", unit="m/s", length=(2, 3))
    pressure: str = param("hydrostatic", doc="initial pressure (water) / stress (soil): hydrostatic or geostatic "
                          "below the block top, or zero", choices=("hydrostatic", "zero"))
    k0: float = param(0.0, doc="soil: horizontal/vertical stress ratio of the geostatic start (0 = nu/(1-nu))",
                      ge=0.0, le=3.0)
    top_pressure: float = param(0.0, doc="water, air: gauge pressure at the block top (e.g. an air pocket "
                                "under water: the water's pressure there)", unit="Pa", ge=0.0)
    carve: bool = param(False, doc="remove the other fluid layer's particles inside this block (an air pocket "
                        "in water; put it after that block)")
    shape: str = param("box", doc="box: the whole box [lo, hi]; ellipse: the ellipse inscribed in it (a disc in "
                       "a square box, e.g. a bubble)", choices=("box", "ellipse"))

    def validate(self, path):
        for k, (a, b) in enumerate(zip(self.lo, self.hi)):
            if not b > a:
                raise ConfigError(f"{path}.hi[{k}] = {b}: must be > {path}.lo[{k}] = {a}")


@dataclass(kw_only=True)
class WallConfig:
    """A wall of ghost particles (Adami et al. 2012).

    kind = "box": the walls around the box [lo, hi] (the box is the fluid side),
    except the sides listed in ``open``. kind = "polyline" (2-D): the wall lies
    on ``fluid_side`` ("left"/"right" of the direction of travel) opposite to the
    fluid. kind = "plate": a thin internal wall (a sheet pile) along the segment
    p0 -> p1 of the given thickness, seen by each side on its own.
    """

    kind: str = param(doc="wall geometry", choices=("box", "polyline", "plate"))
    slip: str = param("no-slip", doc="tangential condition", choices=("no-slip", "free-slip"))
    velocity: list[float] | None = param(None, doc="wall velocity (tangential motion)", unit="m/s",
                                         length=(2, 3))
    layers: int = param(0, doc="ghost layers (0 = enough to cover the support 2h)", ge=0, le=10)
    lo: list[float] | None = param(None, doc="box: lower corner of the fluid side", unit="m", length=(2, 3))
    hi: list[float] | None = param(None, doc="box: upper corner of the fluid side", unit="m", length=(2, 3))
    open: list[str] | None = param(None, doc="box: sides without a wall, e.g. ['y+']")
    free_slip: list[str] | None = param(None, doc="box: sides that are free-slip whatever ``slip`` says, e.g. "
                                        "['x-', 'x+'] (a corner ghost is free-slip only if all its sides are)")
    points: list[list[float]] | None = param(None, doc="polyline: vertices", unit="m")
    fluid_side: str = param("left", doc="polyline: side of the fluid", choices=("left", "right"))
    p0: list[float] | None = param(None, doc="plate: one end of the mid-line (e.g. the tip)", unit="m",
                                   length=(2, 3))
    p1: list[float] | None = param(None, doc="plate: other end of the mid-line", unit="m", length=(2, 3))
    thickness: float = param(0.0, doc="plate: thickness", unit="m", ge=0.0)
    width: list[float] | None = param(None, doc="plate, 3-D: the z-range [z0, z1] it spans (default the domain's; "
                                      "narrower, water and soil pass round its ends)", unit="m", length=(2, 2))
    seen_by: list[str] | None = param(None, doc="layers the wall acts on (default all), e.g. ['soil']: a screen "
                                      "that holds the soil and lets water through")

    def validate(self, path):
        need = {"box": ("lo", "hi"), "polyline": ("points",), "plate": ("p0", "p1")}[self.kind]
        for name in need:
            if getattr(self, name) is None:
                raise ConfigError(f"{path}.{name}: required for kind = {self.kind!r}")
        if self.kind == "box":
            for k, (a, b) in enumerate(zip(self.lo, self.hi)):
                if not b > a:
                    raise ConfigError(f"{path}.hi[{k}] = {b}: must be > {path}.lo[{k}] = {a}")
            for key in ("open", "free_slip"):
                for s in getattr(self, key) or []:
                    if s not in SIDES:
                        raise ConfigError(f"{path}.{key} = {getattr(self, key)!r}: entries must be among "
                                          f"{', '.join(SIDES)}")
            both = sorted(set(self.free_slip or []) & set(self.open or []))
            if both:
                raise ConfigError(f"{path}.free_slip = {self.free_slip!r}: {', '.join(both)} also in open (no wall "
                                  "there to be free-slip)")
        elif self.free_slip:
            raise ConfigError(f"{path}.free_slip: only for kind = 'box' (a {self.kind} has one slip)")
        if self.kind == "polyline":
            if len(self.points) < 2 or any(len(p) != 2 for p in self.points):
                raise ConfigError(f"{path}.points: needs at least 2 vertices of 2 coordinates")
            for i, p in enumerate(self.points):
                for k, c in enumerate(p):
                    check_number(f"{path}.points[{i}][{k}]", c, {})
        if self.kind == "polyline":
            for i in range(1, len(self.points)):
                if self.points[i] == self.points[i - 1]:
                    raise ConfigError(f"{path}.points[{i}] = {self.points[i]}: repeats the previous vertex")
        if self.kind == "plate":
            if len(self.p0) != len(self.p1):
                raise ConfigError(f"{path}.p1 = {self.p1}: must have as many entries as p0 = {self.p0}")
            if self.thickness <= 0.0:
                raise ConfigError(f"{path}.thickness = {self.thickness}: must be > 0 for a plate")
            if math.dist(self.p0, self.p1) == 0.0:
                raise ConfigError(f"{path}.p1 = {self.p1}: must differ from p0")


@dataclass(kw_only=True)
class ReservoirConfig:
    """Head-controlled reservoirs: water rising above ``level`` over the downstream
    x-range is moved to the upstream surface every ``every`` steps, holding the head
    difference (in 3-D both span the domain's z-range); a ``level_end`` below ``level`` lowers the downstream level linearly
    over ``ramp_time``, which raises the head difference (warpsph.reservoir)."""

    upstream: list[float] = param(doc="x-range [x0, x1] of the upstream reservoir (water is put here)", unit="m",
                                  length=(2, 2))
    downstream: list[float] = param(doc="x-range [x0, x1] of the downstream reservoir (water is taken here)",
                                    unit="m", length=(2, 2))
    level: float = param(doc="downstream water level held at t = 0", unit="m")
    level_end: float | None = param(None, doc="downstream level at t = ramp_time (None = level: no ramp)",
                                    unit="m")
    ramp_time: float = param(0.0, doc="duration of the level ramp (0 = none)", unit="s", ge=0.0)
    every: int = param(10, doc="steps between transfers", ge=1, le=100000)

    def validate(self, path):
        for name in ("upstream", "downstream"):
            lo, hi = getattr(self, name)
            if not hi > lo:
                raise ConfigError(f"{path}.{name} = {[lo, hi]}: the second entry must be > the first")
        (a0, a1), (b0, b1) = self.upstream, self.downstream
        if a0 < b1 and b0 < a1:
            raise ConfigError(f"{path}.upstream = {self.upstream} and downstream = {self.downstream}: must not "
                              "overlap")
        if self.level_end is not None and self.level_end > self.level:
            raise ConfigError(f"{path}.level_end = {self.level_end}: must be <= level = {self.level} [m] (the "
                              "ramp lowers the downstream level)")
        if self.level_end is not None and self.level_end != self.level and self.ramp_time <= 0.0:
            raise ConfigError(f"{path}.ramp_time = {self.ramp_time}: must be > 0 when level_end differs from level")


@dataclass(kw_only=True)
class OutputConfig:
    """What the run writes."""

    frames: int = param(50, doc="number of output frames after the initial one", ge=1, le=100000)
    usd: bool = param(False, doc="write a USD point-cloud animation (needs usd-core)")
    h5: bool = param(True, doc="write HDF5 frames (+ XDMF sidecar for ParaView)")
    checkpoint_every: float = param(600.0, doc="wall-clock time between checkpoints (<scene>.ckpt.h5, with the "
                                    "HDF5 output; 0 = after every batch of steps)", unit="s", ge=0.0, le=1.0e9)


@dataclass(kw_only=True)
class Scene:
    """A whole scene: what a TOML scene file holds."""

    scene: SceneInfo
    domain: DomainConfig
    solver: SolverConfig
    water: MaterialWater | None = None
    soil: MaterialSoil | None = None
    air: MaterialAir | None = None
    reservoir: ReservoirConfig | None = None
    output: OutputConfig = param(default_factory=OutputConfig)
    block: list[BlockConfig] = param(default_factory=list)
    wall: list[WallConfig] = param(default_factory=list)

    @property
    def dim(self) -> int:
        return self.scene.dim

    def validate(self, path=""):
        d = self.dim
        _dims(self.domain, ("lo", "hi", "periodic"), d, "domain")
        _dims(self.solver, ("gravity",), d, "solver")
        for i, b in enumerate(self.block):
            _dims(b, ("lo", "hi", "velocity"), d, f"block[{i}]")
            if getattr(self, b.layer) is None:
                raise ConfigError(f"block[{i}].layer = {b.layer!r}: the scene has no [{b.layer}] table")
            for k in range(d):
                if b.lo[k] < self.domain.lo[k] or b.hi[k] > self.domain.hi[k]:
                    raise ConfigError(f"block[{i}] = [{b.lo}, {b.hi}]: must lie inside the domain "
                                      f"[{self.domain.lo}, {self.domain.hi}]")
        for i, w in enumerate(self.wall):
            _dims(w, ("lo", "hi", "velocity", "p0", "p1"), d, f"wall[{i}]")
            for name in w.seen_by or []:
                if name not in ("water", "soil", "air") or getattr(self, name) is None:
                    raise ConfigError(f"wall[{i}].seen_by = {w.seen_by!r}: {name!r} is not a layer of this scene")
            if w.kind == "polyline" and d != 2:
                raise ConfigError(f"wall[{i}].kind = 'polyline': only in 2-D scenes")
            if w.width is not None:
                if w.kind != "plate" or d != 3:
                    raise ConfigError(f"wall[{i}].width = {w.width}: only for a plate in a 3-D scene (a 2-D plate "
                                      "spans the whole depth)")
                z0, z1 = w.width
                if not (self.domain.lo[2] <= z0 < z1 <= self.domain.hi[2]):
                    raise ConfigError(f"wall[{i}].width = {w.width}: must satisfy {self.domain.lo[2]} <= z0 < z1 <= "
                                      f"{self.domain.hi[2]} (the domain's z-range) [m]")
        if not self.block:
            raise ConfigError("block: the scene has no particle blocks")
        if self.air is not None and self.soil is not None and self.air.viscosity <= 0.0:
            raise ConfigError(f"air.viscosity = {self.air.viscosity}: must be > 0 [m^2/s] in a scene with soil "
                              "(the air's conductivity in the pores is k nu_w/nu_a)")
        if self.water is not None and self.soil is None and self.water.pore_pressure_gradient in PORE_WATER_ONLY:
            raise ConfigError(f"water.pore_pressure_gradient = {self.water.pore_pressure_gradient!r}: acts on pore "
                              "water only, and the scene has no [soil]; use 'symmetric' or 'auto' (the default)")
        if self.water is not None and self.soil is None and (self.water.pore_shifting or 0.0) > 0.0:
            raise ConfigError(f"water.pore_shifting = {self.water.pore_shifting}: shifts pore water only, and the "
                              "scene has no [soil]; use 0 or leave it unset (the default)")
        for i, b in enumerate(self.block):
            if b.layer == "soil" and (b.top_pressure or b.carve):
                raise ConfigError(f"block[{i}]: top_pressure and carve are for water and air blocks")
        for i, a in enumerate(self.block):  # a layer's box blocks must not overlap (ellipses: the builder
            for j in range(i):               # keeps the first block's particle where two fill one point)
                b = self.block[j]
                if (a.layer == b.layer and a.shape == b.shape == "box"
                        and all(min(a.hi[k], b.hi[k]) > max(a.lo[k], b.lo[k]) for k in range(d))):
                    raise ConfigError(f"block[{j}] = [{b.lo}, {b.hi}] and block[{i}] = [{a.lo}, {a.hi}] (both "
                                      f"layer {a.layer!r}): they overlap, so the particles there would be doubled; "
                                      "a layer's blocks must not overlap (other layers may: carve = true removes "
                                      "another fluid inside a block)")
        if self.reservoir is not None:
            if self.water is None:
                raise ConfigError("reservoir: the scene has no [water] table")
            r = self.reservoir
            for name, v in (("level", r.level), ("level_end", r.level_end)):
                if v is not None and not self.domain.lo[1] < v < self.domain.hi[1]:
                    raise ConfigError(f"reservoir.{name} = {v}: must lie inside the domain's y-range "
                                      f"({self.domain.lo[1]}, {self.domain.hi[1]}) [m]")
            for name in ("upstream", "downstream"):
                lo, hi = getattr(self.reservoir, name)
                if lo < self.domain.lo[0] or hi > self.domain.hi[0]:
                    raise ConfigError(f"reservoir.{name} = {[lo, hi]}: must lie inside the domain's x-range "
                                      f"[{self.domain.lo[0]}, {self.domain.hi[0]}]")
        ext = min(b - a for a, b in zip(self.domain.lo, self.domain.hi))
        radius = 2.0 * self.solver.h_factor * self.solver.dx * (1.05 if self.solver.variable_h else 1.0)
        for k in range(d):
            length = self.domain.hi[k] - self.domain.lo[k]
            if self.domain.periodic[k] and length < 2.0 * radius:
                raise ConfigError(f"domain: periodic axis {AXES[k]} has length {length:g} m; it must be at least "
                                  f"twice the search radius, {2.0 * radius:g} m (or make dx smaller)")
        if ext < self.solver.dx:
            raise ConfigError(f"solver.dx = {self.solver.dx}: larger than the domain ({ext:g} m)")


def _dims(obj, names, d, path):
    for name in names:
        v = getattr(obj, name)
        if v is not None and len(v) != d:
            raise ConfigError(f"{path}.{name} = {v!r}: must have {d} entries (scene.dim = {d})")


def scene_from_dict(data: dict) -> Scene:
    """Validate a parsed TOML document and build the Scene."""
    return from_dict(Scene, data, "")


def load_scene(path_or_text: str, is_text: bool = False) -> Scene:
    """Read a scene from a TOML file path (or TOML text with ``is_text=True``)."""
    if is_text:
        text = path_or_text
    else:
        with open(path_or_text, "rb") as fh:
            text = fh.read().decode("utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"scene file is not valid TOML: {exc}") from None
    return scene_from_dict(data)


def scene_to_toml(scene: Scene) -> str:
    """The scene as a commented TOML document that :func:`load_scene` reads back."""
    return to_toml(scene)


def rechecked(scene: Scene) -> Scene:
    """The scene validated again after its fields were set in Python (a ConfigError names a
    bad field and its allowed range, as for a scene file)."""
    return load_scene(scene_to_toml(scene), is_text=True)
