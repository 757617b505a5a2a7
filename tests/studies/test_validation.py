"""The validation report (mcerosion.studies.validation), on reduced sizes.

The tests that read the report written on tiny sizes (``report``: about 60 s of Monte Carlo and
time-domain runs) are ``slow``; the default run keeps the engine's parts (the rupture map, the
decomposition and time-domain rows against their direct computation, the formats, the
arguments). The module runs on one worker (``xdist_group``), so the report is written once."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from mcerosion.studies import validation
from mcerosion.studies.validation import features as features_module
from mcerosion.studies.validation import report as report_module

pytestmark = pytest.mark.xdist_group("validation-report")

TINY = {
    "map_viscosities": 3, "map_forces": 4,
    "range_viscosities": (1e-3, 1.0), "range_surface_tensions": (0.020,),
    "range_liquid_contents": (0.003,), "range_flows": ((2500.0, 3e-4),), "range_forces": 3,
    "mc_liquids": ("silicone-v100",), "mc_grains": 2048,
    "td_correlation_times": (1e-2, 1.0), "td_period": 2.0, "td_revolutions": 1,
    "td_min_sites": 8, "td_max_sites": 16, "td_segment_budget": 400, "td_qs_grains": 2048,
    "premise_viscosities": (0.1, 10.0), "premise_correlation_times": (1.0,),
    "premise_fluctuation_force": 0.5, "premise_viscous_from": 0.1, "premise_revolutions": 1,
    "premise_min_sites": 4, "premise_max_sites": 8, "premise_work_budget": 200,
    "premise_rupture_weight": 5.0, "premise_batch_size": 4, "premise_qs_grains": 1024,
    "absolute_lifetimes": (180.0,), "absolute_roughness": (1e-7, 1e-6),
    "absolute_arcs": (math.pi / 2, math.pi),
    "features_grains": 1024, "features_fit_model": "summed",
    "seed": 0,
}

EXPECTED_CHECKS = {
    "t_inert at f = 2 F_cap (the paper's liquids)": True,
    "t_visc at f = 2 F_cap, silicone oil V10": True,
    "t_visc at f = 2 F_cap, silicone oil V10000": True,
    "granular Bond number Bo_g = 2 pi gamma r / (m g)": True,
    "capillary length of water": True,
    "drainage time at eta = 10 mPa s": False,
    "Shields number Theta = F / (2 pi gamma r cos theta), dimensional F": True,
    "Stokes number St = m v / (eta d^2), v = sqrt(g d)": True,
    "capillary number Ca = eta v / gamma, v = sqrt(g d)": False,
    "s_c/r at W = 0.3 %, theta = 0": True,
    "summed rupture time overestimate at f = 2 F_cap, V100": True,
    "summed rupture time overestimate at f = 2 F_cap, V10": True,
    "summed rupture time overestimate at f = 2 F_cap, V10000": True,
    # not reproduced: the stated 5 % for water (explained), and the 8-30 of the project's earlier
    # notes (explained too); both carry the same status
    "summed rupture time overestimate at f = 2 F_cap, water (preset: 72 mN/m, 32 deg)": False,
    "constant-law over Willett-simple rupture time at f = 1.01 F_cap": False,
}

STATUSES = {"reproduced", "not reproduced"}


def _no_nonfinite(text: str):
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"non-finite {c} in JSON"))


FIGURES: list[dict] = []  # filled by the report fixture: what each figure drew


def _inspect_figure(fig, name: str) -> dict:
    """What the figure tests look at, read from the drawn figure before it is closed."""
    import matplotlib.text

    fig.canvas.draw()
    texts = [t for t in fig.findobj(matplotlib.text.Text)
             if t.get_visible() and t.get_text().strip()]
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    labels = [t.get_text() for leg in legends for t in leg.get_texts()]
    covered = []  # data points under an in-axes legend
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        box = leg.get_window_extent()
        for line in ax.lines:
            if line.get_transform() != ax.transData:
                continue  # axhline, axvline: not data
            xy = ax.transData.transform(line.get_xydata())
            covered += [tuple(p) for p in xy if box.contains(*p)]
    overlapping = [leg for leg in fig.legends for ax in fig.axes
                   if leg.get_window_extent().overlaps(ax.get_window_extent())]
    scales = []  # per colour bar: does it cover the data, or mark what lies beyond?
    for ax in fig.axes:
        if not hasattr(ax, "_colorbar"):
            continue
        cb = ax._colorbar
        data = np.ma.masked_invalid(cb.mappable.get_array()).compressed()
        lo, hi = cb.mappable.norm.vmin, cb.mappable.norm.vmax
        below = bool(np.any(data <= lo)) and data.min() < hi  # clipped or beyond, at the bottom
        above = bool(np.any(data >= hi)) and data.max() > lo
        scales.append({"extend": cb.extend, "below": below, "above": above})
    return {"name": name, "font_sizes": [t.get_fontsize() for t in texts],
            "texts": [t.get_text() for t in texts], "legend_labels": labels,
            "covered_points": covered, "overlapping_legends": len(overlapping),
            "colour_scales": scales}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    mp = pytest.MonkeyPatch()
    mp.setitem(validation.SIZES, True, TINY)  # main_validate(quick=True) on tiny sizes
    close = report_module.close_figure
    FIGURES.clear()

    def inspect_and_close(fig, folder, name):
        FIGURES.append(_inspect_figure(fig, name))
        return close(fig, folder, name)

    mp.setattr(report_module, "close_figure", inspect_and_close)
    try:
        rc = validation.main_validate(str(out), True, executor="local", scheduler=None,
                                      workers=None)
    finally:
        mp.undo()
    return rc, out


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_writes_report_json_and_figures(report):
    rc, out = report
    assert rc == 0
    doc = _no_nonfinite((out / "validation.json").read_text())
    assert doc["sizes"]["map_forces"] == 4
    for name in ("rupture_error_map.png", "erosion_ratio_ranges.png", "mc_decomposition.png",
                 "timedomain_ratio.png", "premise_map.png", "absolute_rate.png",
                 "features.png"):
        assert name in doc["figures"] and (out / name).stat().st_size > 1000
    text = (out / "report.md").read_text()
    for heading in ("## 1.", "## 2.", "## 3.", "## 4.", "## 5.", "## 6.", "## 7."):
        assert heading in text
    assert not list(out.glob(".*"))  # no temporary files left


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_values_are_finite(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    for m in doc["rupture_map"]:
        # both times at the law's own threshold: finite everywhere (f > F_th)
        for key in ("error", "law_error"):
            assert all(v is not None and math.isfinite(v) for row in m[key] for v in row)
        for key in ("t_exact", "t_summed", "t_exact_law"):
            assert all(t is not None and t > 0 for row in m[key] for t in row)
    for r in doc["monte_carlo"]:
        for key in ("E_summed", "rupture", "capillary", "pitois", "total", "closure"):
            assert math.isfinite(r[key]) and r[key] > 0
        lo, hi = r["total_ci"]
        assert lo < r["total"] < hi
    for r in doc["time_domain"]["rows"]:
        assert math.isfinite(r["ratio"]) and 0.0 <= r["p_slow"] <= 1.0
    for p in doc["erosion_ranges"]["points"]:
        assert math.isfinite(p["summed_over_exact_willett"])


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_pass_fail_table_has_expected_entries(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    checks = {c["check"]: c for c in doc["paper_checks"]}
    for name, passes in EXPECTED_CHECKS.items():
        assert name in checks, name
        c = checks[name]
        assert c["passed"] is passes, (name, c["model"])
        assert c["status"] == ("reproduced" if passes else "not reproduced")
        assert c["tolerance"]
    assert checks["s_c/r at W = 0.3 %, theta = 0"]["model"] == pytest.approx(0.184, abs=1e-3)
    # the drainage time fails with delta = 0.1 um, by two orders of magnitude, and says why
    drain = checks["drainage time at eta = 10 mPa s"]
    assert drain["model"] > 100 * drain["paper"]
    assert drain["explanation"].startswith("explained: ") and "delta" in drain["explanation"]
    table = validation.checks_table(doc["paper_checks"])
    assert "| not reproduced | explained: " in table and "| reproduced | – |" in table
    assert table in (report[1] / "report.md").read_text()


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_one_status_vocabulary_for_every_stated_number(report):
    rc, out = report
    doc = _no_nonfinite((out / "validation.json").read_text())
    checks = doc["paper_checks"]
    assert {c["status"] for c in checks} == STATUSES
    for c in checks:
        assert "expected_to_pass" not in c
        if c["status"] == "reproduced":
            assert c["passed"] and c["explanation"] is None, c["check"]
        else:
            assert not c["passed"], c["check"]
            assert (c["explanation"] == "unexplained"
                    or c["explanation"].startswith("explained: ")), c["check"]
    # the Markdown's status column holds the same two words, whether explained or not
    text = (out / "report.md").read_text()
    part5 = text[text.index("## 5."):text.index("## 6.")]
    rows = [line.split(" | ") for line in part5.splitlines() if line.startswith("| ")][1:]
    assert len(rows) == len(checks)
    assert {r[5] for r in rows} == STATUSES
    assert not re.search(r"\bFAIL\b|\bpass\b", part5)
    summary = doc["summary"]
    assert summary["reproduced"] == sum(c["status"] == "reproduced" for c in checks)
    assert set(summary["not_reproduced"]) == {c["check"] for c in checks
                                              if c["status"] == "not reproduced"}
    assert summary["unexplained"] == [c["check"] for c in checks
                                      if c["explanation"] == "unexplained"]


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_sources_cite_the_paper_or_the_docs(report):
    # the project's old notes file, outside the repository: nothing may cite it
    old_notes = "physics".upper() + ".md"
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    for c in doc["paper_checks"]:
        src = c["source"]
        assert old_notes not in src and old_notes not in (c["explanation"] or "")
        assert src.startswith("paper, ") or src.startswith("docs/physics.md, section '"), src
    assert old_notes not in (report[1] / "report.md").read_text()


_NUMBER = r"-?\d+(?:\.\d+)?(?:e-?\d+)?"


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_no_range_prints_two_equal_ends(report):
    text = (report[1] / "report.md").read_text()
    for sep in ("–", " - "):
        for a, b in re.findall(rf"(?<![\w.])({_NUMBER}){sep}({_NUMBER})(?![\w.])", text):
            assert a != b, f"range {a}{sep}{b} in report.md"
    assert "F_th/F_cap = 1.000)" in text  # the constant law's threshold is exactly F_cap


def test_number_formats():
    f = report_module
    assert f.fmt_range(0.885, 0.885) == "0.8850"
    assert f.fmt_range(1.0, 1.0) == "1.000"
    assert f.fmt_range(0.885, 0.9998) == "0.8850–0.9998"
    assert f.fmt_range(0.999991, 0.999999) == "≈ 1.000 (0.99999–1.0000)"
    assert f.fmt_range(0.9998, 0.99999) == "0.9998–1.000"
    assert f.fmt_number(0.000106) == "1.060e-4" and f.fmt_number(21.3) == "21.30"
    assert f.fmt_number(43200.0) == "4.320e4" and f.fmt_number(3) == "3"
    assert f.fmt_stated(1e-4) == "1e-4" and f.fmt_stated([0.005, 0.12]) == "0.005–0.12"
    assert f.fmt_ci(1.049, [0.877, 1.22]) == "1.05 [0.88, 1.22]"
    assert f.fmt_ci(236.87, [235.92, 237.81]) == "236.9 [235.9, 237.8]"
    assert f.liquid_label("silicone-v100") == "silicone oil V100"
    assert f.liquid_label("water") == "water"


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_units_of_the_stated_numbers(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    checks = {c["check"]: c for c in doc["paper_checks"]}
    assert checks["t_inert at f = 2 F_cap (the paper's liquids)"]["unit"] == "ms"
    assert checks["t_visc at f = 2 F_cap, silicone oil V10000"]["paper"] == pytest.approx(300.0)
    assert checks["capillary length of water"]["unit"] == "mm"
    grav = checks["gravity force estimate tau pi r^2, tau = rho g h mu"]
    lo, hi = grav["model"]  # the force over the flow depths, in the stated value's unit
    assert grav["unit"] == "N" and lo <= grav["paper"] <= hi
    for c in checks.values():
        assert c["unit"], c["check"]  # "-" for a pure number


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_json_has_provenance_and_no_nonfinite_strings(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    assert doc["command"] == "validate"
    assert doc["schema_version"] >= 1 and doc["mcerosion_version"]
    assert "command_line" in doc

    def walk(v):
        if isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)
        else:
            assert v not in ("inf", "-inf", "nan", "Infinity"), v

    walk(doc)


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_figures_are_legible(report):
    figs = {f["name"]: f for f in FIGURES}
    assert set(figs) == {"rupture_error_map.png", "erosion_ratio_ranges.png",
                         "mc_decomposition.png", "timedomain_ratio.png", "premise_map.png",
                         "absolute_rate.png", "features.png"}
    for f in figs.values():
        assert min(f["font_sizes"]) >= 8, f["name"]
        assert f["legend_labels"], f["name"]
        for text in f["texts"]:  # names a reader knows, not preset keys
            assert not re.search(r"silicone-v|willett-full", text), (f["name"], text)
        assert not f["covered_points"], f["name"]
        assert f["overlapping_legends"] == 0, f["name"]
    # the colour scale covers the errors or marks what lies beyond it
    scales = figs["rupture_error_map.png"]["colour_scales"]
    assert len(scales) == 3  # the approximation at two thresholds, the Willett law's decline
    for sc in scales:
        if sc["below"]:
            assert sc["extend"] in ("min", "both")
        if sc["above"]:
            assert sc["extend"] in ("max", "both")
    assert any("95 % CI" in label for label in figs["mc_decomposition.png"]["legend_labels"])


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_what_each_feature_moves(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    ft = doc["features"]
    rows = {r["label"]: r for r in ft["rows"]}
    default = ft["rows"][0]
    # the data were made by the default model at the scene's force: its fit returns that force
    assert default["mean_force_fit"] == pytest.approx(ft["mean_force"], rel=1e-4)
    assert default["E_exact_ratio"] == 1.0 and default["E_mc_ratio"] == 1.0
    # every size option is a row with the defaults of mixed sizes and one on the fresh surface
    # under one traction, each with its scene's options
    variants = features_module.SIZE_VARIANTS
    for option, overrides in features_module.SIZE_OPTIONS.items():
        for name, variant in variants.items():
            r = rows[f"{option} ({name})"]
            assert r["overrides"] == {**overrides, **variant}
            assert r["E_mc"] > 0 and r["E_mc_ci"][0] < r["E_mc"] < r["E_mc_ci"][1]
            assert (r["mean_force_fit"] or r["mean_force_fit_mc"]["mean_force"]) > 0
    # small grains erode faster: on the fresh surface under one traction every size
    # distribution raises E and lowers the fitted force
    fresh = [r for label, r in rows.items()
             if label.startswith("sizes") and label.endswith("(fresh, no scaling)")]
    assert len(fresh) == 3
    for r in fresh:
        assert r["E_exact_ratio"] > 1.1 and r["mean_force_ratio"] < 0.95, r["label"]
    # the defaults erode more slowly than the fresh surface under one traction: the harmonic
    # mean is at most the arithmetic one, and the cross-section traction takes force from the
    # small grains, which erode fastest; a smaller rate needs a larger fitted force. The
    # analytic rates say so exactly; the Monte Carlo ratio's interval reaches below 1 (by mass
    # the two differ by about 5 %, less than these small runs resolve)
    pairs = {p["option"]: p for p in ft["surfaces"]}
    assert set(pairs) == set(features_module.SIZE_OPTIONS)
    for option, p in pairs.items():
        a, b = rows[p["label"]], rows[p["fresh_label"]]
        assert p["E_mc_ratio"] == pytest.approx(a["E_mc"] / b["E_mc"], rel=1e-12)
        assert p["E_mc_ratio_ci"][0] < 1.0, option
        if a["E_exact"] is not None:
            assert a["E_exact"] < b["E_exact"], option
            assert p["E_exact_ratio"] == pytest.approx(a["E_exact"] / b["E_exact"], rel=1e-12)
            assert p["mean_force_ratio"] > 1.0, option
    tail = rows["force law: exponential tail (Mueth et al.)"]
    assert tail["E_exact_ratio"] > 1.0 and tail["mean_force_ratio"] < 1.0
    # neighbours of drawn sizes: no analytic rate, a Monte Carlo rate below its limit with
    # neighbours of each grain's own size (the same sizes', surface's and traction's analytic
    # rate), in both variants
    assert len(ft["neighbours"]) == len(variants)
    for nb in ft["neighbours"]:
        unequal = rows[nb["label"]]
        limit = rows[nb["limit_label"]]
        assert unequal["E_exact"] is None and unequal["mean_force_fit"] is None
        assert nb["E_same_exact"] == limit["E_exact"]
        assert {k: v for k, v in unequal["overrides"].items()
                if k != "aggregate.neighbours"} == limit["overrides"]
        assert nb["ratio_ci"][0] < nb["ratio"] < nb["ratio_ci"][1] < 1.0
        assert nb["fit_ratio"] == unequal["mean_force_ratio_mc"]
    # the options without an analytic rate are fitted by the Monte Carlo, against its fit of
    # the default model on the same data
    assert default["mean_force_fit_mc"]["mean_force"] > 0
    assert default["mean_force_ratio_mc"] == 1.0
    by_mc = [rows[nb["label"]] for nb in ft["neighbours"]] + [
        rows["pivot extraction (bridges break one by one)"]]
    for r in by_mc:
        assert r["mean_force_fit_mc"]["rows"] == len(ft["data"]["rows"])
        if r["overrides"].get("aggregate.surface") == "steady":
            # slower than the default model, fitted at a larger force
            assert r["E_mc_ratio_ci"][1] < 1.0 and 1.0 < r["mean_force_ratio_mc"] < 4.0
        else:
            assert 0.25 < r["mean_force_ratio_mc"] < 1.0
    assert ft["pivot"]["fit_ratio"] == rows["pivot extraction (bridges break one by one)"][
        "mean_force_ratio_mc"]
    text = (report[1] / "report.md").read_text()
    assert "## 8. What each feature" in text and "features.png" in text
    assert "Neighbours of drawn sizes" in text and "(steady, cross-section)" in text
    assert "(fresh, no scaling)" in text and "not yet rows" not in text


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_monte_carlo_gap_closes(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    (r,) = doc["monte_carlo"]
    # the factors multiply to the analytic gap, and Monte Carlo agrees with it
    assert r["rupture"] * r["capillary"] == pytest.approx(r["total_analytic"], rel=1e-12)
    lo, hi = r["closure_ci"]
    assert lo < 1.0 < hi
    assert 1.0 < r["rupture"] < 1.1 and 1.3 < r["capillary"] < 1.8


# -- the scenes run through the sweep engine ----------------------------------------------------

MC_ROW_KEYS = {"liquid", "viscosity", "stokes", "x_cap", "E_summed", "E_exact_constant",
               "E_exact_willett", "E_exact_willett_pitois", "mc_constant", "mc_willett",
               "rupture", "rupture_mc", "rupture_mc_ci", "capillary", "pitois", "total_analytic",
               "total", "total_ci", "closure", "closure_ci"}
MC_RUN_KEYS = {"E", "ci", "std_error", "grains", "status"}
TD_ROW_KEYS = {"correlation_time", "effective_correlation_time", "sites", "revolutions",
               "segments", "E_td", "E_td_ci", "E_td_std_error", "ratio", "ratio_ci", "p_slow",
               "e_slow", "assumption_holds", "consistent", "failures", "capped_segments",
               "elapsed_s"}


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_engine_output_keeps_the_structure(report):
    """run_validation(executor="local") (through main_validate): the parts' rows as before."""
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    (r,) = doc["monte_carlo"]
    assert set(r) == MC_ROW_KEYS and r["liquid"] == "silicone-v100"
    for key in ("mc_constant", "mc_willett"):
        mc = r[key]
        assert set(mc) == MC_RUN_KEYS
        assert mc["grains"] == TINY["mc_grains"] and len(mc["ci"]) == 2
        assert mc["ci"][0] < mc["E"] < mc["ci"][1] and mc["std_error"] > 0
        assert isinstance(mc["status"], dict)  # every grain's rupture status, by text
        assert sum(mc["status"].values()) == mc["grains"]
        assert all(isinstance(k, str) for k in mc["status"])
    tdc = doc["time_domain"]
    assert set(tdc) == {"liquid", "period", "exposure", "quasi_static", "rows"}
    assert set(tdc["quasi_static"]) == {"E", "ci", "std_error", "grains", "median_rupture_time"}
    assert tdc["period"] == TINY["td_period"]
    assert [row["correlation_time"] for row in tdc["rows"]] == list(TINY["td_correlation_times"])
    for row in tdc["rows"]:
        assert set(row) == TD_ROW_KEYS
        assert row["sites"] % TINY["td_min_sites"] == 0 and row["sites"] <= TINY["td_max_sites"]
        assert row["revolutions"] == TINY["td_revolutions"] and row["segments"] > 0
        assert row["elapsed_s"] > 0 and isinstance(row["failures"], dict)
    assert set(doc["timings_s"]) >= {"monte_carlo", "time_domain"}


