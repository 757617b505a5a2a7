"""The text (non ``--json``) output of every ``mcerosion`` command on the default scene.

The numbers printed are parsed back and checked against the ``--json`` output of the same run
(the same seed gives the same ``E``) or against the files the command wrote.

``validate``, ``figures`` and ``bench solvers`` run for minutes: here the function each one calls
(``main_validate``, ``main_figures``, ``main_bench_solvers``) is replaced by a stub, and what is
tested is the command line's own behaviour around it. For these three commands the CLI prints
nothing of its own: the text is the function's, passed through unchanged, and is tested
with the studies themselves.

Cost: compilation dominates (cold, on 2 slow cores: the 2000-grain run about 30 s, the
time-domain run about 25 s, ``rupture`` about 10 s); the reruns with ``--json`` reuse it.
"""

from __future__ import annotations

import importlib
import json
import re

import pytest

from mcerosion import cli

ROW = re.compile(r"^  (\S+) +(.+?)  (.*)$")


def parse_table(lines: list[str]) -> dict[str, tuple[str, str]]:
    """``name -> (value text, unit)`` of the rows of an ``output.tables.table``."""
    rows = {}
    for line in lines:
        match = ROW.match(line)
        assert match, repr(line)
        name, value, unit = match.groups()
        assert name not in rows
        rows[name] = (value, unit.strip())
    return rows


def printed(value) -> str:
    """How the tables print a value: floats to 6 significant digits."""
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def run_cli(capsys, argv, code=0) -> str:
    assert cli.main(argv) == code
    out, err = capsys.readouterr()
    assert err == "", err
    return out


# --------------------------------------------------------------------------------------------
# scene
# --------------------------------------------------------------------------------------------
def test_scene_tables(capsys):
    lines = run_cli(capsys, ["scene"]).splitlines()
    assert lines[0] == "Scene inputs"
    header = lines.index("Derived quantities (forces: totals over the N_c bridges)")
    assert not any(line.startswith("Scene") or line.startswith("Derived")
                   for line in lines[header + 1:])
    regime_at = lines.index(cli.REGIME_HEADER)
    inputs, derived = parse_table(lines[1:header]), parse_table(lines[header + 1:regime_at])
    regime = parse_table(lines[regime_at + 1:])
    data = json.loads(run_cli(capsys, ["scene", "--json"]))
    assert {k: v[0] for k, v in regime.items()} == {k: printed(v)
                                                    for k, v in data["regime"].items()}

    # every input, in its section, with the value the JSON gives and its unit
    expected = {f"{section}.{key}": value for section, values in data["inputs"].items()
                for key, value in values.items()}
    assert list(inputs) == list(expected)
    for name, value in expected.items():
        assert inputs[name][0] == printed(value), name
        if isinstance(value, str):
            assert inputs[name][1] == "", name  # names carry no unit
    assert inputs["liquid.viscosity"] == ("0.1", "Pa s")
    assert inputs["liquid.name"] == ("silicone-v100", "")
    assert inputs["aggregate.grain_radius"][1] == "m"
    assert inputs["drum.period"] == ("24", "s")

    assert list(derived) == list(data["derived"])
    for name, value in data["derived"].items():
        assert derived[name][0] == printed(value), name
        assert derived[name][1] != "", name  # every derived quantity has a unit ("-" if none)
    assert derived["threshold_force"][1] == "N"
    assert derived["viscous_time"][1] == "s"
    assert float(derived["threshold_force"][0]) == pytest.approx(
        data["derived"]["threshold_force"], rel=1e-5)


# --------------------------------------------------------------------------------------------
# rupture
# --------------------------------------------------------------------------------------------
def test_rupture_table(capsys):
    rows = parse_table(run_cli(capsys, ["rupture", "--force-ratio", "2"]).splitlines())
    data = json.loads(run_cli(capsys, ["rupture", "--force-ratio", "2", "--json"]))
    assert list(rows) == [k for k, v in data.items() if v is not None]
    assert rows["status"] == ("ruptured", "")
    assert rows["force_ratio"] == ("2", "")
    assert rows["model"][0] == data["model"] and rows["solver"][0] == data["solver"]
    for name, unit in (("rupture_time", "s"), ("summed_approximation", "s"), ("force", "N"),
                       ("threshold_force", "N")):
        value, printed_unit = rows[name]
        assert printed_unit == unit, name
        assert value == printed(data[name]), name
    t, t_summed = float(rows["rupture_time"][0]), float(rows["summed_approximation"][0])
    assert 0 < t < t_summed  # the paper's sum overestimates the time at twice the threshold
    force, threshold = float(rows["force"][0]), float(rows["threshold_force"][0])
    assert force == pytest.approx(2 * threshold, rel=1e-5)


