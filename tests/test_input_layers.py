"""Bad input in the soil, air and reservoir tables and across layers (issue 7, "Bad input", for every
layer): each invalid value is a ConfigError that names the field, the value and the allowed range,
before any kernel runs; random mutations of a three-layer scene file load or fail that way.
Reference: the contract of load_scene (STYLE.md principle 5), as tests/test_config.py holds it for
the water-only tables."""

import copy
import math

import numpy as np
import pytest
import warp as wp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import warpsph
from warpsph import ConfigError, load_scene, scene_to_toml
from warpsph.builder import builder_from_scene
from warpsph.config import scene_from_dict, tomllib
from warpsph.scenes import builtin_text
from warpsph.simulation import Simulation

from test_config import _get, _set  # noqa: E402  (the mutation helpers of the water-table tests)


def three_layers() -> dict:
    """sheet-pile-air: water, loose sand, an air pocket, reservoirs."""
    return tomllib.loads(builtin_text("sheet-pile-air"))


BAD = [
    # (id, mutation, substrings the message must contain)
    ("air-sound-speed-negative", _set(("air", "sound_speed"), -1.0), ["air.sound_speed = -1.0", "[m/s]", "> 0.0"]),
    ("air-density-negative", _set(("air", "density"), -1.2), ["air.density = -1.2", "[kg/m^3]", "> 0.0"]),
    ("air-viscosity-negative", _set(("air", "viscosity"), -1e-5), ["air.viscosity", ">= 0.0"]),
    ("air-viscosity-zero-with-soil", _set(("air", "viscosity"), 0.0), ["air.viscosity = 0.0", "> 0", "soil"]),
    ("air-surface-tension", _set(("air", "surface_tension"), -1.0), ["air.surface_tension", ">= 0.0 and <= 1000.0"]),
    ("air-unknown-key", _set(("air", "bogus"), 1), ["air:", "unknown key", "bogus", "allowed: density"]),
    ("air-wrong-type", _set(("air", "density"), "light"), ["air.density = 'light'", "must be a number"]),
    ("air-not-a-table", _set(("air",), "x"), ["air = 'x'", "must be a table"]),
    ("water-density-floor-1", _set(("water", "density_floor"), 1.0), ["water.density_floor = 1.0", ">= 0.0 and < 1.0"]),
    ("water-density-floor-negative", _set(("water", "density_floor"), -0.1), ["water.density_floor = -0.1", ">= 0.0"]),
    ("soil-permeability-negative", _set(("soil", "permeability"), -1e-3),
     ["soil.permeability = -0.001", "[m/s]", "> 0.0"]),
    ("soil-void-ratio-zero", _set(("soil", "void_ratio"), 0.0), ["soil.void_ratio = 0.0", "> 0.0 and <= 5.0"]),
    ("soil-friction-95", _set(("soil", "friction_angle"), 95.0), ["soil.friction_angle = 95.0", "> 0.0 and < 90.0"]),
    ("soil-poisson-0.5", _set(("soil", "poisson_ratio"), 0.5), ["soil.poisson_ratio = 0.5", "> 0.0 and < 0.5"]),
    ("soil-specific-gravity", _set(("soil", "specific_gravity"), 0.9), ["soil.specific_gravity", "> 1.0"]),
    ("soil-dilatancy-above-friction", _set(("soil", "dilatancy_angle"), 40.0),
     ["soil.dilatancy_angle = 40.0", "<= friction_angle = 30.0"]),
    ("soil-cohesion-negative", _set(("soil", "cohesion"), -1.0), ["soil.cohesion = -1.0", "[Pa]", ">= 0.0"]),
    ("soil-damping", _set(("soil", "damping"), -0.1), ["soil.damping = -0.1", ">= 0.0 and <= 1.0"]),
    ("soil-unknown-key", _set(("soil", "bogus"), 1), ["soil:", "bogus", "allowed: specific_gravity"]),
    ("soil-wrong-type", _set(("soil", "youngs_modulus"), "stiff"), ["soil.youngs_modulus = 'stiff'", "a number"]),
    ("reservoir-unknown-key", _set(("reservoir", "bogus"), 1), ["reservoir:", "bogus", "allowed: upstream"]),
    ("reservoir-level-outside", _set(("reservoir", "level"), 1.0), ["reservoir.level = 1.0", "(0.0, 0.65)"]),
    ("reservoir-every-zero", _set(("reservoir", "every"), 0), ["reservoir.every = 0", ">= 1"]),
    ("reservoir-range-reversed", _set(("reservoir", "upstream"), [0.3, 0.1]), ["reservoir.upstream", "> the first"]),
    ("block-top-pressure-nan", _set(("block", 3, "top_pressure"), math.nan), ["block[3].top_pressure", "finite"]),
    ("block-shape", _set(("block", 3, "shape"), "circle"), ["block[3].shape = 'circle'", "'box', 'ellipse'"]),
    ("block-k0-negative", _set(("block", 2, "k0"), -0.5), ["block[2].k0 = -0.5", ">= 0.0 and <= 3.0"]),
    ("soil-block-carve", _set(("block", 2, "carve"), True), ["block[2]", "carve are for water and air"]),
    ("air-block-no-air-table", lambda d: d.pop("air"), ["block[3].layer = 'air'", "no [air] table"]),
    ("overlapping-water-blocks", _set(("block", 1, "lo"), [0.15, 0.0]),
     ["block[0] = [[0.0, 0.0], [0.2, 0.47]]", "block[1]", "overlap", "doubled"]),
]


