"""The lines of the compiled time-domain kernel's multi-bridge lanes
(:mod:`mcerosion.grain.neighbour_lanes`, neighbours of drawn sizes) against the JAX kernel's
lane (:func:`mcerosion.grain.pivot_kernel.bridge_terms`, the right-hand side of
:func:`~mcerosion.grain.pivot_kernel.integrate_segment`) and autodiff: the right-hand side,
the hand-written Jacobian, the first step and scales and the error norm, for every law pair,
every count of broken bridges and states from contact to the next rupture level; and the same
lines with lever arms (``levers=True``) against the rolling grain's lanes of
:mod:`mcerosion.surface.pivot_sites` (its roll and its pull-off). Plain Python (``exp`` and
``log`` from math): nothing is compiled."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mcerosion
from mcerosion.grain import neighbour_lanes
from mcerosion.grain.bridge_equation import reduced_params, weighted_error
from mcerosion.grain.pivot_kernel import bridge_terms
from mcerosion.surface import neighbour_sites, pivot_sites

LAWS = [(c, v) for c in neighbour_lanes.CAPILLARY_LAWS for v in neighbour_lanes.VISCOUS_LAWS]
RANDOM = {"aggregate.size_distribution": "uniform", "aggregate.size_min": 200e-6,
          "aggregate.size_max": 400e-6, "aggregate.neighbours": "random"}
_TINY = math.sqrt(np.finfo(np.float64).tiny)


def _evaluate(lines, values):
    scope = {"math": math, "exp": math.exp, "log": math.log, **values}
    exec("\n".join(lines), scope)
    return scope


def _grains(capillary, viscous):
    """Three grains of one site's neighbour block, each as (the kernel's rows by name, the
    JAX kernel's lane)."""
    scene = mcerosion.load_scene(overrides={**RANDOM, "model.capillary": capillary,
                                            "model.viscous": viscous})
    base = jax.random.key(5)
    block = neighbour_sites.neighbour_block(
        scene, jax.random.fold_in(base, 2), neighbour_sites.neighbour_stream_key(base),
        np.arange(4, dtype=np.uint32), np.zeros(4, np.uint32), 8)
    p = reduced_params(scene)[0]
    bridges = {k: np.asarray(v) for k, v in block.bridges.items()}
    slots = bridges["zr"].shape[-1]
    rows = neighbour_lanes.grain_rows(capillary, viscous, slots)
    coef = neighbour_lanes.coefficients(bridges, np.asarray(block.mu), float(p.x0),
                                        float(p.contact_angle), capillary, viscous)
    site = jax.tree.map(lambda a: a[0], block)
    out = []
    for col in range(3):
        values = {name: float(coef[k, 0, col]) for k, name in enumerate(rows)}
        out.append((values, neighbour_sites.lane_of(site, col, p, jnp.float64)))
    return slots, out


def _pivot_grains(capillary, viscous, pulling):
    """Three rolling grains of one site's pocket block, their roll or their pull-off lanes,
    each as (the kernel's rows by name, the JAX kernel's lane)."""
    scene = mcerosion.load_scene(overrides={"model.extraction": "pivot",
                                            "model.capillary": capillary,
                                            "model.viscous": viscous})
    key = pivot_sites.pocket_stream_key(jax.random.key(7))
    block = pivot_sites.pivot_block(scene, key, np.arange(2, dtype=np.uint32),
                                    np.zeros(2, np.uint32), 8)
    p = reduced_params(scene)[0]
    fields = block.pull if pulling else block.roll
    bridges = {k: np.asarray(v) for k, v in fields.items()}
    slots = bridges["zr"].shape[-1]
    rows = neighbour_lanes.grain_rows(capillary, viscous, slots, levers=True)
    coef = neighbour_lanes.coefficients(
        bridges, np.asarray(block.mu_pull if pulling else block.mu_roll), float(p.x0),
        float(p.contact_angle), capillary, viscous, levers=True)
    site = jax.tree.map(lambda a: a[0], block)
    out = []
    for col in range(8):
        if not np.isfinite(bridges["zr"][0, col, 0]):
            continue  # no bridge in this stage
        values = {name: float(coef[k, 0, col]) for k, name in enumerate(rows)}
        out.append((values, pivot_sites.lane_of(site, col, pulling, p, jnp.float64)))
    return slots, out[:3]


@pytest.mark.parametrize(("capillary", "viscous"), LAWS)
def test_lines_are_the_multi_bridge_equation(capillary, viscous):
    slots, grains = _grains(capillary, viscous)
    _check_lines(neighbour_lanes.lane_system(capillary, viscous, slots), slots, grains,
                 capillary, viscous)


