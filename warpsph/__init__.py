"""warpsph: smoothed-particle hydrodynamics for seepage failure of soil, in NVIDIA Warp.

Layers (water now; soil and air next) are separate particle sets that overlap
in space. ``ModelBuilder -> Model -> State``; ``Solver.step(state_in, state_out)``;
``Simulation`` runs a scene with output. See README.md and docs/THEORY.md.
"""

__version__ = "0.1.0"
PRECISION = "float32"
"""The kernels' floating-point type (benchmarks/float64_build.py writes a float64 copy of the package)."""

from .config import Scene, load_scene, scene_to_toml  # noqa: E402
from .params import ConfigError  # noqa: E402
from .scenes import builtin_names, builtin_scene  # noqa: E402

__all__ = ["__version__", "PRECISION", "Scene", "load_scene", "scene_to_toml", "ConfigError", "builtin_names", "builtin_scene",
           "ModelBuilder", "Model", "State", "Solver", "Simulation", "InstabilityError"]


def __getattr__(name):
    # Warp-heavy modules load on first use so that `import warpsph` stays light.
    if name == "ModelBuilder":
        from .builder import ModelBuilder

        return ModelBuilder
    if name in ("Model", "State"):
        from . import model

        return getattr(model, name)
    if name in ("Solver", "InstabilityError"):
        from . import solver

        return getattr(solver, name)
    if name == "Simulation":
        from .simulation import Simulation

        return Simulation
    raise AttributeError(f"module 'warpsph' has no attribute {name!r}")