@pytest.mark.parametrize("mutate,needles", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_layer_value_names_field(mutate, needles):
    d = three_layers()
    mutate(d)
    with pytest.raises(ConfigError) as err:
        scene_from_dict(d)
    for needle in needles:
        assert needle in str(err.value), f"{needle!r} not in {str(err.value)!r}"


def test_blocks_of_different_layers_may_overlap_and_touching_blocks_load():
    """Overlap is refused within a layer only: sheet-pile-air's water, soil and air overlap by design,
    and blocks that share a face (upward-seepage's three water blocks) are not an overlap."""
    scene_from_dict(three_layers())
    d = tomllib.loads(builtin_text("upward-seepage"))
    assert sum(b["layer"] == "water" for b in d["block"]) == 3
    scene_from_dict(d)


def test_empty_block_is_a_config_error_before_any_kernel(monkeypatch):
    """A block that spans no lattice point (i + 1/2) dx adds no particle: refused when the model is
    built, naming the block and dx, and no kernel has been launched."""
    d = three_layers()
    d["block"][3].update(lo=[0.211, 0.081], hi=[0.212, 0.082])  # 1 mm box between lattice points
    scene = scene_from_dict(d)  # the file itself is valid
    launches = []
    monkeypatch.setattr(wp, "launch", lambda *a, **k: launches.append(a))
    with pytest.raises(ConfigError, match=r"block\[3\] = .*holds no particle at solver\.dx = 0\.005"):
        Simulation(scene, "cpu")
    assert launches == []
    with pytest.raises(ConfigError, match=r"block\[3\]"):
        builder_from_scene(scene)


@pytest.mark.parametrize("name,layer_speed", [("hydrostatic", ("water", "sound_speed")),
                                              ("air-pocket", ("air", "sound_speed")),
                                              ("column-collapse", None)])
def test_time_step_above_the_acoustic_limit_fails_before_any_kernel(monkeypatch, name, layer_speed):
    """solver.dt above cfl h/c of the fastest layer (water, the air's c = 340 m/s, the soil's elastic
    wave speed) is a ConfigError naming solver.dt and the limit, raised before any kernel runs; dt
    at 0.9 of that limit passes the check."""
    sc = warpsph.builtin_scene(name)
    h = sc.solver.h_factor * sc.solver.dx
    if layer_speed is None:
        m = sc.soil
        speed = math.sqrt(m.youngs_modulus * (1 - m.poisson_ratio)
                          / ((1 + m.poisson_ratio) * (1 - 2 * m.poisson_ratio) * m.particle_density))
    else:
        speed = max(getattr(getattr(sc, lay), "sound_speed") for lay in ("water", "air")
                    if getattr(sc, lay) is not None)
    limit = sc.solver.cfl * h / speed
    launches = []
    real = wp.launch
    monkeypatch.setattr(wp, "launch", lambda *a, **k: launches.append(a))
    sc.solver.dt = 1.5 * limit
    with pytest.raises(ConfigError, match=r"solver\.dt = .* above the stability limit") as err:
        Simulation(sc, "cpu")
    assert launches == []
    quoted = float(str(err.value).split("limit ")[1].split(" s")[0])
    assert quoted == pytest.approx(limit, rel=5e-3)  # printed to 3 significant digits
    monkeypatch.setattr(wp, "launch", real)
    sc.solver.dt = 0.9 * limit
    Simulation(sc, "cpu")


_PATHS = [("air", "sound_speed"), ("air", "density"), ("air", "viscosity"), ("soil", "void_ratio"),
          ("soil", "permeability"), ("soil", "friction_angle"), ("soil", "law"), ("reservoir", "level"),
          ("reservoir", "upstream"), ("block", 3, "top_pressure"), ("block", 3, "shape"), ("block", 3, "carve"),
          ("block", 2, "k0"), ("block", 3, "lo"), ("block", 1, "lo"), ("air",), ("soil",), ("reservoir",),
          ("air", "bogus"), ("wall", 1, "seen_by")]
_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1.0, 2.0),
                    st.integers(-3, 100), st.text(max_size=6), st.booleans(),
                    st.lists(st.floats(-0.2, 0.7), min_size=1, max_size=3),
                    st.sampled_from(["ellipse", "box", "mohr-coulomb", "drucker-prager", ["air"], ["soil", "x"]]))