@pytest.mark.slow  # Monte Carlo and time-domain runs of the report rows (20-200 s cold)
def test_decomposition_is_the_engine_of_the_direct_computation(monkeypatch):
    """The engine's numbers are those of the direct calls with each point's own seed."""
    import mcerosion
    from mcerosion.studies.validation import monte_carlo

    calls = []
    real = monte_carlo.run_all_points

    def spy(design, **kw):
        calls.append(kw)
        return real(design, **kw)

    monkeypatch.setattr(monte_carlo, "run_all_points", spy)
    base = mcerosion.default_scene()
    liquids, grains, seed = ("silicone-v100",), 512, 7
    (row,) = monte_carlo.monte_carlo_decomposition(base, liquids, grains, seed,
                                                   executor="local")
    assert calls == [{"executor": "local", "scheduler": None, "workers": None}]
    design = monte_carlo.decomposition_design(base, liquids, grains, seed)
    const, default, pitois = design.points
    assert const.overrides == {"liquid.name": "silicone-v100", "model.capillary": "constant"}
    assert default.overrides == {"liquid.name": "silicone-v100"}
    assert pitois.run["mode"] == "analytic"
    assert len({const.seed, default.seed}) == 2
    for point, key in ((const, "mc_constant"), (default, "mc_willett")):
        direct = mcerosion.erosion_rate_quasi_static(point.scene, grains=grains,
                                                     seed=point.seed)
        mc = row[key]
        assert mc["E"] == direct.erosion_rate
        assert mc["ci"] == list(direct.erosion_rate_ci)
        assert mc["std_error"] == direct.std_error and mc["grains"] == direct.grains
    # the analytic rates, recomputed on scenes built without the engine
    sc = base.replace({"liquid.name": "silicone-v100"})
    rate = mcerosion.analytic_erosion_rate
    assert row["E_summed"] == pytest.approx(rate(sc, rupture="summed"), rel=1e-12)
    assert row["E_exact_constant"] == pytest.approx(
        rate(sc.replace({"model.capillary": "constant"}), rupture="exact"), rel=1e-12)
    assert row["E_exact_willett"] == pytest.approx(rate(sc, rupture="exact"), rel=1e-12)
    assert row["E_exact_willett_pitois"] == pytest.approx(
        rate(sc.replace({"model.viscous": "pitois"}), rupture="exact"), rel=1e-12)
    assert row["total"] == row["mc_willett"]["E"] / row["E_summed"]


