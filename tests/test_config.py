"""Scene configuration (warpsph/config.py, params.py, scenes/): loading, round trips, errors.

References: the built-in scene files; the contract of load_scene (STYLE.md
principle 5): a bad value fails at load time with a ConfigError whose message
names the field's dotted path, the value and the allowed range, and nothing
else ever escapes (no KeyError, TypeError, ValueError ...). Round trip:
load_scene(scene_to_toml(s), is_text=True) == s, field by field (dataclass
equality; floats are written with repr, which round-trips exactly).
"""

import copy
import math

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import warpsph
from warpsph import ConfigError, builtin_names, builtin_scene, load_scene, scene_to_toml
from warpsph.config import Scene, scene_from_dict, tomllib
from warpsph.scenes import builtin_text

BUILTIN = ["air-escape", "air-pocket", "cohesive-block", "column-collapse", "dam-break", "darcy-column", "darcy-reservoirs", "geostatic",
           "hydrostatic", "poiseuille", "rising-bubble", "sheet-pile-3d", "sheet-pile-air", "sheet-pile-dense", "sheet-pile-loose", "sheet-pile-seepage", "still-water",
           "submerged-soil", "upward-seepage"]


def hydrostatic_dict() -> dict:
    return tomllib.loads(builtin_text("hydrostatic"))


def rich_dict() -> dict:
    """hydrostatic + a moving block, a plate and a polyline wall: every table and wall kind."""
    d = hydrostatic_dict()
    d["block"].append({"lo": [0.1, 0.55], "hi": [0.2, 0.6], "velocity": [0.1, 0.0], "pressure": "zero"})
    d["wall"].append({"kind": "plate", "p0": [0.25, 0.1], "p1": [0.25, 0.45], "thickness": 0.01,
                      "slip": "free-slip", "layers": 3})
    d["wall"].append({"kind": "polyline", "points": [[0.0, 0.1], [0.2, 0.0], [0.5, 0.05]],
                      "fluid_side": "left", "velocity": [0.0, 0.0]})
    return d


def dict_3d() -> dict:
    """A small 3-D scene, periodic along z."""
    return {
        "scene": {"name": "box3d", "dim": 3},
        "domain": {"lo": [0.0, 0.0, 0.0], "hi": [0.3, 0.3, 0.3], "periodic": [False, False, True]},
        "solver": {"dx": 0.02, "gravity": [0.0, -9.81, 0.0], "density": "summation", "variable_h": True},
        "water": {"sound_speed": 15.0},
        "block": [{"lo": [0.0, 0.0, 0.0], "hi": [0.3, 0.1, 0.3]}],
        "wall": [{"kind": "box", "lo": [0.0, 0.0, 0.0], "hi": [0.3, 0.3, 0.3], "open": ["y+"]},
                 {"kind": "plate", "p0": [0.15, 0.05, 0.0], "p1": [0.15, 0.25, 0.0], "thickness": 0.02}],
    }


# ---- built-in scenes and round trips -------------------------------------------------------


def test_builtin_names():
    """builtin_names() lists the shipped TOML files, sorted; each scene is named after its file."""
    assert builtin_names() == BUILTIN
    for name in BUILTIN:
        assert builtin_scene(name).scene.name == name


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_loads_and_round_trips(name):
    scene = builtin_scene(name)
    assert isinstance(scene, Scene)
    text = scene_to_toml(scene)
    assert load_scene(text, is_text=True) == scene
    # the writer's comments carry units and ranges (what `warpsph show` users edit)
    assert "[m]" in text and "(> 0.0)" in text


@pytest.mark.parametrize("make", [rich_dict, dict_3d])
def test_round_trip_all_fields(make):
    """Every wall kind, optional vectors, a 3-D scene with variable h and a periodic axis."""
    scene = scene_from_dict(make())
    assert load_scene(scene_to_toml(scene), is_text=True) == scene


def test_load_from_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(builtin_text("poiseuille"), encoding="utf-8")
    assert load_scene(str(path)) == builtin_scene("poiseuille")