@settings(max_examples=120, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(_PATHS), _VALUES), min_size=1, max_size=3))
def test_random_mutations_of_a_three_layer_scene_load_or_raise_config_error(mutations):
    """Any mutated sheet-pile-air document either loads (and round-trips) or raises ConfigError."""
    d = three_layers()
    for path, value in mutations:
        try:
            _get(d, path[:-1])[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation replaced a table on this path
    try:
        scene = scene_from_dict(copy.deepcopy(d))
    except ConfigError as exc:
        assert str(exc)
        return
    assert load_scene(scene_to_toml(scene), is_text=True) == scene


@pytest.mark.parametrize("name,dx", [("upward-seepage", 0.01), ("darcy-reservoirs", 0.004), ("sheet-pile-air", 0.005)])
def test_blocks_sharing_a_face_on_the_lattice_fill_it_once(name, dx):
    """Blocks of one layer that share a face lying on a lattice point (i + 1/2) dx (upward-seepage's
    water at x = 0.095 m for dx = 1 cm; the lattice box is closed, so both blocks hold that row):
    every point of the layer's union is filled exactly once, the count equals the union's lattice
    points (brute force over the blocks' points), and no two particles of a layer coincide."""
    from warpsph.geometry import lattice

    sc = warpsph.builtin_scene(name)
    sc.solver.dx = dx
    b = builder_from_scene(sc)
    for layer in b._layers:
        x = np.concatenate(b._layers[layer]["x"])[:, :2]
        keys = np.round(x / dx - 0.5).astype(np.int64)
        assert len(np.unique(keys, axis=0)) == len(x), layer  # no doubles
        union = set()
        for blk in sc.block:
            if blk.layer == layer:
                pts = lattice(blk.lo, blk.hi, dx, 2)
                if blk.shape == "ellipse":
                    pts = pts[b._inside(pts, blk.lo, blk.hi, "ellipse")]
                union |= set(map(tuple, np.round(pts[:, :2] / dx - 0.5).astype(np.int64).tolist()))
        carved = [blk for blk in sc.block if blk.carve and blk.layer != layer]
        for blk in carved:  # the other fluid's carve removes this layer's points inside it
            pts = np.array([[(i + 0.5) * dx, (j + 0.5) * dx, 0.0] for i, j in union])
            inside = b._inside(pts, blk.lo, blk.hi, blk.shape)
            union -= {tuple(k) for k, m in zip(np.round(pts[:, :2] / dx - 0.5).astype(np.int64).tolist(), inside) if m}
        if layer != "soil" or not carved:
            assert len(x) == len(union), (layer, len(x), len(union))
