"""Host-side snapshot of a run, the contract between the solver and the writers.

The solver never hands Warp arrays to a writer. Once per output frame it copies
each layer's fields to NumPy, ordered by the particle's global id, into a
:class:`Frame`; the static description of the run (layers, walls, the scene
file) goes once into an :class:`OutputInfo`. Writers (``RecorderUSD``,
``RecorderHDF5``) only ever see these two types, so they can be tested with
synthetic data and stay independent of the kernels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LayerInfo:
    """Constants of one particle layer (one phase)."""

    name: str
    """Layer name, e.g. ``"water"``; used as the prim / group name."""
    phase: int
    """Phase id written as a primvar: 0 wall, 1 water, 2 soil, 3 air."""
    particle_count: int
    """Number of particles N in the layer."""
    particle_radius: float
    """Half the initial particle spacing dx/2 [m]; USD widths are 2 * radius."""
    particle_mass: float
    """Mass of one particle [kg] (per metre of depth in 2-D)."""
    smoothing_length: float
    """Initial smoothing length h [m] (support radius 2h)."""
    material: dict = field(default_factory=dict)
    """Material constants, name -> float/int/str (SI units), stored as attributes."""


@dataclass
class OutputInfo:
    """Static description of a run, written once at the start of an output file."""

    dim: int
    """Spatial dimension, 2 or 3. Positions are always 3-vectors (z = 0 in 2-D)."""
    layers: list[LayerInfo]
    """The moving layers, in a fixed order."""
    wall_position: np.ndarray
    """Ghost (wall) particle positions, shape (M, 3), float32 [m]. M may be 0."""
    wall_normal: np.ndarray
    """Unit normals of the wall particles pointing into the fluid, shape (M, 3)."""
    wall_radius: float
    """Half the wall particle spacing [m]."""
    scene_toml: str = ""
    """The scene as a TOML document (exactly what ``warpsph show`` prints)."""
    frames_per_second: float = 24.0
    """Frame rate used for USD timeCodesPerSecond (frame k has time code k)."""
    attributes: dict = field(default_factory=dict)
    """Extra run metadata (solver options, version, device), name -> scalar/str."""


@dataclass
class Frame:
    """One output frame: every layer's fields at one time."""

    step: int
    """Solver step count at this frame."""
    time: float
    """Simulated time [s]."""
    layers: dict[str, dict[str, np.ndarray]]
    """layer name -> field name -> array ordered by particle id.

    Always present: ``position`` (N, 3) float32 [m], ``velocity`` (N, 3) float32
    [m/s], ``id`` (N,) int32. Usually: ``pressure`` (N,) [Pa], ``density`` (N,)
    [kg/m^3]. Other fields may be any float32/int32 array of shape (N,) or
    (N, k) (for instance a stress tensor as (N, 9)); writers must carry every
    field they are given, not only the known ones.
    """
    ledger: dict[str, dict[str, float]] = field(default_factory=dict)
    """Mass ledger per layer at this frame: layer name -> ``start`` (mass at the run's
    start), ``stored`` (mass now), ``in`` and ``out`` (mass that entered / left through
    boundaries since the start) [kg, per metre of depth in 2-D]; stored = start + in - out.
    May be empty (a writer then writes none)."""
