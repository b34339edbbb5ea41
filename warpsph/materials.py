"""Documented soil presets: a loose and a dense sand of the same grains.

Values are typical of a clean, uniform quartz sand (Toyoura-type: G_s = 2.65,
e_max ~ 0.98, e_min ~ 0.60; Ishihara 1993, Geotechnique 43(3) 351 and Verdugo &
Ishihara 1996, Soils Found. 36(2) 81). Friction angles from the usual ranges
for sand (loose 28-30 deg, dense 38-42 deg; Das, Principles of Geotechnical
Engineering, ch. on shear strength), Young's moduli from the usual ranges of
drained E for sand (loose 10-25 MPa, dense 50-80 MPa; Das, Principles of
Foundation Engineering, elastic parameters of soils), permeability from
Hazen-type estimates for a fine-medium sand (1e-4 to 2e-4 m/s, lower when
dense). They are starting points for a scene, not site data.
"""

from __future__ import annotations

import dataclasses

from .config import MaterialSoil

SOIL_PRESETS: dict[str, MaterialSoil] = {
    "loose-sand": MaterialSoil(specific_gravity=2.65, void_ratio=0.9, youngs_modulus=10e6, poisson_ratio=0.3,
                               cohesion=0.0, friction_angle=30.0, dilatancy_angle=0.0, permeability=2e-4),
    "dense-sand": MaterialSoil(specific_gravity=2.65, void_ratio=0.6, youngs_modulus=50e6, poisson_ratio=0.3,
                               cohesion=0.0, friction_angle=40.0, dilatancy_angle=10.0, permeability=1e-4),
}


def soil_preset(name: str, **changes) -> MaterialSoil:
    """A copy of a preset, with fields replaced by ``changes``."""
    from .params import ConfigError

    if name not in SOIL_PRESETS:
        raise ConfigError(f"soil preset {name!r}: unknown; presets: {', '.join(SOIL_PRESETS)}")
    mat = dataclasses.replace(SOIL_PRESETS[name], **changes)
    mat.validate(f"soil preset {name}")
    return mat