def test_defaults_and_conversion():
    """Omitted keys take the dataclass defaults; TOML integers in float fields become floats."""
    d = hydrostatic_dict()
    d["solver"]["dt"] = 0  # an int for a float field
    s = scene_from_dict(d)
    assert s.solver.h_factor == 1.3 and s.solver.cfl == 0.25 and s.water.gamma == 7.0
    assert s.solver.dt == 0.0 and isinstance(s.solver.dt, float)
    assert s.output.frames == 20 and s.output.h5 is True


@pytest.mark.parametrize("text", ["two\nlines", "bell\x07", "del\x7f"])
def test_round_trip_control_characters(text):
    scene = builtin_scene("hydrostatic")
    scene.scene.description = text
    assert load_scene(scene_to_toml(scene), is_text=True) == scene


def test_round_trip_special_strings():
    """Quotes, backslashes, tabs and non-ASCII text survive the writer."""
    scene = builtin_scene("hydrostatic")
    scene.scene.description = 'a "quoted" \\path\\ with\ttab, é, ☃'
    assert load_scene(scene_to_toml(scene), is_text=True) == scene


# ---- bad values ------------------------------------------------------------------------------


def _set(path, value):
    """A mutation setting d[path...] = value (path: tuple of keys / indices)."""
    def mutate(d):
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return mutate


def _pop(path):
    def mutate(d):
        node = d
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
    return mutate


def _plate_without_thickness(d):
    d["wall"].append({"kind": "plate", "p0": [0.2, 0.1], "p1": [0.2, 0.4]})


def _short_periodic(d):
    # support 2h = 2 * 1.3 * 0.025 = 0.065 m; a periodic axis needs >= 2 * 0.065 = 0.13 m
    d["domain"].update(periodic=[True, False], hi=[0.12, 0.75])
    d["block"][0]["hi"] = [0.12, 0.5]
    d["wall"][0].update(hi=[0.12, 0.75])