def test_rupture_below_threshold_prints_inf(capsys):
    lines = run_cli(capsys, ["rupture", "--force-ratio", "0.5", "--model",
                             "summed"]).splitlines()
    notes = [line for line in lines if line.startswith("  note: ")]
    rows = parse_table([line for line in lines if line not in notes])
    assert rows["rupture_time"] == ("inf", "s")
    assert rows["status"] == ("below threshold", "")
    assert rows["summed_approximation"] == ("inf", "s")
    assert notes == ["  note: rupture_time: none (below threshold: the grain is never freed)"]
    # in JSON an infinite time is null, the status says why
    data = json.loads(run_cli(capsys, ["rupture", "--force-ratio", "0.5", "--json"]))
    assert data["rupture_time"] is None and data["status"] == "below threshold"


def test_rupture_explains_an_infinite_summed_time(capsys):
    """Between the scene's threshold F_th and the summed model's F_cap > F_th, the grain
    ruptures but the paper's summed time is infinite: the output says why."""
    lines = run_cli(capsys, ["rupture", "--force-ratio", "1.05"]).splitlines()
    notes = [line for line in lines if line.startswith("  note: ")]
    rows = parse_table([line for line in lines if line not in notes])
    assert rows["status"] == ("ruptured", "") and rows["summed_approximation"][0] == "inf"
    assert len(notes) == 1 and "F_cap" in notes[0] and "above this force" in notes[0]
    data = json.loads(run_cli(capsys, ["rupture", "--force-ratio", "1.05", "--json"]))
    assert data["summed_approximation"] is None and "F_cap" in data["notes"][0]


# --------------------------------------------------------------------------------------------
# run
# --------------------------------------------------------------------------------------------
NUMBER = r"(-?[0-9.]+(?:e[-+]?[0-9]+)?)"
MONTE_CARLO = re.compile(rf"^Monte Carlo E \(([a-z-]+)\): {NUMBER} layers/rev, "
                         rf"95 % CI \[{NUMBER}, {NUMBER}\](  \(PARTIAL: interrupted\))?$")
DIAMETER_RATE = re.compile(
    rf"^Diameter rate E_D = 2 ell E / d: {NUMBER} d/rev, (?:95 % CI \[{NUMBER}, {NUMBER}\]|no CI) "
    rf"\(the rate the paper measures and calls E; ell = {NUMBER} mm\)$")
SUMMED = re.compile(rf"^Analytic E_s, summed rupture time: {NUMBER}   \(E / E_s = {NUMBER}\)$")
EXACT = re.compile(rf"^Analytic E_s, exact rupture time:  {NUMBER}   \(E / E_s = {NUMBER}"
                   rf"(?:; the same model as E: {NUMBER} standard errors apart)?\)$")


AGGREGATE = re.compile(rf"^Aggregate: D0 = {NUMBER} mm is eroded away after {NUMBER} s "
                       rf"\({NUMBER} revolutions\) at this E \(the rate of a flat surface\)"
                       r"(; the simulated D reached 0 in revolution (\d+)|; the paper's "
                       r"aggregates last minutes)?$")


CHAIN_HEAD = re.compile(rf"^From the paper's E_s to E \[layers/rev\]: {NUMBER} "
                        r"\(summed time, threshold F_cap\)$")
CHAIN = re.compile(rf"^  x {NUMBER} (.+?) += {NUMBER} \((.+)\)$")
REGIME = re.compile(rf"^Regime: mean force / F_th = {NUMBER} \((?:the paper's picture needs < 1, "
                    r"see the Warning|< 1, as the paper's picture needs)\), "
                    rf"P\(f > F_th\) = {NUMBER} \(the share of forces that can erode\)$")
#: The ruptures slower than tau_c: a share of the grains (quasi-static) and of E, and of E_s.
SLOW = re.compile(rf"^Slow ruptures, t_rupt > tau_c = {NUMBER} ms: (?:{NUMBER} % of the eroded "
                  rf"grains \(as in rupture_times\.png\), {NUMBER} % of E, )?{NUMBER} % of E_s "
                  r"\(the quasi-static premise fails above 10 % of E_s\)$")
#: The steps of the chain and the summary keys of their ratio and rate.
STEPS = [("threshold", "erosion_rate_analytic_summed_at_threshold"),
         ("summed_time", "erosion_rate_analytic_exact_at_threshold"),
         ("capillary_law", "erosion_rate_analytic_exact"),
         ("monte_carlo_closure", "erosion_rate")]