@pytest.mark.slow  # Monte Carlo and time-domain runs of the report rows (20-200 s cold)
def test_time_domain_rows_are_the_engine_of_the_direct_computation():
    import mcerosion
    from mcerosion.studies.validation import monte_carlo

    sizes = {**TINY, "td_correlation_times": (1.0,), "td_qs_grains": 512, "seed": 3}
    tdc = monte_carlo.time_domain_check(mcerosion.default_scene(), sizes, executor="local")
    scene = mcerosion.default_scene().replace({"drum.period": sizes["td_period"]})
    design = monte_carlo.time_domain_design(scene, sizes)
    (point,) = design.points
    assert point.overrides["flow.correlation_time"] == 1.0
    direct = mcerosion.simulate_time_domain(point.scene, sites=point.run["sites"],
                                            revolutions=point.run["revolutions"],
                                            seed=point.seed, batch_size=point.run["batch_size"])
    (row,) = tdc["rows"]
    assert row["E_td"] == direct.erosion_rate
    assert row["E_td_ci"] == list(direct.erosion_rate_ci)
    assert row["segments"] == direct.segments and row["sites"] == direct.sites
    qs = mcerosion.erosion_rate_quasi_static(scene, grains=512, seed=3)
    assert tdc["quasi_static"]["E"] == qs.erosion_rate
    assert row["ratio"] == pytest.approx(direct.erosion_rate / qs.erosion_rate, rel=1e-12)


