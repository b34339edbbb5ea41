"""Model (what does not change in time) and State (what does).

``ModelBuilder.finalize()`` makes a :class:`Model`; ``model.state()`` makes a
:class:`State`; a solver advances ``state_in -> state_out``. A *layer* is one
phase's particle set (water now; soil and air later) with its own arrays,
material and neighbour grid; layers overlap in space and interact through
cross-layer neighbour sums. Wall (ghost) particles are shared by all layers;
each layer keeps its own ghost values (pressure, velocity, density) for them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import warp as wp

from .config import BLOCK_DIM_DEFAULT
from .kernels_space import Plates, Space

PHASE_WALL, PHASE_WATER, PHASE_SOIL, PHASE_AIR = 0, 1, 2, 3


@dataclass
class LayerModel:
    """Constants of one layer."""

    name: str
    phase: int
    count: int  # particle_count
    particle_mass: float  # reference mass rho0 dx^d [kg] (per metre of depth in 2-D); fluids: initial_mass
    smoothing_length: float  # h0 = h_factor dx [m]
    material: object  # MaterialWater, ...
    initial_position: np.ndarray  # (N, 3) host copy for model.state()
    initial_velocity: np.ndarray  # (N, 3)
    initial_density: np.ndarray  # (N,)
    initial_stress: np.ndarray | None = None  # (N, 3, 3) soil only
    start_mass: bool = False  # fluids: m = rho(t=0) dx^d per particle (the air of a scene with soil)

    @property
    def initial_mass(self) -> np.ndarray:
        """Each fluid particle's mass: m = rho0 dx^d, or with ``start_mass`` m_a = rho_a(t=0) dx^d, so that
        its volume m/rho is the lattice cell dx^d whatever its start pressure. The builder sets it for the
        air of a scene with soil: with m = rho0 dx^d an air particle started at p has V = dx^d rho0/rho(p),
        15-20 % small for the stiffened air of a pocket under 2 kPa (c = 100 m/s), so the cross sums of the
        interface held ~0.8 of the volume they replace and the water kept a pressure jump of ~0.4 p against
        the air (docs/THEORY.md section 12). Free air keeps one mass: with start masses a free 1000:1 pocket
        (R = 10 dx, c = 340 m/s, a 1.7 % change) blew up at 0.045 s where it had run stable, and water gains
        nothing measurable (start compression <= 1 %)."""
        if not self.start_mass:
            return np.full(self.count, self.particle_mass)
        return self.particle_mass * np.asarray(self.initial_density, float) / self.material.density


@dataclass
class WallModel:
    """Ghost particles on the device, shared by all layers, and their static grid."""

    count: int
    volume: float  # V_w = dx^d [m^d]
    position: wp.array  # (M,) vec3
    normal: wp.array  # (M,) vec3, unit, into the fluid
    mirror: wp.array  # (M,) mat33 reflection for free-slip tensors (corner ghosts: across both faces)
    side: wp.array  # (M,) int32: -1 or 2*plate + side
    slip: wp.array  # (M,) int32: 0 no-slip, 1 free-slip
    velocity: wp.array  # (M,) vec3 prescribed wall velocity
    grid: wp.HashGrid | None
    near: wp.array = None  # (nx*ny*nz,) uint8 coarse-cell mask "a wall particle within one radius"
    near_origin: tuple = (0.0, 0.0, 0.0)
    near_dims: tuple = (1, 1, 1)
    near_cell: float = 1.0


@dataclass
class Model:
    """Everything constant during a run, on one device."""

    device: str
    dim: int
    dx: float
    h_factor: float
    kernel: str  # smoothing function (smoothing.KERNELS); space.kind is its index
    gravity: np.ndarray  # (3,)
    domain_lo: np.ndarray  # (3,)
    domain_hi: np.ndarray  # (3,)
    periodic: tuple  # 3 bools
    space: Space
    plates: Plates  # thin plates: pair blocking and one-sided ghosts
    plate_count: int
    guards: Plates  # every wall face (box sides, polyline segments, plate mid-surfaces): no drift crosses one
    walls: WallModel
    layers: dict[str, LayerModel] = field(default_factory=dict)
    grid_dims: tuple = (1, 1, 1)
    # what a layer sees where it differs from the whole (walls with seen_by, e.g. a soil-only screen)
    layer_walls: dict[str, WallModel] = field(default_factory=dict)
    layer_plates: dict[str, Plates] = field(default_factory=dict)
    layer_guards: dict[str, Plates] = field(default_factory=dict)
    block_dim: int = BLOCK_DIM_DEFAULT  # GPU threads per block of every launch (the Solver sets solver.block_dim)

    def walls_of(self, layer: str) -> WallModel:
        return self.layer_walls.get(layer, self.walls)

    def plates_of(self, layer: str) -> Plates:
        return self.layer_plates.get(layer, self.plates)

    def guards_of(self, layer: str) -> Plates:
        return self.layer_guards.get(layer, self.guards)

    @property
    def particle_count(self) -> int:
        return sum(layer.count for layer in self.layers.values())

    def state(self) -> "State":
        """A fresh State holding the initial particle data."""
        phases = {m.phase for m in self.layers.values()}
        # only then the fluids keep pore_grad (water, air: each a pore fluid of the soil)
        coupled = PHASE_SOIL in phases and bool(phases & {PHASE_WATER, PHASE_AIR})
        layers = {}
        for name, lm in self.layers.items():
            layers[name] = LayerState.create(lm, self.walls_of(name).count, self.device, coupled,
                                             renormalized_diffusion(lm.material))
        return State(layers=layers, device=self.device)


@dataclass
class LayerState:
    """Time-varying arrays of one layer. ``particle_id`` is the global id in build order."""

    particle_position: wp.array
    particle_velocity: wp.array
    particle_position_residual: wp.array  # the drift's sub-ulp remainder (kernels_water.water_kick_drift) [m]
    particle_density: wp.array
    particle_pressure: wp.array
    particle_acceleration: wp.array  # dv/dt at the current state
    particle_density_rate: wp.array  # drho/dt at the current state
    particle_h: wp.array  # smoothing length (constant unless variable_h)
    particle_id: wp.array
    wall_pressure: wp.array  # ghost pressure this layer sets on each wall particle
    wall_velocity: wp.array  # ghost velocity (no-slip / free-slip mirror)
    wall_density: wp.array  # ghost density
    # soil only (None for fluids)
    particle_stress: wp.array = None  # Cauchy stress, tension-positive, mat33 [Pa]
    particle_plastic_strain: wp.array = None  # accumulated equivalent plastic strain
    particle_initial_position: wp.array = None  # for displacements
    particle_art_stress: wp.array = None  # Monaghan (2000) artificial stress R_a (mat33)
    particle_stress_diffusion: wp.array = None  # stress diffusion rate D_sigma (mat33) [Pa/s]
    particle_stress_grad_x: wp.array = None  # d/dx of sigma - sigma_geostatic (mat33) [Pa/m], for the diffusion
    particle_stress_grad_y: wp.array = None
    particle_stress_grad_z: wp.array = None
    stress_grad_prev: tuple = None  # the three gradients of the previous step (read while the new are written)
    wall_stress: wp.array = None  # ghost stress this layer sets on each wall particle
    # water only (None for soil): porosity seen from the soil layer (1 without soil)
    particle_mass: wp.array = None  # per-particle mass [kg]: n0 LayerModel.initial_mass (n0 set at the first initialize)
    particle_porosity: wp.array = None  # n at the particle (kernels_coupling.water_porosity)
    particle_density_residual: wp.array = None  # the density update's sub-ulp remainder
    # (kernels_water.water_density_update) [kg/m^3]
    pore_grad: wp.array = None  # G^p ~ grad p [Pa/m], for the soil's buoyancy (coupled scenes; else empty;
    # written and read within a step, so neither reordered nor checkpointed: checkpoint.SCRATCH)
    drag_weight: wp.array = None  # S_a = sum_s V_s W_as, the drag sums' weight (kernels_coupling.water_porosity;
    # coupled scenes, else empty; scratch like pore_grad)
    density_grad: wp.array = None  # renormalised grad rho* for the density diffusion (scratch like pore_grad;
    # empty unless renormalized_diffusion)
    wall_porosity: wp.array = None  # n at each wall particle
    # soil only: the drag acceleration from water (coupled scenes)
    particle_drag: wp.array = None

    @staticmethod
    def create(lm: LayerModel, wall_count: int, device, coupled: bool = False,
               renorm: bool = False) -> "LayerState":
        n = lm.count
        soil = lm.phase == PHASE_SOIL
        mat = lambda m: wp.zeros(m, dtype=wp.mat33, device=device) if soil else None
        return LayerState(
            particle_position=wp.array(lm.initial_position, dtype=wp.vec3, device=device),
            particle_velocity=wp.array(lm.initial_velocity, dtype=wp.vec3, device=device),
            particle_position_residual=wp.zeros(n, dtype=wp.vec3, device=device),
            particle_density=wp.array(lm.initial_density, dtype=float, device=device),
            particle_pressure=wp.zeros(n, dtype=float, device=device),
            particle_acceleration=wp.zeros(n, dtype=wp.vec3, device=device),
            particle_density_rate=wp.zeros(n, dtype=float, device=device),
            particle_h=wp.full(n, lm.smoothing_length, dtype=float, device=device),
            particle_id=wp.array(np.arange(n, dtype=np.int32), dtype=wp.int32, device=device),
            wall_pressure=wp.zeros(wall_count, dtype=float, device=device),
            wall_velocity=wp.zeros(wall_count, dtype=wp.vec3, device=device),
            wall_density=wp.zeros(wall_count, dtype=float, device=device),
            particle_stress=_initial_stress(lm, device) if soil else None,
            particle_plastic_strain=wp.zeros(n, dtype=float, device=device) if soil else None,
            particle_initial_position=wp.array(lm.initial_position, dtype=wp.vec3, device=device) if soil else None,
            particle_art_stress=mat(n),
            particle_stress_diffusion=mat(n),
            particle_stress_grad_x=mat(n),
            particle_stress_grad_y=mat(n),
            particle_stress_grad_z=mat(n),
            stress_grad_prev=(mat(n), mat(n), mat(n)) if soil else None,
            wall_stress=mat(wall_count),
            particle_mass=None if soil else wp.array(lm.initial_mass, dtype=float, device=device),
            particle_porosity=None if soil else wp.ones(n, dtype=float, device=device),
            particle_density_residual=None if soil else wp.zeros(n, dtype=float, device=device),
            pore_grad=None if soil else wp.zeros(n if coupled else 0, dtype=wp.vec3, device=device),
            drag_weight=None if soil else wp.zeros(n if coupled else 0, dtype=float, device=device),
            density_grad=None if soil else wp.zeros(n if renorm else 0, dtype=wp.vec3, device=device),
            wall_porosity=None if soil else wp.ones(wall_count, dtype=float, device=device),
            particle_drag=wp.zeros(n, dtype=wp.vec3, device=device) if soil else None,
        )

    def arrays(self) -> dict[str, wp.array]:
        """The per-particle arrays (those a reorder permutes)."""
        return {k: v for k, v in self.__dict__.items() if k.startswith("particle_") and v is not None}


def renormalized_diffusion(material) -> bool:
    """Whether a fluid layer's density diffusion removes the renormalised linear part of
    rho* (kernels_water.water_density_gradient) instead of the hydrostatic one
    (``diffusion_correction = "renormalized"`` and diffusion on; never for air)."""
    return (getattr(material, "diffusion_correction", "hydrostatic") == "renormalized"
            and getattr(material, "density_diffusion", 0.0) > 0.0)


def _initial_stress(lm: LayerModel, device) -> wp.array:
    stress = lm.initial_stress if lm.initial_stress is not None else np.zeros((lm.count, 3, 3))
    return wp.array(np.asarray(stress, np.float32), dtype=wp.mat33, device=device)


@dataclass
class State:
    """All time-varying data. ``time`` (float64) and ``dt`` (float32, like every state array; float64 in
    the copy benchmarks/float64_build.py writes) live on the device
    so that a step needs no host round-trip; read them with :meth:`time_host`."""

    layers: dict[str, LayerState]
    device: str
    time: wp.array = None
    dt: wp.array = None
    step: int = 0
    initialized: bool = False  # Solver.initialize has run (water masses scaled by the porosity)

    def __post_init__(self):
        if self.time is None:
            self.time = wp.zeros(1, dtype=wp.float64, device=self.device)
        if self.dt is None:
            self.dt = wp.zeros(1, dtype=wp.float32, device=self.device)

    def time_host(self) -> float:
        return float(self.time.numpy()[0])

    def dt_host(self) -> float:
        return float(self.dt.numpy()[0])