def parse_run(text: str) -> dict:
    lines = text.splitlines()
    assert len(lines) >= 13, text
    mc, summed, exact = MONTE_CARLO.match(lines[0]), SUMMED.match(lines[2]), EXACT.match(lines[3])
    dr = DIAMETER_RATE.match(lines[1])
    head = CHAIN_HEAD.match(lines[4])
    chain = [CHAIN.match(line) for line in lines[5:9]]
    regime, slow = REGIME.match(lines[9]), SLOW.match(lines[10])
    warnings = [line for line in lines[11:-2] if line.startswith("Warning: ")]
    assert len(warnings) == len(lines) - 13, text
    life = AGGREGATE.match(lines[-2])
    assert mc and dr and summed and exact and head and all(chain) and regime and slow and life, \
        text
    assert lines[-1].startswith("Results in ") and lines[-1].endswith("/")
    return {"mode": mc[1], "erosion_rate": mc[2], "ci": (mc[3], mc[4]), "partial": bool(mc[5]),
            "analytic": summed[1], "ratio": summed[2], "analytic_exact": exact[1],
            "ratio_exact": exact[2], "z_exact": exact[3], "chain_start": head[1],
            "layer_mm": dr[4], "diameter_rate": dr[1], "diameter_rate_ci": (dr[2], dr[3]),
            "chain": [(c[1], c[2], c[3]) for c in chain],
            "regime": (regime[1], regime[2]),
            "slow": (slow[1], slow[2], slow[3], slow[4]),
            "warnings": [w[len("Warning: "):] for w in warnings],
            "initial_diameter_mm": life[1], "depletion_time": life[2],
            "depletion_revolutions": life[3], "gone_in": life[5],
            "out": lines[-1][len("Results in "):-1]}


def four(value: float) -> str:
    """4 significant figures, trailing zeros kept (``1.000``), as the CLI prints them."""
    text = f"{value:#.4g}"
    return text if "e" in text else text.rstrip(".")


def check_run_text(text: dict, summary: dict) -> None:
    """The printed numbers are the summary's, to the 4 digits printed."""
    assert text["mode"] == summary["mode"]
    assert text["erosion_rate"] == four(summary["erosion_rate"])
    assert text["ci"] == tuple(four(v) for v in summary["erosion_rate_ci"])
    assert text["analytic"] == four(summary["erosion_rate_analytic"])
    assert text["analytic_exact"] == four(summary["erosion_rate_analytic_exact"])
    assert text["ratio"] == four(summary["ratio_to_analytic"])
    assert text["ratio_exact"] == four(summary["ratio_to_analytic_exact"])
    # and they hang together: E / E_s to the printed digits, E inside its CI
    e = float(text["erosion_rate"])
    assert e / float(text["analytic"]) == pytest.approx(float(text["ratio"]), rel=2e-3)
    assert e / float(text["analytic_exact"]) == pytest.approx(float(text["ratio_exact"]),
                                                              rel=2e-3)
    assert float(text["ci"][0]) < e < float(text["ci"][1])
    # the paper's rate: 2 ell E / d with its CI scaled the same way (ell = 2 r by default)
    scene = summary["scene"]
    factor = 2.0 * summary["layer_thickness"] / scene["flow"]["grain_diameter"]
    assert scene["aggregate"]["layer_thickness"] == "grain"
    assert summary["layer_thickness"] == 2.0 * scene["aggregate"]["grain_radius"]
    assert text["layer_mm"] == four(summary["layer_thickness"] * 1e3)
    assert text["diameter_rate"] == four(summary["diameter_rate"])
    assert summary["diameter_rate"] == pytest.approx(factor * summary["erosion_rate"],
                                                     rel=1e-15)
    assert text["diameter_rate_ci"] == tuple(four(v) for v in summary["diameter_rate_ci"])
    assert summary["units"]["diameter_rate"] == "flow grain diameters/revolution"
    # the chain from E_s to E: each step's ratio and the rate it arrives at, as the summary says
    assert text["chain_start"] == four(summary["erosion_rate_analytic"])
    for (ratio, _step, rate), (key, rate_key) in zip(text["chain"], STEPS):
        assert ratio == four(summary["analytic_ratios"][key])
        assert rate == four(summary[rate_key])
    r = summary["regime"]
    assert text["regime"] == (four(r["mean_force_over_threshold"]),
                              four(r["exceedance_probability"]))
    # the slow ruptures: a share of the grains and of E (quasi-static), and of E_s, each named
    three = "{:.3g}".format
    tau_ms, grains, of_e, of_es = text["slow"]
    assert tau_ms == three(summary["correlation_time"] * 1e3)
    assert of_es == three(100 * r["slow_rupture_fraction"])
    if summary["mode"] == "quasi-static":
        assert grains == three(100 * summary["slow_rupture_share_of_grains"])
        assert of_e == three(100 * summary["slow_rupture_share_of_e"])
        assert float(of_e) < float(grains)  # slow grains weigh little in E
        assert float(text["z_exact"]) == pytest.approx(abs(summary["monte_carlo_z"]), rel=0.05)
    else:
        assert grains is None and of_e is None and text["z_exact"] is None
    assert text["warnings"] == summary["warnings"]
    # the aggregate's life: D0 T / (2 ell E), as the summary says
    assert text["initial_diameter_mm"] == four(scene["aggregate"]["diameter"] * 1e3)
    assert text["depletion_time"] == four(summary["depletion_time"])
    assert text["depletion_revolutions"] == four(summary["depletion_revolutions"])
    t_gone = (scene["aggregate"]["diameter"] * scene["drum"]["period"]
              / (2.0 * summary["layer_thickness"] * summary["erosion_rate"]))
    assert summary["depletion_time"] == pytest.approx(t_gone, rel=1e-12)
    assert summary["units"]["depletion_time"] == "s"
    if summary["mode"] == "time-domain" and summary["aggregate_gone"]:
        assert int(text["gone_in"]) == summary["gone_revolution"] + 1


