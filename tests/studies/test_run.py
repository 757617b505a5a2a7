"""``mcerosion.run``: what ``mcerosion run`` does, from Python, with the same numbers."""

from __future__ import annotations

import json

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
    assert list(printed) == list(summary)
    for key in ("erosion_rate", "erosion_rate_ci", "erosion_rate_analytic",
                "erosion_rate_analytic_exact", "grains", "status", "tail_weight"):
        assert printed[key] == summary[key], key
    # write() makes the command's files
    written = result.write(tmp_path)
    assert written["figures"] == figures
    assert json.loads((tmp_path / "summary.json").read_text())["erosion_rate"] == \
        result.erosion_rate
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