def test_main_validate_takes_the_executor_arguments(tmp_path, monkeypatch):
    from mcerosion.studies.validation import run as run_module

    seen = {}

    class Stop(Exception):
        pass

    def stub(out, quick, **kw):
        seen.update(kw)
        raise Stop

    monkeypatch.setattr(run_module, "run_validation", stub)
    with pytest.raises(Stop):
        validation.main_validate(str(tmp_path), True, "dask", "tcp://127.0.0.1:8786", None)
    assert seen == {"executor": "dask", "scheduler": "tcp://127.0.0.1:8786", "workers": None}
    with pytest.raises(Stop):
        validation.main_validate(str(tmp_path), True, executor="local", workers=2)
    assert seen == {"executor": "local", "scheduler": None, "workers": 2}


def test_run_validation_refuses_bad_executor_arguments_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="executor"):
        validation.run_validation(tmp_path / "a", executor="spark")
    with pytest.raises(ValueError, match="scheduler"):
        validation.run_validation(tmp_path / "b", executor="local", scheduler="tcp://x:1")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


# --------------------------------------------------------------------------------------------
# Part 1: the rupture-error map at the same threshold and law
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def willett_map():
    import mcerosion

    visc = np.geomspace(1e-4, 1e2, 5)
    ratios = 1.0 + np.geomspace(1e-3, 9.0, 4)
    return validation.rupture_time_map(mcerosion.default_scene(), visc, ratios,
                                       capillary="willett-full")