def test_run_quasi_static_text(tmp_path, capsys):
    out = tmp_path / "qs"
    text = parse_run(run_cli(capsys, ["run", "--grains", "2000", "--out", str(out), "--quiet"]))
    assert text["out"] == str(out) and not text["partial"]
    written = json.loads((out / "summary.json").read_text())
    check_run_text(text, written)
    # the same run with --json: the same seed gives the same E
    again = json.loads(run_cli(capsys, ["run", "--grains", "2000", "--out", str(tmp_path / "j"),
                                        "--quiet", "--json"]))
    assert again["erosion_rate"] == written["erosion_rate"] and again["seed"] == 0
    check_run_text(text, again)
    # the standard set-up's numbers: E_s(summed) below E_s(exact), E near E_s(exact)
    assert float(text["analytic"]) < float(text["analytic_exact"])
    assert 0.8 < float(text["ratio_exact"]) < 1.25


def test_run_interrupted_text(tmp_path, capsys, monkeypatch):
    import mcerosion.surface.quasi_static as mc

    real, calls = mc.rupture_time, []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(mc, "rupture_time", interrupted)
    monkeypatch.setattr(mc, "SOLVE_GRAINS", 1000)  # one rupture solve per batch
    out = tmp_path / "cut"
    text = parse_run(run_cli(capsys, ["run", "--grains", "4000", "--batch-size", "1000",
                                      "--out", str(out), "--quiet"], code=130))
    assert text["partial"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is True and summary["grains"] == 2000
    check_run_text(text, summary)


def test_run_time_domain_text(tmp_path, capsys):
    out = tmp_path / "td"
    argv = ["run", "--mode", "time-domain", "--sites", "4", "--quiet"]
    text = parse_run(run_cli(capsys, [*argv, "--out", str(out)]))
    assert text["mode"] == "time-domain" and text["out"] == str(out)
    check_run_text(text, json.loads((out / "summary.json").read_text()))
    again = json.loads(run_cli(capsys, [*argv, "--out", str(tmp_path / "j"), "--json"]))
    assert again["sites"] == 4 and again["revolutions"] == 1
    check_run_text(text, again)


# --------------------------------------------------------------------------------------------
# fit
# --------------------------------------------------------------------------------------------
FITTED = re.compile(rf"^Fitted mean force of the standard flow \((summed|exact) rupture time, "
                    rf"(\d+) rows\): F = {NUMBER} \+- {NUMBER} N$")
CHI2 = re.compile(rf"^chi2 = {NUMBER} for (\d+) degrees of freedom \(reduced {NUMBER}\); "
                  rf"bootstrap 68 % interval \[{NUMBER}, {NUMBER}\] N$")


def test_fit_text(tmp_path, capsys):
    out = tmp_path / "fit"
    lines = run_cli(capsys, ["fit", "examples/synthetic_erosion.csv", "--out",
                             str(out)]).splitlines()
    assert len(lines) == 3, lines
    fitted, chi2 = FITTED.match(lines[0]), CHI2.match(lines[1])
    assert fitted and chi2, lines
    doc = json.loads((out / "fit.json").read_text())
    assert fitted[1] == doc["model"] == "summed"
    assert int(fitted[2]) == len(doc["rows"]) == 12
    assert fitted[3] == f"{doc['reference_mean_force_N']:.4g}"
    assert fitted[4] == f"{doc['reference_mean_force_error_N']:.2g}"
    assert chi2[1] == f"{doc['chi2']:.3g}" and int(chi2[2]) == doc["dof"] == 11
    assert chi2[3] == f"{doc['reduced_chi2']:.3g}"
    low, high = doc["bootstrap"]["interval_68_N"]
    assert (chi2[4], chi2[5]) == (f"{low:.4g}", f"{high:.4g}")
    assert float(chi2[4]) < float(fitted[3]) < float(chi2[5])
    # the synthetic data were made with F = 6e-5 N and 5 % errors
    assert float(fitted[3]) == pytest.approx(6e-5, rel=0.02)
    assert lines[2] == f"wrote {out / 'fit.json'}, " + ", ".join(
        str(out / name) for name in doc["figures"])
    assert all((out / name).stat().st_size > 1000 for name in doc["figures"])


# --------------------------------------------------------------------------------------------
# validate, figures, bench solvers: the command line around a stubbed study
# --------------------------------------------------------------------------------------------
STUDIES = {
    "validate": (["validate"], "studies.validation", "main_validate", "mcerosion-validation"),
    "figures": (["figures"], "studies.paper_figures", "main_figures", "mcerosion-figures"),
    "bench solvers": (["bench", "solvers"], "studies.solver_benchmark", "main_bench_solvers",
                      "mcerosion-bench"),
}


def stub(monkeypatch, module: str, name: str, body):
    calls = []

    def fake(**kwargs):
        calls.append(kwargs)
        return body(**kwargs)

    monkeypatch.setattr(importlib.import_module(f"mcerosion.{module}"), name, fake)
    return calls


@pytest.mark.parametrize("command", list(STUDIES))
def test_study_text_passes_through_unchanged(command, tmp_path, capsys, monkeypatch):
    argv, module, name, default_out = STUDIES[command]
    monkeypatch.chdir(tmp_path)
    text = f"{command}: 3 of 4 checks\n  FAIL: something\nwrote {default_out}/report.md\n"
    calls = stub(monkeypatch, module, name, lambda **kw: print(text, end="") or 0)
    assert cli.main(argv) == 0
    out, err = capsys.readouterr()
    assert out == text and err == ""  # nothing added, nothing reformatted
    executor = ({"executor": "local", "scheduler": None, "workers": None}
                if command in ("validate", "figures") else {})
    assert calls == [{"out": default_out, "quick": False, **executor}]
    assert not (tmp_path / default_out).exists()  # the folder is the study's to create
    # --quick and --out reach the study; its exit status is the command's
    stub(monkeypatch, module, name, lambda **kw: print("partial") or 1)
    assert cli.main([*argv, "--quick", "--out", "elsewhere"]) == 1
    assert capsys.readouterr().out == "partial\n"


@pytest.mark.parametrize("command", list(STUDIES))
@pytest.mark.parametrize("error, code, message", [
    (ValueError("sizes = 'huge' is not allowed"), 2,
     "mcerosion: error: sizes = 'huge' is not allowed"),
    (KeyboardInterrupt(), 130, "mcerosion: interrupted"),
])
def test_study_failures_are_one_line(command, error, code, message, tmp_path, capsys,
                                     monkeypatch):
    argv, module, name, _ = STUDIES[command]

    def fail(**kwargs):
        print("started")
        raise error

    stub(monkeypatch, module, name, fail)
    assert cli.main([*argv, "--out", str(tmp_path / "o")]) == code
    out, err = capsys.readouterr()
    assert out == "started\n"  # what the study printed before stays
    assert err.splitlines() == [message] and "Traceback" not in err


def test_study_refuses_a_folder_with_results_before_it_starts(tmp_path, capsys, monkeypatch):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "solvers.json").write_text("{}")
    calls = stub(monkeypatch, "studies.solver_benchmark", "main_bench_solvers", lambda **kw: 0)
    assert cli.main(["bench", "solvers", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and calls == []
    (line,) = captured.err.splitlines()
    assert line.startswith("mcerosion: error:") and "solvers.json" in line and "--force" in line
