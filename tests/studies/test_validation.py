"""The validation report (mcerosion.studies.validation), on reduced sizes."""

from __future__ import annotations

import json
import math

import pytest

from mcerosion.studies import validation

TINY = {
    "map_viscosities": 3, "map_forces": 4,
    "range_viscosities": (1e-3, 1.0), "range_surface_tensions": (0.020,),
    "range_liquid_contents": (0.003,), "range_flows": ((2500.0, 3e-4),), "range_forces": 3,
    "mc_liquids": ("silicone-v100",), "mc_grains": 2048,
    "td_correlation_times": (1e-2, 1.0), "td_period": 2.0, "td_revolutions": 1,
    "td_min_sites": 8, "td_max_sites": 16, "td_segment_budget": 400, "td_qs_grains": 2048,
    "seed": 0,
}

EXPECTED_CHECKS = {
    "t_inert at f = 2 F_cap (the paper's liquids)": True,
    "t_visc at f = 2 F_cap, silicone-v10": True,
    "t_visc at f = 2 F_cap, silicone-v10000": True,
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
}


def _no_nonfinite(text: str):
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"non-finite {c} in JSON"))


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    mp = pytest.MonkeyPatch()
    mp.setitem(validation.SIZES, True, TINY)  # main_validate(quick=True) on tiny sizes
    try:
        rc = validation.main_validate(str(out), True)
    finally:
        mp.undo()
    return rc, out


def test_writes_report_json_and_figures(report):
    rc, out = report
    assert rc == 0
    doc = _no_nonfinite((out / "validation.json").read_text())
    assert doc["sizes"]["map_forces"] == 4
    for name in ("rupture_error_map.png", "erosion_ratio_ranges.png", "mc_decomposition.png",
                 "timedomain_ratio.png"):
        assert name in doc["figures"] and (out / name).stat().st_size > 1000
    text = (out / "report.md").read_text()
    for heading in ("## 1.", "## 2.", "## 3.", "## 4.", "## 5."):
        assert heading in text
    assert not list(out.glob(".*"))  # no temporary files left


def test_values_are_finite(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    for m in doc["rupture_map"]:
        # the constant law's summed time is finite everywhere; the Willett law's is not
        # (None: f <= F_cap, no summed rupture)
        flat = [v for row in m["error"] for v in row]
        if m["capillary"] == "constant":
            assert all(v is not None and math.isfinite(v) for v in flat)
        assert all(t is not None and t > 0 for row in m["t_exact"] for t in row)
    for r in doc["monte_carlo"]:
        for key in ("E_summed", "rupture", "capillary", "pitois", "total", "closure"):
            assert math.isfinite(r[key]) and r[key] > 0
        lo, hi = r["total_ci"]
        assert lo < r["total"] < hi
    for r in doc["time_domain"]["rows"]:
        assert math.isfinite(r["ratio"]) and 0.0 <= r["p_slow"] <= 1.0
    for p in doc["erosion_ranges"]["points"]:
        assert math.isfinite(p["summed_over_exact_willett"])


def test_pass_fail_table_has_expected_entries(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    checks = {c["check"]: c for c in doc["paper_checks"]}
    for name, passes in EXPECTED_CHECKS.items():
        assert name in checks, name
        c = checks[name]
        assert c["passed"] is passes, (name, c["model"])
        assert c["expected_to_pass"] is passes
        assert c["tolerance"]
    assert checks["s_c/r at W = 0.3 %, theta = 0"]["model"] == pytest.approx(0.184, abs=1e-3)
    # the drainage time fails with delta = 0.1 um, by two orders of magnitude, and says why
    drain = checks["drainage time at eta = 10 mPa s"]
    assert drain["model"] > 100 * drain["paper"] and "delta" in drain["note"]
    table = validation.checks_table(doc["paper_checks"])
    assert "FAIL (expected)" in table and "| pass |" in table
    assert table in (report[1] / "report.md").read_text()


def test_monte_carlo_gap_closes(report):
    doc = _no_nonfinite((report[1] / "validation.json").read_text())
    (r,) = doc["monte_carlo"]
    # the factors multiply to the analytic gap, and Monte Carlo agrees with it
    assert r["rupture"] * r["capillary"] == pytest.approx(r["total_analytic"], rel=1e-12)
    lo, hi = r["closure_ci"]
    assert lo < 1.0 < hi
    assert 1.0 < r["rupture"] < 1.1 and 1.3 < r["capillary"] < 1.8