@pytest.mark.slow  # the map of 5 viscosities x 4 forces (about 45 s cold)
def test_rupture_map_compares_at_the_same_threshold(willett_map):
    """The summed time of the map is a/sqrt(f - F_th) + b/(f - F_th) at the Willett
    threshold (recomputed here from the derived coefficients), the exact time that of a
    constant force F_th, and the law's time is the scene's own."""
    import mcerosion
    from mcerosion.grain.rupture import rupture_time

    m = willett_map
    for j, eta in enumerate(m["viscosity"]):
        sc = mcerosion.default_scene().replace({"liquid.viscosity": float(eta)})
        d = sc.derived
        f = d.threshold_force * m["force_ratio"]
        excess = f - d.threshold_force
        summed = d.inertial_coefficient / np.sqrt(excess) + d.viscous_rupture_coefficient / excess
        np.testing.assert_allclose(m["t_summed"][:, j], summed, rtol=1e-12)
        np.testing.assert_allclose(m["t_exact_law"][:, j],
                                   rupture_time(sc, f, model="full", rtol=1e-8), rtol=1e-12)
    assert np.all(np.isfinite(m["error"]))  # no force between F_th and F_cap left out
    # in the viscous limit (St << 1) the summed time is the exact overdamped time of a
    # constant force: the approximation's error vanishes there, whatever the threshold
    viscous = m["stokes"] < 0.02
    assert viscous.any() and np.all(np.abs(m["error"][:, viscous]) < 0.01)
    # the Willett force falls as the bridge stretches: past the threshold its bridges break
    # sooner than under a constant force F_th
    assert np.all(m["law_error"] < 0)


