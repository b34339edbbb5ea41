"""Only what a scene needs (issue 5): a scene builds only the layers it has, and each step
launches only those layers' kernels (a water-only scene no soil, coupling or interface kernel,
a dry soil scene no coupling kernel and no water pass but the shared kick, a coupled scene both,
a water-air scene the interface passes and no soil or coupling kernel).

Kernels are counted by the module that defines them, over one step launched directly.
"""

import collections

import pytest
import warp as wp

import warpsph
from warpsph.simulation import Simulation

# the kick/drift kernels live in kernels_water but serve every layer (they only move particles)
SHARED = {"water_kick_drift", "water_kick"}


def _launches_per_step(scene_name):
    sim = Simulation(warpsph.builtin_scene(scene_name), "cpu", graph=False)
    sim._one_step()  # first step outside the count (nothing lazy inside the step, but be safe)
    count = collections.Counter()
    orig = wp.launch

    def counting(kernel, *args, **kwargs):
        count[(kernel.module.name.rsplit(".", 1)[-1], kernel.key)] += 1
        return orig(kernel, *args, **kwargs)

    wp.launch = counting
    try:
        sim._one_step()
    finally:
        wp.launch = orig
    return sim, count


@pytest.mark.parametrize("scene, layers, modules", [
    ("dam-break", {"water"}, {"kernels_water", "kernels_common"}),
    ("geostatic", {"soil"}, {"kernels_water", "kernels_soil", "kernels_common"}),  # kernels_water: the shared kick
    ("submerged-soil", {"water", "soil"}, {"kernels_water", "kernels_soil", "kernels_coupling", "kernels_common"}),
    ("air-pocket", {"water", "air"}, {"kernels_water", "kernels_interface", "kernels_common"}),
])
def test_a_scene_builds_and_launches_only_its_layers(scene, layers, modules):
    sim, count = _launches_per_step(scene)
    assert set(sim.model.layers) == layers
    assert set(sim.state.layers) == layers
    launched = {mod for mod, _ in count}
    assert launched == modules, (scene, dict(count))
    if "water" not in layers:  # a soil scene runs no water pass, only the shared kick kernels
        assert {k for mod, k in count if mod == "kernels_water"} <= SHARED, dict(count)
    # one launch per pass and layer (6: kick+drift, rate, density, wall ghosts, momentum, kick), one
    # time update, the 5 coupling passes (water and soil), the water's density-gradient pass (the
    # renormalized diffusion correction, its default with soil) and the 2 pore-water shifting passes
    # (shift, apply: on by default with soil and no air), or the 4 interface passes (water and
    # air: rate and force, each way): the step's launch count is fixed by its layers
    extra = {frozenset({"water", "soil"}): 8, frozenset({"water", "air"}): 4}.get(frozenset(layers), 0)
    expected = 6 * len(layers) + 1 + extra
    assert sum(count.values()) == expected, dict(count)


def test_three_layers_launch_each_coupling_once_per_fluid():
    """air-escape (water and air in rigid soil): the 6 passes of each fluid, the time update, the
    water's density-gradient pass, the rigid soil's 3 coupling passes once per pore fluid (wall and
    fluid porosity, the fluid's drag; a rigid skeleton has no stress, momentum or kick pass, and takes
    no drag or buoyancy) and the 4 interface passes: 12 + 1 + 1 + 6 + 4 = 24 launches (no pore-water
    shifting: off by default where air shares the pores)."""
    sim, count = _launches_per_step("air-escape")
    assert set(sim.state.layers) == {"water", "air", "soil"}
    assert {mod for mod, _ in count} == {"kernels_water", "kernels_coupling", "kernels_interface", "kernels_common"}
    assert count[("kernels_coupling", "water_drag")] == 2 and count[("kernels_interface", "interface_force")] == 2
    assert ("kernels_coupling", "pore_water_shift") not in count
    assert sum(count.values()) == 24, dict(count)


@pytest.mark.parametrize("scene, kernel", [
    ("sheet-pile-loose", "soil_momentum_plain"),  # stress_diffusion = 0: the variant without its sums
    ("column-collapse", "soil_momentum"),  # stress_diffusion = 0.1
])
def test_soil_momentum_variant_follows_stress_diffusion(scene, kernel):
    _, count = _launches_per_step(scene)
    momentum = {k for mod, k in count if mod == "kernels_soil" and k.startswith("soil_momentum")}
    assert momentum == {kernel}, dict(count)
