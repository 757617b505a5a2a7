"""The paper's figures redrawn by the model (mcerosion.studies.paper_figures), on small sizes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mcerosion.simulation.analytic import integral_I
from mcerosion.studies import paper_figures as figures

TINY = {"points": 3, "mc_every": 3, "grains": 1024, "seed": 0}
PNGS = ("fig_surface_tension.png", "fig_viscosity.png", "fig_liquid_content.png",
        "fig_flow_grains.png", "fig_rescaled.png", "fig_master.png")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    mp = pytest.MonkeyPatch()
    mp.setitem(figures.SIZES, True, TINY)
    try:
        rc = figures.main_figures(str(out), True)
    finally:
        mp.undo()
    doc = json.loads((out / "figures.json").read_text(),
                     parse_constant=lambda c: pytest.fail(f"non-finite {c} in figures.json"))
    return rc, out, doc


def test_writes_figures_and_json(result):
    rc, out, doc = result
    assert rc == 0
    assert set(doc["figures"]) == set(PNGS)
    for name in PNGS:
        assert (out / name).stat().st_size > 1000
    assert set(doc["data"]) == {"surface_tension", "viscosity", "liquid_content",
                                "flow_density", "flow_diameter", "liquids"}
    assert not list(out.glob(".*"))


def test_plotted_numbers_are_finite_and_positive(result):
    doc = result[2]
    n_mc = 0
    for fams in doc["data"].values():
        for fam in fams.values():
            for p in fam["points"]:
                for key in ("E_summed", "E_exact", "rescaled_summed", "master_cap_summed",
                            "master_th_exact", "x_cap"):
                    assert p[key] is not None and math.isfinite(p[key]) and p[key] > 0, key
                if "E_mc" in p:
                    n_mc += 1
                    lo, hi = p["E_mc_ci"]
                    assert lo < p["E_mc"] < hi
    assert n_mc >= 8  # Monte Carlo points beside the curves in every figure


def test_master_curve_is_eq_11(result):
    """With the summed time the rescaled rate is e^(-x) I(F0/F_cap, (a/b) sqrt(F0))."""
    import mcerosion

    doc = result[2]
    p = doc["data"]["viscosity"]["glass-200-400"]["points"][1]
    scene = mcerosion.load_scene(overrides={"liquid.viscosity": p["viscosity"]})
    d = scene.derived
    i = integral_I(d.force_scale / d.capillary_force,
                   d.inertial_coefficient / d.viscous_rupture_coefficient
                   * math.sqrt(d.force_scale))
    assert p["master_cap_summed"] == pytest.approx(math.exp(-p["x_cap"]) * i, rel=1e-10)
    # E falls with viscosity; the summed E_s roughly as 1/eta at high viscosity
    e = np.array([q["E_summed"] for q in doc["data"]["viscosity"]["glass-200-400"]["points"]])
    assert np.all(np.diff(e) < 0)