@pytest.mark.parametrize("pulling", [False, True], ids=["roll", "pull-off"])
@pytest.mark.parametrize(("capillary", "viscous"), LAWS)
def test_lines_with_lever_arms_are_the_rolling_grains_equation(capillary, viscous, pulling):
    slots, grains = _pivot_grains(capillary, viscous, pulling)
    assert grains
    if not pulling:  # lever arms other than the reference bridge's
        lam = [v for values, _ in grains for k, v in values.items() if k.startswith("lam")]
        assert any(0.0 < v < 1.0 for v in lam)
    _check_lines(neighbour_lanes.lane_system(capillary, viscous, slots, levers=True), slots,
                 grains, capillary, viscous)


def _check_lines(system, slots, grains, capillary, viscous):
    """The lines of ``system`` against ``bridge_terms`` and autodiff on each grain, for each
    count of broken bridges."""
    for values, lane in grains:
        zr = [values[f"zr{k}"] for k in range(slots)]
        for broken in range(slots):
            if not math.isfinite(zr[broken]):
                continue
            intact = jnp.arange(slots) >= broken
            upper = zr[broken]
            on = {f"on{k}": 1.0 if k >= broken else 0.0 for k in range(slots)}
            threshold = float(bridge_terms(jnp.zeros(()), lane, capillary, viscous,
                                           jnp.ones(slots, bool))[0])
            assert values["threshold"] == pytest.approx(threshold, rel=1e-13)
            phi = 1.5 * threshold

            def rhs(v, phi=phi, intact=intact):
                static, visc, x = bridge_terms(v[0], lane, capillary, viscous, intact)
                return jnp.stack([v[1], (phi - static - visc * v[1]) / (lane["mu"] * x)
                                  - v[1] * v[1]])

            scope = {**values, **on, "upper": upper, "phi": phi}
            for z, w in ((0.0, 0.0), (0.4 * upper, 2.0), (upper, -0.7)):
                got = _evaluate(system.linearisation("z", "w"), {**scope, "z": z, "w": w})
                u = jnp.array([z, w])
                want_f, want_j = np.asarray(rhs(u)), np.asarray(jax.jacfwd(rhs)(u))
                np.testing.assert_allclose([got["du0"], got["du1"]], want_f, rtol=1e-12,
                                           atol=1e-14 * np.abs(want_f).max())
                np.testing.assert_allclose(
                    [[got["j00"], got["j01"]], [got["j10"], got["j11"]]], want_j, rtol=1e-11,
                    atol=1e-12 * np.abs(want_j).max())
            # the first step and scales of integrate_segment, from a state off contact
            z0 = 0.3 * upper
            start = _evaluate(system.start("z", "w"), {**scope, "z": z0, "w": 0.0})
            static0, _, x0 = bridge_terms(jnp.asarray(z0), lane, capillary, viscous, intact)
            nu = float(jnp.sum(jnp.where(intact, lane["vis"] * lane["lam"] ** 2, 0.0)))
            mu = float(lane["mu"])
            net = max(abs(phi - float(static0)), _TINY)
            tm = nu * max(upper, 1.0) / net + math.sqrt(2.0 * mu / net)
            h0 = 1e-2 * min(mu * float(x0) / max(nu, _TINY),
                            math.sqrt(2.0 * mu * float(x0) / net), tm)
            slope = float(jax.grad(lambda z: bridge_terms(z, lane, capillary, viscous,
                                                          intact)[0])(jnp.asarray(z0)))
            floor = max(min(net / max(abs(slope), _TINY), 1.0), upper * 1e-12)
            assert start["tm"] == pytest.approx(tm, rel=1e-12)
            assert start["h0"] == pytest.approx(h0, rel=1e-12)
            assert start["floor"] == pytest.approx(floor, rel=1e-12)
            # the error norm (its viscous rate at the smaller gap)
            for a, b, e in (((0.0, 0.0), (1e-3, 0.2), (1e-9, 1e-7)),
                            ((1.0, 0.5), (2.1, 0.6), (1e-7, -1e-6))):
                got = _evaluate(system.norm("z", "w", "v0", "v1", "e0", "e1"),
                                {**scope, "tm": tm, "floor": floor, "rtol": 1e-6, "z": a[0],
                                 "w": a[1], "v0": b[0], "v1": b[1], "e0": e[0], "e1": e[1]})
                _, visc, x = bridge_terms(jnp.asarray(min(a[0], b[0])), lane, capillary,
                                          viscous, intact)
                persist = 1.0 / (1.0 / tm + float(visc) / (mu * float(x)))
                want = float(weighted_error(jnp.array(a), jnp.array(b), jnp.array(e), persist,
                                            floor, 1e-6, None))
                assert got["en"] == pytest.approx(want, rel=1e-12)