BAD = [
    # (id, mutation, substrings the message must contain: dotted path, value, allowed range)
    ("dx-negative", _set(("solver", "dx"), -0.01), ["solver.dx", "-0.01", "[m]", "must be > 0.0"]),
    ("dx-zero", _set(("solver", "dx"), 0.0), ["solver.dx", "must be > 0.0"]),
    ("dx-nan", _set(("solver", "dx"), math.nan), ["solver.dx", "nan", "must be finite"]),
    ("dx-inf", _set(("solver", "dx"), math.inf), ["solver.dx", "must be finite"]),
    ("h-factor-high", _set(("solver", "h_factor"), 3.5), ["solver.h_factor", "3.5", "> 0.5 and <= 3.0"]),
    ("h-factor-low", _set(("solver", "h_factor"), 0.5), ["solver.h_factor", "> 0.5 and <= 3.0"]),
    ("cfl-high", _set(("solver", "cfl"), 1.5), ["solver.cfl", "> 0.0 and <= 1.0"]),
    ("gamma-low", _set(("water", "gamma"), 0.5), ["water.gamma", ">= 1.0 and <= 10.0"]),
    ("frames-zero", _set(("output", "frames"), 0), ["output.frames", ">= 1 and <= 100000"]),
    ("dim-4", _set(("scene", "dim"), 4), ["scene.dim", ">= 2 and <= 3"]),
    ("layers-11", _set(("wall", 0, "layers"), 11), ["wall[0].layers", ">= 0 and <= 10"]),
    ("velocity-nan", _set(("block", 0, "velocity"), [0.0, math.nan]), ["block[0].velocity[1]", "finite"]),
    # unknown key in each table
    ("unknown-scene", _set(("scene", "bogus"), 1), ["scene:", "unknown key", "bogus", "allowed: name"]),
    ("unknown-domain", _set(("domain", "bogus"), 1), ["domain:", "bogus", "allowed: lo, hi, periodic"]),
    ("unknown-solver", _set(("solver", "bogus"), 1), ["solver:", "bogus", "allowed: dx"]),
    ("unknown-water", _set(("water", "bogus"), 1), ["water:", "bogus", "allowed: density"]),
    ("unknown-output", _set(("output", "bogus"), 1), ["output:", "bogus", "allowed: frames"]),
    ("unknown-block", _set(("block", 0, "bogus"), 1), ["block[0]:", "bogus", "allowed: lo"]),
    ("unknown-wall", _set(("wall", 0, "bogus"), 1), ["wall[0]:", "bogus", "allowed: kind"]),
    ("unknown-table", _set(("bogus",), {}), ["unknown key", "bogus", "allowed: scene, domain"]),
    ("typo-sound-speed", _set(("water", "soundspeed"), 1.0), ["water:", "soundspeed"]),
    # wrong types
    ("string-for-number", _set(("solver", "dx"), "0.1"), ["solver.dx", "'0.1'", "must be a number"]),
    ("bool-for-number", _set(("water", "sound_speed"), True), ["water.sound_speed", "must be a number"]),
    ("number-for-bool", _set(("solver", "variable_h"), 1), ["solver.variable_h", "must be true or false"]),
    ("number-for-bool-2", _set(("output", "usd"), 0), ["output.usd", "must be true or false"]),
    ("float-for-int", _set(("output", "frames"), 2.5), ["output.frames", "must be an integer"]),
    ("number-for-string", _set(("scene", "name"), 5), ["scene.name", "must be a string"]),
    ("scalar-for-list", _set(("domain", "lo"), 0.0), ["domain.lo", "must be a list"]),
    ("string-for-table", _set(("solver",), "fast"), ["solver", "must be a table"]),
    ("bad-choice", _set(("solver", "density"), "magic"), ["solver.density", "'continuity', 'summation'"]),
    ("bad-diffusion-correction", _set(("water", "diffusion_correction"), "local"),
     ["water.diffusion_correction", "'local'", "'hydrostatic', 'renormalized'"]),
    ("bad-pore-pressure-gradient", _set(("water", "pore_pressure_gradient"), "corrected"),
     ["water.pore_pressure_gradient", "'corrected'", "'symmetric', 'difference'"]),
    ("difference-without-soil", _set(("water", "pore_pressure_gradient"), "difference"),
     ["water.pore_pressure_gradient = 'difference'", "no [soil]", "'symmetric'"]),
    ("consistent-without-soil", _set(("water", "pore_pressure_gradient"), "consistent"),
     ["water.pore_pressure_gradient = 'consistent'", "no [soil]", "'symmetric'"]),
    ("bad-open-side", _set(("wall", 0, "open"), ["top"]), ["wall[0].open", "x-, x+, y-, y+, z-, z+"]),
    # vectors against dim
    ("gravity-3-in-2d", _set(("solver", "gravity"), [0.0, -9.81, 0.0]),
     ["solver.gravity", "must have 2 entries", "scene.dim = 2"]),
    ("block-lo-3-in-2d", _set(("block", 0, "lo"), [0.0, 0.0, 0.0]), ["block[0].lo", "must have 2 entries"]),
    ("periodic-3-in-2d", _set(("domain", "periodic"), [False, False, False]), ["domain.periodic", "2 entries"]),
    ("domain-lo-1", _set(("domain", "lo"), [0.0]), ["domain.lo", "must have 2 or 3 entries"]),
    ("dim-3-vectors-2", _set(("scene", "dim"), 3), ["must have 3 entries", "scene.dim = 3"]),
    # geometry
    ("block-outside", _set(("block", 0, "hi"), [0.6, 0.5]), ["block[0]", "must lie inside the domain"]),
    ("block-below", _set(("block", 0, "lo"), [0.0, -0.1]), ["block[0]", "must lie inside the domain"]),
    ("block-lo-eq-hi", _set(("block", 0, "lo"), [0.5, 0.0]), ["block[0].hi[0] = 0.5", "must be > block[0].lo[0]"]),
    ("block-lo-gt-hi", _set(("block", 0, "lo"), [0.0, 0.6]), ["block[0].hi[1] = 0.5", "must be > block[0].lo[1]"]),
    ("domain-lo-gt-hi", _set(("domain", "lo"), [0.0, 1.0]), ["domain.hi[1]", "must be > domain.lo[1]"]),
    ("wall-kind", _set(("wall", 0, "kind"), "circle"), ["wall[0].kind", "'circle'", "'box', 'polyline', 'plate'"]),
    ("plate-no-thickness", _plate_without_thickness, ["wall[1].thickness", "must be > 0"]),
    ("box-no-lo", _pop(("wall", 0, "lo")), ["wall[0].lo", "required for kind = 'box'"]),
    ("short-periodic", _short_periodic, ["domain", "periodic axis x", "at least twice the search radius, 0.13 m"]),
    ("no-water-table", _pop(("water",)), ["block[0].layer", "no [water] table"]),
    ("no-blocks", _set(("block",), []), ["block", "no particle blocks"]),
    # required keys
    ("missing-dx", _pop(("solver", "dx")), ["solver.dx", "required key is missing"]),
    ("missing-sound-speed", _pop(("water", "sound_speed")), ["water.sound_speed", "required key is missing"]),
    ("missing-domain-hi", _pop(("domain", "hi")), ["domain.hi", "required key is missing"]),
    ("missing-wall-kind", _pop(("wall", 0, "kind")), ["wall[0].kind", "required key is missing"]),
    ("missing-solver", _pop(("solver",)), ["solver", "required key is missing"]),
]


