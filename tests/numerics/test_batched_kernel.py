"""Tests of the batched full-model kernel (mcerosion.grain.full_model): the layout with the
lanes on the minor axis, and per-lane scenes.

The kernel (one ``while_loop`` over the batch, ``rodas.integrate_lanes``) must give each lane
the numbers of the ``vmap`` of one lane's loop (``rodas.integrate``): the same steps, accepted
and rejected, the same status, and the same times to rounding. Both run the same operations,
but XLA fuses and vectorises them differently in the two layouts (and for scalar and per-lane
parameters), so the last bits differ: measured at most 1.3e-11 (water, a force 1e-6 above the
threshold, whose rupture time amplifies rounding a million times), 1e-12 on the default scene,
0 under the constant law. ``solve_full`` takes either one scene for every lane
(``system.params``) or one scene per lane (``params``, a ``ReducedParams`` of arrays); a lane's
result must not depend on which, and lanes of two scenes mixed in one call each give their own
scene's rupture time; the per-lane tests run on both kernels, the JAX one and the compiled
CPU kernel (``grain/bridge_kernel.py``, which takes the same steps).
"""

from __future__ import annotations

import numpy as np
import pytest

import mcerosion
from mcerosion.grain import full_model
from mcerosion.grain.bridge_equation import ReducedParams, bridge_system

RATIOS = np.array([1.02, 1.1, 1.5, 3.0, 8.0])
#: How far two layouts' times may differ: rounding, amplified near the threshold (the forces
#: here are at least 2 % above it).
ROUNDING = 1e-11


def forces_of(system, ratios=RATIOS):
    """Reduced forces at ``ratios`` times the threshold."""
    return system.params.phi_threshold * ratios


def per_lane(params: ReducedParams, n: int) -> ReducedParams:
    """``params`` repeated for ``n`` lanes."""
    return ReducedParams(*(np.full(n, float(v)) for v in params))


#: The JAX kernel's runs compile it per solver (about 30 s each with a cold cache): ``slow``.
JAX_SLOW = pytest.param("jax", marks=pytest.mark.slow)


@pytest.mark.parametrize("kernel", [JAX_SLOW, "numba"])
@pytest.mark.parametrize("solver", ["rodas4", "rodas5p"])
def test_per_lane_params_equal_to_the_scene_give_the_same_numbers(solver, kernel):
    system = bridge_system(mcerosion.default_scene())
    phi = forces_of(system)
    t0, s0, n0 = full_model.solve_full(system, phi, 1e-8, np.float64, solver, kernel=kernel)
    t1, s1, n1 = full_model.solve_full(system, phi, 1e-8, np.float64, solver,
                                       params=per_lane(system.params, phi.size), kernel=kernel)
    assert np.all(s0 == 1), s0
    np.testing.assert_allclose(t1, t0, rtol=ROUNDING, atol=0)
    np.testing.assert_array_equal(s1, s0)
    np.testing.assert_array_equal(n1, n0)


@pytest.mark.parametrize("kernel", [JAX_SLOW, "numba"])
def test_two_scenes_mixed_in_one_call_give_their_own_times(kernel):
    scenes = [mcerosion.default_scene(),
              mcerosion.load_scene(overrides={"liquid.name": "water"})]
    systems = [bridge_system(s) for s in scenes]
    assert systems[0].capillary_law == systems[1].capillary_law
    # interleaved, with more lanes than the smallest batch: the sort and the padding must
    # carry each lane's scene along
    ratios = np.linspace(1.02, 6.0, 11)
    phi_each = [forces_of(s, ratios) for s in systems]
    phi = np.empty(2 * ratios.size)
    phi[0::2], phi[1::2] = phi_each
    fields = [np.empty(phi.size) for _ in ReducedParams._fields]
    for k, field in enumerate(fields):
        field[0::2], field[1::2] = systems[0].params[k], systems[1].params[k]
    t, status, _ = full_model.solve_full(systems[0], phi, 1e-8, np.float64, "rodas4",
                                         params=ReducedParams(*fields), kernel=kernel)
    assert np.all(status == 1), status
    for k, system in enumerate(systems):
        # each scene alone: the full-model solve of rupture_time, with the same integrator
        expected, status_k, _ = full_model.solve_full(system, phi_each[k], 1e-8, np.float64,
                                                      "rodas4", kernel=kernel)
        assert np.all(status_k == 1)
        np.testing.assert_allclose(t[k::2] * system.units.time, expected * system.units.time,
                                   rtol=1e-12, atol=0)


@pytest.mark.parametrize("overrides", [{}, {"liquid.name": "water"},
                                       {"model.capillary": "constant"}])
def test_lanes_on_the_minor_axis_give_the_vmap_kernels_numbers(overrides):
    system = bridge_system(mcerosion.load_scene(overrides=overrides))
    phi = forces_of(system, np.array([1.02, 1.1, 1.5, 2.0, 3.0, 5.0, 8.0, 20.0]))
    config = (system.capillary_law, system.viscous_law, "float64", "rodas4")
    args = (np.asarray(phi), system.params, np.asarray(1e-8))
    new = [np.asarray(a) for a in full_model.compiled_full(*config)(*args)]
    old = [np.asarray(a) for a in full_model._compiled_vmap(*config)(*args)]
    assert np.all(old[1] == 1), old[1]
    np.testing.assert_allclose(new[0], old[0], rtol=ROUNDING, atol=0)
    np.testing.assert_array_equal(new[1], old[1])  # status
    np.testing.assert_array_equal(new[2], old[2])  # accepted steps


def test_per_lane_params_must_match_the_forces():
    system = bridge_system(mcerosion.default_scene())
    with pytest.raises(ValueError, match="one value per force"):
        full_model.solve_full(system, forces_of(system), 1e-8, np.float64, "rodas4",
                              params=per_lane(system.params, 3))
