"""``mcerosion.run``: what ``mcerosion run`` does, from Python, with the same numbers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import mcerosion
from mcerosion.cli import main


def test_run_matches_the_command(tmp_path, capsys):
    scene = mcerosion.default_scene()
    result = mcerosion.run(scene, grains=3000, seed=4, batch_size=1000)
    assert isinstance(result, mcerosion.RunResult) and result.mode == "quasi-static"
    assert not result.partial
    summary = result.to_summary()
    assert "figures" not in summary and summary["scene"] == scene.to_dict()
    assert summary["erosion_rate"] == result.erosion_rate == result.monte_carlo.erosion_rate
    assert summary["erosion_rate_analytic"] == mcerosion.analytic_erosion_rate(scene)
    assert summary["ratio_to_analytic"] == pytest.approx(
        result.erosion_rate / result.erosion_rate_analytic, rel=1e-15)
    # the command with the same inputs prints the same summary (figures aside)
    assert main(["run", "--grains", "3000", "--seed", "4", "--batch-size", "1000",
                 "--out", str(tmp_path / "cli"), "--json", "--quiet"]) == 0
    printed = json.loads(capsys.readouterr().out)
    figures = printed.pop("figures")
    # what write() adds: whether every file was written
    assert printed.pop("files_complete") is True and printed.pop("files_missing") == []
    assert list(printed) == list(summary)
    for key in ("erosion_rate", "erosion_rate_ci", "erosion_rate_analytic",
                "erosion_rate_analytic_exact", "grains", "status", "tail_weight"):
        assert printed[key] == summary[key], key
    # the paper's rate: 2 ell E / d (ell = 2 r = d = 300 um here), its CI scaled the same way
    factor = 2.0 * scene.aggregate.layer_thickness_value / scene.flow.grain_diameter
    assert factor == 2.0 and result.diameter_rate_factor == factor
    assert result.diameter_rate == factor * result.erosion_rate
    assert summary["diameter_rate"] == result.diameter_rate
    assert summary["diameter_rate_ci"] == [factor * v for v in summary["erosion_rate_ci"]]
    assert list(result.diameter_rate_ci) == summary["diameter_rate_ci"]
    assert summary["layer_thickness"] == 3e-4
    assert summary["log10_diameter_rate"] == pytest.approx(
        math.log10(result.diameter_rate), abs=1e-12)
    assert summary["log10_diameter_rate_ci"] == pytest.approx(
        [v + math.log10(factor) for v in summary["log10_erosion_rate_ci"]], abs=1e-12)
    assert summary["units"]["diameter_rate"] == summary["units"]["diameter_rate_ci"] == \
        "flow grain diameters/revolution"
    assert summary["units"]["erosion_rate"] == "layers/revolution"
    assert summary["units"]["layer_thickness"] == "m"
    # D reaches 0 at D0 T / (2 ell E)
    assert summary["depletion_time"] == pytest.approx(
        scene.aggregate.diameter * scene.drum.period / (2 * 3e-4 * result.erosion_rate),
        rel=1e-15)
    # write() makes the command's files
    written = result.write(tmp_path)
    assert written["figures"] == figures
    on_file = json.loads((tmp_path / "summary.json").read_text())
    assert on_file["erosion_rate"] == result.erosion_rate
    assert on_file["diameter_rate"] == result.diameter_rate
    assert on_file["diameter_rate_ci"] == list(result.diameter_rate_ci)
    assert on_file["scene"]["aggregate"]["layer_thickness"] == "grain"
    assert len((tmp_path / "grains.csv").read_text().splitlines()) == 3001
    for name in figures:
        assert (tmp_path / name).stat().st_size > 1000


def test_run_time_domain_writes_layers(tmp_path):
    scene = mcerosion.default_scene().replace({"drum.period": 2.0})
    result = mcerosion.run(scene, mode="time-domain", sites=3, revolutions=2, seed=1)
    assert result.mode == "time-domain"
    assert result.monte_carlo.layers.shape == (3, 2)
    summary = result.write(tmp_path)
    assert summary["mode"] == "time-domain" and summary["sites"] == 3
    lines = (tmp_path / "layers.csv").read_text().splitlines()
    assert lines[0] == "site,revolution,layers" and len(lines) == 7


def test_run_refuses_an_unknown_mode():
    with pytest.raises(ValueError, match="mode = 'steady' is not allowed"):
        mcerosion.run(mcerosion.default_scene(), mode="steady")


def test_an_explicit_layer_thickness_scales_diameter_rate_and_depletion_not_e():
    """``aggregate.layer_thickness`` converts E to the paper's rate and sets D(t); E itself,
    its random streams and its CI stay bit for bit."""
    scene = mcerosion.default_scene()
    thin = scene.replace({"aggregate.layer_thickness": 1e-4})
    a = mcerosion.run(scene, grains=3000, seed=4, batch_size=1000)
    b = mcerosion.run(thin, grains=3000, seed=4, batch_size=1000)
    assert b.erosion_rate == a.erosion_rate
    assert b.monte_carlo.erosion_rate_ci == a.monte_carlo.erosion_rate_ci
    np.testing.assert_array_equal(b.monte_carlo.forces, a.monte_carlo.forces)
    summary = b.to_summary()
    assert summary["layer_thickness"] == 1e-4
    assert summary["scene"]["aggregate"]["layer_thickness"] == 1e-4
    assert summary["diameter_rate"] == pytest.approx(2 * 1e-4 / 3e-4 * b.erosion_rate,
                                                     rel=1e-15)
    # three times thinner layers: three times longer to erode D0
    assert b.depletion_time == pytest.approx(3.0 * a.depletion_time, rel=1e-14)
    assert summary["depletion_time"] == pytest.approx(
        0.03 * 24.0 / (2 * 1e-4 * b.erosion_rate), rel=1e-15)


def test_time_domain_diameter_follows_two_layer_thicknesses_per_layer():
    """The simulated D at the end of each revolution is D0 - 2 ell (cumulative mean layers),
    and at the last revolution it is the line D0 - 2 ell E t/T, zero from D0 T / (2 ell E)."""
    scene = mcerosion.default_scene().replace({"drum.period": 2.0,
                                               "aggregate.layer_thickness": 2e-4})
    result = mcerosion.run(scene, mode="time-domain", sites=3, revolutions=2, seed=1)
    mc = result.monte_carlo
    ell, d0 = 2e-4, scene.aggregate.diameter
    cum = np.cumsum(mc.layers.mean(axis=0))
    np.testing.assert_array_equal(mc.diameter, np.maximum(d0 - 2.0 * ell * cum, 0.0))
    e = result.erosion_rate
    assert e > 0
    t_gone = result.depletion_time
    assert t_gone == pytest.approx(d0 * 2.0 / (2.0 * ell * e), rel=1e-15)
    assert mc.diameter[-1] == pytest.approx(max(d0 - 2.0 * ell * e * 2, 0.0), rel=1e-12)
    summary = result.to_summary()
    assert summary["diameter_rate"] == pytest.approx(2 * ell / 3e-4 * e, rel=1e-15)
    assert summary["final_diameter"] == mc.diameter[-1]
    # D is 0 at the end (at 2 T, where the cumulative mean is exactly 2 E) iff t_gone <= 2 T
    assert summary["aggregate_gone"] == (t_gone <= 2 * 2.0) == (mc.diameter[-1] == 0.0)
    assert summary["aggregate_gone"]  # D0 / (2 ell) = 75 layers, E about 60 per revolution
    assert summary["gone_revolution"] == int(np.flatnonzero(mc.diameter <= 0.0)[0])