def test_rupture_map_constant_law_has_no_law_error():
    import mcerosion
    from mcerosion.grain.rupture import rupture_time

    sc = mcerosion.default_scene().replace({"model.capillary": "constant"})
    m = validation.rupture_time_map(sc, [1e-2, 1.0], [1.01, 2.0], capillary="constant")
    assert np.all(m["law_error"] == 0.0) and np.all(m["threshold_ratio"] == 1.0)
    # F_th = F_cap: the paper's summed time as it is
    for j, eta in enumerate(m["viscosity"]):
        s2 = sc.replace({"liquid.viscosity": float(eta)})
        f = s2.derived.capillary_force * m["force_ratio"]
        np.testing.assert_allclose(m["t_summed"][:, j], rupture_time(s2, f, model="summed"),
                                   rtol=1e-12)


# --------------------------------------------------------------------------------------------
# Part 6: the premise map
# --------------------------------------------------------------------------------------------
def test_apparent_exponent_recovers_a_power_law():
    from mcerosion.studies.validation.premise import apparent_exponent

    eta = np.geomspace(1e-3, 10.0, 5)
    rate = 3.0 / eta
    ex = apparent_exponent(eta, rate, 0.01 * rate, low=0.1)
    assert ex["slope"] == pytest.approx(-1.0, abs=1e-12) and ex["points"] == 3
    np.testing.assert_allclose(ex["local"], -1.0, atol=1e-12)
    # the slope's standard error: ln E has the relative error 0.01 at each point
    x = np.log(eta[2:])
    assert ex["slope_std_error"] == pytest.approx(0.01 / np.sqrt(np.sum((x - x.mean())**2)),
                                                  rel=1e-12)
    # a zero rate in the range: no power law, no exponent
    zero = apparent_exponent(eta, np.where(eta > 5, 0.0, rate), 0.01 * rate, low=0.1)
    assert math.isnan(zero["slope"]) and math.isnan(zero["local"][-1])
    assert zero["local"][0] == pytest.approx(-1.0, abs=1e-12)


