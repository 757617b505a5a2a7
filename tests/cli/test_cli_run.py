"""`mcerosion run` and `mcerosion rupture` from the command line."""

from __future__ import annotations

import json

import pytest

from mcerosion.cli import main


def test_run_writes_results_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "res"
    rc = main(["run", "--grains", "3000", "--out", str(out), "--json", "--quiet"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("erosion_rate", "erosion_rate_ci", "erosion_rate_analytic",
                "erosion_rate_analytic_exact", "mode", "seed", "grains", "partial"):
        assert key in summary
    assert summary["mode"] == "quasi-static" and summary["partial"] is False
    lo, hi = summary["erosion_rate_ci"]
    assert lo < summary["erosion_rate"] < hi
    assert json.loads((out / "summary.json").read_text())["erosion_rate"] == \
        summary["erosion_rate"]
    lines = (out / "grains.csv").read_text().splitlines()
    assert lines[0] == "grain,force_N,rupture_time_s,status,weight,layers_per_revolution"
    assert len(lines) == 3001
    for png in summary["figures"]:
        assert (out / png).stat().st_size > 1000
    assert not list(out.glob(".*.tmp"))
    # a second run into the same folder is refused, in one line, unless --force
    assert main(["run", "--grains", "100", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--force" in err[0]
    assert main(["run", "--grains", "100", "--out", str(out), "--quiet", "--force"]) == 0


def test_rupture_json(capsys):
    assert main(["rupture", "--force-ratio", "2", "--model", "full", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"rupture_time", "model", "solver", "status"} <= set(out)
    assert out["status"] == "ruptured" and out["model"] == "full" and out["solver"] == "rodas5p"
    assert main(["rupture", "--force-ratio", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rupture_time"] is None and out["status"] == "below threshold"


def test_rupture_bad_model(capsys):
    assert main(["rupture", "--force-ratio", "2", "--model", "magic"]) == 2
    assert "magic" in capsys.readouterr().err


@pytest.mark.slow  # a time-domain run (about 25 s); test_cli_text.py runs a shorter one
def test_run_time_domain(tmp_path, capsys):
    out = tmp_path / "td"
    rc = main(["run", "--mode", "time-domain", "--sites", "4", "--revolutions", "1",
               "--set", "drum.period=2.0", "--out", str(out), "--json", "--quiet"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["mode"] == "time-domain" and summary["sites"] == 4
    assert summary["revolutions"] == 1 and summary["partial"] is False
    assert summary["erosion_rate"] > 0
    lines = (out / "layers.csv").read_text().splitlines()
    assert lines[0] == "site,revolution,layers" and len(lines) == 5


def test_interrupted_run_writes_partial_results(tmp_path, capsys, monkeypatch):
    import mcerosion.surface.quasi_static as mc

    real = mc.rupture_time
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(mc, "rupture_time", interrupted)
    # two batches of 1000 grains per rupture solve: the second solve is interrupted, the two
    # batches of the first are kept
    monkeypatch.setattr(mc, "SOLVE_GRAINS", 2000)
    out = tmp_path / "cut"
    rc = main(["run", "--grains", "5000", "--batch-size", "1000", "--out", str(out), "--json",
               "--quiet"])
    assert rc == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is True and summary["grains"] == 2000
    assert summary["erosion_rate"] > 0
    assert len((out / "grains.csv").read_text().splitlines()) == 2001
    assert not list(out.glob(".*"))  # no temporary file left behind
