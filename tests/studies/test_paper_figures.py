"""The paper's figures redrawn by the model (mcerosion.studies.paper_figures), on small sizes.

The tests that read the figures drawn on tiny sizes (``result``: about 30 s) are ``slow``; the
default run keeps the design and the arguments. The module runs on one worker
(``xdist_group``), so the figures are drawn once."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mcerosion.studies import paper_figures as figures
from mcerosion.surface.analytic import integral_I

pytestmark = pytest.mark.xdist_group("paper-figures")

TINY = {"points": 3, "mc_every": 3, "grains": 1024, "seed": 0, "features_grains": 512,
        "features_fit_model": "summed"}
PNGS = ("fig_surface_tension.png", "fig_viscosity.png", "fig_liquid_content.png",
        "fig_flow_grains.png", "fig_rescaled.png", "fig_master.png", "features.png")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    mp = pytest.MonkeyPatch()
    mp.setitem(figures.SIZES, True, TINY)
    try:
        rc = figures.main_figures(str(out), True, executor="local", scheduler=None,
                                  workers=None)
    finally:
        mp.undo()
    doc = json.loads((out / "figures.json").read_text(),
                     parse_constant=lambda c: pytest.fail(f"non-finite {c} in figures.json"))
    return rc, out, doc


@pytest.mark.slow  # the figures on tiny sizes: about 30 s
def test_writes_figures_and_json(result):
    rc, out, doc = result
    assert rc == 0
    assert set(doc["figures"]) == set(PNGS)
    for name in PNGS:
        assert (out / name).stat().st_size > 1000
    assert set(doc["data"]) == {"surface_tension", "viscosity", "liquid_content",
                                "flow_density", "flow_diameter", "liquids"}
    rows = doc["features"]["rows"]
    assert rows[0]["mean_force_ratio"] == 1.0 and len(rows) >= 5
    assert not list(out.glob(".*"))


@pytest.mark.slow  # the figures on tiny sizes: about 30 s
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


@pytest.mark.slow  # the figures on tiny sizes: about 30 s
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


# -- the scenes run through the sweep engine ----------------------------------------------------

POINT_KEYS = {"viscosity", "surface_tension", "gamma_cos_theta", "liquid_content",
              "rupture_distance_ratio", "flow_grain_density", "flow_grain_diameter",
              "capillary_force", "threshold_force", "mean_force", "force_scale", "shields",
              "stokes", "x_cap", "x_threshold", "E_summed", "E_exact", "rescaled_summed",
              "rescaled_exact", "master_cap_summed", "master_cap_exact", "master_th_exact"}
MC_KEYS = {"E_mc", "E_mc_ci", "E_mc_grains", "rescaled_mc", "rescaled_mc_ci", "master_cap_mc",
           "master_cap_mc_ci", "master_th_mc", "master_th_mc_ci"}
FAMILIES = {"surface_tension": {"eta10", "eta20"},
            "viscosity": {"glass-200-400", "glass-800-1000"},
            "liquid_content": {"silicone-v100", "water-ethylene-glycol-low"},
            "flow_density": {"v100-500um"}, "flow_diameter": {"v10", "v100", "v1000"},
            "liquids": {"table-ii"}}


@pytest.mark.slow  # the figures on tiny sizes: about 30 s
def test_engine_output_keeps_the_structure(result):
    """compute_figures(executor="local") (through main_figures): the nested output as before."""
    from mcerosion.physics.presets import LIQUIDS

    data = result[2]["data"]
    assert {k: set(v) for k, v in data.items()} == FAMILIES
    for name, fams in data.items():
        for fam in fams.values():
            assert set(fam) == {"label", "parameter", "fixed", "values", "points"}
            assert len(fam["points"]) == len(fam["values"])
            if name == "liquids":
                assert fam["values"] == list(LIQUIDS)
                mc = [i for i in range(len(LIQUIDS)) if i % 3 == 1]
            else:
                assert len(fam["values"]) == TINY["points"]
                mc = list(range(TINY["mc_every"] // 2, TINY["points"], TINY["mc_every"]))
            for i, p in enumerate(fam["points"]):
                assert set(p) == (POINT_KEYS | MC_KEYS if i in mc else POINT_KEYS), (name, i)
                if i in mc:
                    assert p["E_mc_grains"] == TINY["grains"]


@pytest.mark.slow  # the figures on tiny sizes: about 30 s
def test_figure_points_are_the_engine_of_the_direct_computation(result):
    """One Monte Carlo point and one curve point: the direct calls give the same numbers."""
    import mcerosion
    from mcerosion.studies.paper_figures import compute

    data = result[2]["data"]
    families = compute.figure_families(True, TINY)
    design = compute.figures_design(families, TINY, mcerosion.default_scene())
    by_overrides = {json.dumps(p.scene_overrides, sort_keys=True): p for p in design.points}
    fam = data["viscosity"]["glass-200-400"]
    mc_i = TINY["mc_every"] // 2
    for i, p in enumerate(fam["points"]):
        over = {"flow.material": "glass-200-400", "liquid.viscosity": fam["values"][i]}
        point = by_overrides[json.dumps(over, sort_keys=True)]
        assert point.run["mode"] == ("quasi-static" if i == mc_i else "analytic")
        scene = mcerosion.default_scene().replace(over)  # built without the engine
        assert point.scene == scene
        e_s = mcerosion.analytic_erosion_rate(scene, rupture="summed")
        assert p["E_summed"] == pytest.approx(e_s, rel=1e-12)
        assert p["E_exact"] == pytest.approx(
            mcerosion.analytic_erosion_rate(scene, rupture="exact"), rel=1e-12)
        if i == mc_i:
            direct = mcerosion.erosion_rate_quasi_static(scene, grains=TINY["grains"],
                                                         seed=point.seed)
            assert p["E_mc"] == direct.erosion_rate
            assert p["E_mc_ci"] == list(direct.erosion_rate_ci)


def test_design_runs_each_scene_once():
    """Families sharing a scene share one point: Monte Carlo where any of them wants it."""
    from mcerosion.studies.paper_figures import compute

    fams = {"a": {"x": {"points": [{"overrides": {"liquid.viscosity": 0.1}, "mc": False},
                                   {"overrides": {"liquid.viscosity": 0.2}, "mc": False}]}},
            "b": {"y": {"points": [{"overrides": {"liquid.viscosity": 0.1}, "mc": True}]}}}
    design = compute.figures_design(fams, {"grains": 64, "seed": 0})
    assert design.size == 2
    modes = {p.overrides["liquid.viscosity"]: p.run for p in design.points}
    assert modes[0.1] == {"mode": "quasi-static", "grains": 64, "sampling": "tail",
                          "batch_size": 4096}
    assert modes[0.2] == {"mode": "analytic"}
    full = compute.figures_design(compute.figure_families(True, TINY), TINY)
    keys = [json.dumps(p.scene_overrides, sort_keys=True) for p in full.points]
    assert len(keys) == len(set(keys))


def test_main_figures_takes_the_executor_arguments(tmp_path, monkeypatch):
    from mcerosion.studies.paper_figures import run as run_module

    seen = {}

    class Stop(Exception):
        pass

    def stub(out, quick, **kw):
        seen.update(kw)
        raise Stop

    monkeypatch.setattr(run_module, "run_figures", stub)
    with pytest.raises(Stop):
        figures.main_figures(str(tmp_path), True, "dask", "tcp://127.0.0.1:8786", None)
    assert seen == {"executor": "dask", "scheduler": "tcp://127.0.0.1:8786", "workers": None}
    with pytest.raises(Stop):
        figures.main_figures(str(tmp_path), True, executor="local", workers=2)
    assert seen == {"executor": "local", "scheduler": None, "workers": 2}
    # run_figures hands them to compute_figures, and refuses bad ones before any work
    calls = []

    def compute_stub(quick, sizes, **kw):
        calls.append(kw)
        raise Stop

    monkeypatch.setattr(run_module, "compute_figures", compute_stub)
    with pytest.raises(Stop):
        figures.run_figures(tmp_path / "a", True, TINY, executor="dask", scheduler="tcp://x:1")
    assert calls == [{"executor": "dask", "scheduler": "tcp://x:1", "workers": None}]
    with pytest.raises(ValueError, match="scheduler"):
        figures.run_figures(tmp_path / "b", True, TINY, scheduler="tcp://x:1")
    assert not (tmp_path / "b").exists()