@pytest.mark.parametrize("mutate,needles", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_value_names_field(mutate, needles):
    d = hydrostatic_dict()
    mutate(d)
    with pytest.raises(ConfigError) as err:
        scene_from_dict(d)
    msg = str(err.value)
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


def test_bad_value_from_toml_text():
    """The same errors come through load_scene on TOML text (wrong type written in the file)."""
    text = builtin_text("hydrostatic").replace("dx = 0.025", 'dx = "fine"')
    with pytest.raises(ConfigError, match=r"solver\.dx = 'fine' \[m\]: must be a number"):
        load_scene(text, is_text=True)


@pytest.mark.parametrize("text", ["[solver\ndx = 1", "[scene]\nname = ", "a = 1\na = 2", "x = [1, 2"])
def test_invalid_toml(text):
    """Syntax errors become ConfigError with tomllib's reason and where it is."""
    with pytest.raises(ConfigError, match=r"not valid TOML: .+\(at (line \d+, column \d+|end of document)\)"):
        load_scene(text, is_text=True)


def test_polyline_only_in_2d():
    d = dict_3d()
    d["wall"].append({"kind": "polyline", "points": [[0.0, 0.1], [0.2, 0.0]]})
    with pytest.raises(ConfigError, match=r"wall\[2\]\.kind = 'polyline': only in 2-D"):
        scene_from_dict(d)


def test_plate_end_points_of_different_length():
    d = hydrostatic_dict()
    d["wall"].append({"kind": "plate", "p0": [0.2, 0.1], "p1": [0.2, 0.4, 0.0], "thickness": 0.01})
    with pytest.raises(ConfigError, match=r"wall\[1\]\.p1"):
        scene_from_dict(d)


# ---- property test: random mutations load or fail cleanly -------------------------------------

_BASE = rich_dict()


def _paths(node, prefix=()):
    """Every key / index path in a nested dict-list document."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for key, value in items:
        out.append(prefix + (key,))
        if isinstance(value, (dict, list)):
            out.extend(_paths(value, prefix + (key,)))
    return out


PATHS = _paths(_BASE)

# TOML-representable scalars: 64-bit ints, any float (nan and inf are TOML floats), printable
# strings (control characters: see test_round_trip_control_characters), booleans; plus values
# near the valid ones so that mutations reach the deeper checks.
_TEXT = st.text(alphabet=st.characters(blacklist_categories=("Cc", "Cs")), max_size=8)
_SCALARS = st.one_of(
    st.integers(min_value=-2**63, max_value=2**63 - 1),
    st.integers(min_value=-2, max_value=12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1.0, max_value=2.0),
    _TEXT,
    st.sampled_from(["box", "plate", "polyline", "water", "zero", "summation", "free-slip", "x-", "y+",
                     "right"]),
    st.booleans(),
)
_VALUES = st.recursive(
    _SCALARS,
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.lists(st.floats(-0.5, 1.0), min_size=2, max_size=3),
                               st.dictionaries(_TEXT, children, max_size=3)),
    max_leaves=8,
)


def _get(node, path):
    for key in path:
        node = node[key]
    return node


def _apply(d, path, value, new_key):
    """Set the value at path; if new_key is given, add that key to the table at path instead."""
    if new_key is not None:
        target = _get(d, path)
        if isinstance(target, dict):
            target[new_key] = value
            return
    parent = _get(d, path[:-1])
    parent[path[-1]] = value


def _mismatched_plate(d) -> bool:
    """The case of test_plate_end_points_of_different_length (a known bug), left out here."""
    walls = d.get("wall")
    if not isinstance(walls, list):
        return False
    for w in walls:
        if isinstance(w, dict) and isinstance(w.get("p0"), list) and isinstance(w.get("p1"), list):
            if len(w["p0"]) != len(w["p1"]):
                return True
    return False


def _like(original):
    """Values of the original's type and shape (mostly valid), so that mutations also load."""
    if isinstance(original, bool):
        return st.booleans()
    if isinstance(original, int):
        return st.integers(min_value=0, max_value=30)
    if isinstance(original, float):
        return st.one_of(st.floats(min_value=-0.1, max_value=3.0), st.sampled_from([original, 0.0, 1e-3]))
    if isinstance(original, str):
        return st.one_of(st.sampled_from(["box", "plate", "water", "zero", "summation", "free-slip", "right"]),
                         _TEXT)
    if isinstance(original, list) and original and all(isinstance(v, (int, float)) for v in original):
        n = len(original)
        return st.lists(st.floats(min_value=-0.2, max_value=1.0), min_size=n, max_size=n)
    return _VALUES


@st.composite
def _mutation(draw):
    path = draw(st.sampled_from(PATHS))
    value = draw(st.one_of(_VALUES, _like(_get(_BASE, path))))
    new_key = draw(st.one_of(st.none(), st.none(), _TEXT))
    delete = draw(st.integers(0, 5)) == 0
    return path, value, new_key, delete


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_mutation(), min_size=1, max_size=3))
def test_random_mutations_load_or_raise_config_error(mutations):
    """Any mutated document either loads (and then round-trips) or raises ConfigError."""
    d = copy.deepcopy(_BASE)
    for path, value, new_key, delete in mutations:
        try:
            _get(d, path[:-1])[path[-1]]
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced this path
        if delete and isinstance(_get(d, path[:-1]), dict):
            del _get(d, path[:-1])[path[-1]]
        else:
            _apply(d, path, value, new_key)
    assume(not _mismatched_plate(d))
    try:
        scene = scene_from_dict(d)
    except ConfigError as exc:
        assert str(exc)
        return
    assert load_scene(scene_to_toml(scene), is_text=True) == scene


def test_public_api():
    """The names the CLI and users rely on are re-exported by the package."""
    assert warpsph.load_scene is load_scene and warpsph.ConfigError is ConfigError
    assert issubclass(ConfigError, ValueError)


def test_huge_integer_is_a_config_error():
    d = hydrostatic_dict()
    d["solver"]["dx"] = 10**400
    with pytest.raises(ConfigError, match=r"solver\.dx"):
        scene_from_dict(d)


def test_repeated_polyline_vertex():
    d = hydrostatic_dict()
    d["wall"].append({"kind": "polyline", "points": [[0.0, 0.1], [0.0, 0.1], [0.5, 0.05]]})
    with pytest.raises(ConfigError, match=r"points\[1\].*repeats"):
        scene_from_dict(d)


def test_rechecked_names_a_field_set_in_python():
    """Fields set in Python after loading (benchmark overrides) are checked like a scene file's."""
    from warpsph.config import rechecked

    sc = builtin_scene("darcy-reservoirs")
    sc.soil.permeability = -1.0
    with pytest.raises(ConfigError, match=r"soil.permeability = -1.0 .*must be > 0"):
        rechecked(sc)
    sc.soil.permeability = 1e-4
    assert rechecked(sc).soil.permeability == 1e-4