def test_premise_sites_follow_the_work():
    from mcerosion.studies.validation.premise import premise_sites

    sizes = {"premise_min_sites": 4, "premise_max_sites": 64, "premise_work_budget": 1000,
             "premise_rupture_weight": 5.0, "premise_revolutions": 1}
    assert premise_sites(1.0, 1.0, 0.0, sizes) == 64  # one segment: the cap
    assert premise_sites(1.0, 0.05, 0.0, sizes) == 52  # 20 segments: 50 sites -> 52
    assert premise_sites(1.0, 0.1, 38.0, sizes) == 8  # 10 + 5 x 38 = 200 per site: 5 -> 8
    assert premise_sites(1.0, 1e-4, 0.0, sizes) == 4  # the floor


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_premise_map_in_the_report(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    pm = doc["premise"]
    n = (len(TINY["premise_viscosities"]) * len(TINY["premise_correlation_times"])
         * 2 * 2)
    assert len(pm["rows"]) == n
    assert [f["label"] for f in pm["forces"]] == ["scene", "fluctuation"]
    assert pm["forces"][1]["mean_force_over_threshold"] == pytest.approx(0.5, rel=1e-12)
    assert pm["forces"][0]["mean_force_over_threshold"] > 1  # the default scene's 1.14
    for r in pm["rows"]:
        assert r["healing"] in ("retract", "ratchet")
        assert TINY["premise_min_sites"] <= r["sites"] <= TINY["premise_max_sites"]
        lo, hi = r["ratio_ci"]
        if r["zero"]:  # a bound from the exposure, not a zero-width interval
            assert r["E_td"] == 0 and lo == 0 and hi == pytest.approx(
                -math.log(0.05) / (r["sites"] * r["revolutions"]) / r["E_qs"], rel=1e-12)
        else:
            assert lo < r["ratio"] < hi
    qs = {x["force"]: x for x in pm["exponents"] if x["healing"] == "quasi-static"}
    # the quasi-static rate is 1/eta in the viscous decades (summed time ~ b/(f - F_th))
    for x in qs.values():
        assert x["slope"] == pytest.approx(-1.0, abs=0.1)
    assert len(pm["statements"]) == 2
    for text in pm["statements"]:
        assert "healing = retract" in text and "healing = ratchet" in text
    md = (report[1] / "report.md").read_text()
    assert "## 6. Where the quasi-static premise" in md
    for text in pm["statements"]:
        assert text in md


@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_premise_rows_are_the_engine_of_the_direct_computation(report):
    """A premise point's E_td is simulate_time_domain's with the point's own seed, and its
    reference the quasi-static run of the same viscosity and force."""
    import mcerosion
    from mcerosion.studies.sweep import point_seed

    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    pm = doc["premise"]
    row = next(r for r in pm["rows"] if r["force"] == "scene" and r["healing"] == "ratchet"
               and r["viscosity"] == 10.0)
    base = mcerosion.default_scene()
    force = base.derived.mean_force
    assert pm["forces"][0]["mean_force"] == force
    over = {"liquid.viscosity": 10.0, "flow.mean_force": force, "model.healing": "ratchet",
            "flow.correlation_time": 1.0}
    run = {"run.sites": row["sites"],
           "run.batch_size": min(row["sites"], TINY["premise_batch_size"])}
    direct = mcerosion.simulate_time_domain(base.replace(over), sites=row["sites"],
                                            revolutions=1, seed=point_seed(0, {**over, **run}),
                                            batch_size=TINY["premise_batch_size"])
    assert row["E_td"] == direct.erosion_rate
    qs_over = {"liquid.viscosity": 10.0, "flow.mean_force": force}
    qs = mcerosion.erosion_rate_quasi_static(
        base.replace(qs_over), grains=TINY["premise_qs_grains"], seed=point_seed(0, qs_over))
    assert row["E_qs"] == qs.erosion_rate


# --------------------------------------------------------------------------------------------
# Part 7: the absolute rate
# --------------------------------------------------------------------------------------------
@pytest.mark.slow  # the report on tiny sizes: about 60 s
def test_absolute_rate_in_the_report(report):
    import mcerosion

    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    ab = doc["absolute"]
    sc = mcerosion.default_scene()
    ell, d = sc.aggregate.layer_thickness_value, sc.flow.grain_diameter
    assert ab["diameter_rate_exact"] == pytest.approx(2 * ell * ab["E_exact"] / d, rel=1e-12)
    assert ab["lifetime_revolutions"] == pytest.approx(
        sc.aggregate.diameter / (2 * ell * ab["E_exact"]), rel=1e-12)
    (exp,) = ab["experiments"]
    assert exp["revolutions"] == pytest.approx(180.0 / sc.drum.period, rel=1e-12)
    # the mean force found gives the lifetime asked for
    for rupture, key in (("exact", "mean_force_exact"), ("summed", "mean_force_summed")):
        e = mcerosion.analytic_erosion_rate(sc.replace({"flow.mean_force": exp[key]}),
                                            rupture=rupture)
        life = sc.aggregate.diameter / (2 * ell * e) * sc.drum.period
        assert life == pytest.approx(180.0, rel=1e-4)
    assert exp["mean_force_exact"] < ab["mean_force"]  # the paper's F erodes far too fast
    # E is proportional to the arc under the flow; it grows with the roughness
    for r in ab["arc"]:
        assert r["exact_over_default"] == pytest.approx(r["value"] / (math.pi / 2), rel=1e-10)
    rough = ab["roughness"]
    assert rough[0]["exact_over_default"] == 1.0 and rough[1]["exact_over_default"] > 1.0
    assert "## 7. The absolute rate" in (report[1] / "report.md").read_text()
