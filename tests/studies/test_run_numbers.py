"""Every number ``mcerosion run`` shows is true or says why not (issue 27, items 2, 8 and 9).

- A Monte Carlo ``E`` that disagrees with the exact-time ``E_s`` of the same model by more than
  5 standard errors warns, in the printout and in ``summary["warnings"]``.
- The printout gives one quantity per name (``E``, the diameter rate ``E_D``) and names the two
  shares of slow ruptures (of the grains, of ``E``) as ``rupture_times.png`` does.
- An exact rate that float64 cannot compute says so (with its bound) instead of printing 0; a
  run whose grains failed says how many and why, and gives no ``E`` where they could move it
  beyond its interval; an exposure that underflows is refused naming ``drum.period`` and
  ``drum.erosion_angle``; capped time-domain segments warn in the summary, and no interval
  reaches below 0.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest

import mcerosion
from mcerosion import cli
from mcerosion.cli import run_text
from mcerosion.grain.status import Status
from mcerosion.studies import run as run_module
from mcerosion.studies.run import AGREEMENT_LIMIT, RunResult
from mcerosion.surface import quasi_static
from mcerosion.surface.time_domain import TimeDomainResult


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module")
def default_run():
    """The default scene, 3000 grains, tail sampling."""
    return mcerosion.run(mcerosion.default_scene(), grains=3000, seed=5)


# --------------------------------------------------------------------------------------------
# Item 2: the lattice refused where it cannot sample the law; disagreement beyond 5 SE warns
# --------------------------------------------------------------------------------------------
def test_lattice_with_the_exponential_tail_law_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    code = cli.main(["run", "--sampling", "lattice", "--set",
                     'flow.force_law="exponential-tail"', "--grains", "20000",
                     "--out", str(out), "--quiet"])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    line = one_line(captured.err)
    assert "sampling = 'lattice' (--sampling lattice) is not allowed with flow.force_law = " \
           "'exponential-tail'" in line
    assert not (out / "summary.json").exists()


def test_an_agreeing_run_does_not_warn(default_run):
    summary = default_run.to_summary()
    z = summary["monte_carlo_z"]
    assert z == default_run.monte_carlo_z and abs(z) < 3  # the same model, agreeing
    assert z == pytest.approx((summary["erosion_rate"] - summary["erosion_rate_analytic_exact"])
                              / summary["erosion_rate_std_error"], rel=1e-12)
    assert not any("disagree" in w for w in summary["warnings"])


def test_a_disagreement_beyond_five_standard_errors_warns(default_run, tmp_path):
    """A Monte Carlo E 6 SE off (made so) warns in the summary, --json and the printout; at
    4.9 SE it does not. The limit detects a relative bias of (5 + 1.645) relative SE with 95 %
    probability (3 % at the default 100 000 grains)."""
    mc = default_run.monte_carlo
    exact = default_run.erosion_rate_analytic_exact
    for offset, warned in ((6.0, True), (-6.0, True), (4.9, False)):
        e = exact + offset * mc.std_error
        shifted = dataclasses.replace(default_run, monte_carlo=dataclasses.replace(
            mc, erosion_rate=e, erosion_rate_ci=(e - 1.96 * mc.std_error,
                                                 e + 1.96 * mc.std_error),
            log10_erosion_rate=math.log10(e)))
        assert shifted.monte_carlo_z == pytest.approx(offset, rel=1e-9)
        summary = json.loads(cli.dumps(shifted.to_summary()))
        found = [w for w in summary["warnings"] if w.startswith("Monte Carlo and analytic")]
        assert bool(found) == warned, summary["warnings"]
        if warned:
            assert f"{offset:+.3g} standard errors" in found[0]
            assert f"limit {AGREEMENT_LIMIT:g}" in found[0]
            assert f"Warning: {found[0]}" in run_text(summary, tmp_path).splitlines()


def test_the_old_lattice_error_would_have_warned(monkeypatch):
    """Were the refusal missing, the 3x error would no longer be silent: the run warns."""
    monkeypatch.setattr(quasi_static, "check_sampling", lambda scene, sampling: sampling)
    monkeypatch.setattr(run_module, "check_sampling", lambda scene, sampling: sampling)
    scene = mcerosion.default_scene().replace({"flow.force_law": "exponential-tail"})
    result = mcerosion.run(scene, grains=1000, sampling="lattice", seed=3)
    assert result.erosion_rate > 2.5 * result.erosion_rate_analytic_exact  # the old error
    assert result.monte_carlo_z > 10
    assert any(w.startswith("Monte Carlo and analytic rate disagree") and "'lattice'" in w
               for w in result.to_summary()["warnings"])


def test_no_agreement_check_without_an_analytic_rate_of_the_same_model(default_run):
    for overrides in ({"model.extraction": "pivot"}, {"aggregate.neighbours": "random"}):
        other = dataclasses.replace(default_run,
                                    scene=default_run.scene.replace(overrides))
        assert not other.same_model_analytic and other.monte_carlo_z is None


# --------------------------------------------------------------------------------------------
# Item 8: one quantity per name; the two shares of slow ruptures named
# --------------------------------------------------------------------------------------------
def test_the_printout_names_each_quantity_once(default_run, tmp_path):
    summary = default_run.to_summary()
    lines = run_text(summary, tmp_path).splitlines()
    assert lines[0].startswith("Monte Carlo E (quasi-static): ")
    assert lines[1].startswith("Diameter rate E_D = 2 ell E / d: ")
    assert f"{summary['diameter_rate']:#.4g}".rstrip(".") in lines[1] and " d/rev" in lines[1]
    # E is the rate in layers/rev, nowhere a second number called E
    assert not any(line.startswith(("E ", "E:", "The paper's E")) for line in lines)
    assert "Diameter rate (the paper's E" not in "\n".join(lines)
    (slow,) = [line for line in lines if line.startswith("Slow ruptures, t_rupt > tau_c = 10 ms")]
    grains, of_e = summary["slow_rupture_share_of_grains"], summary["slow_rupture_share_of_e"]
    of_es = summary["regime"]["slow_rupture_fraction"]
    assert 0 < of_e < grains < 1
    assert f"{100 * grains:.3g} % of the eroded grains (as in rupture_times.png)" in slow
    assert f", {100 * of_e:.3g} % of E," in slow and f"{100 * of_es:.3g} % of E_s" in slow
    (regime,) = [line for line in lines if line.startswith("Regime: ")]
    assert "the paper's picture needs < 1" in regime and "see the Warning" in regime
    (warning,) = [line for line in lines if line.startswith("Warning: ")]
    assert "E and E_s above are still the model's rates" in warning
    (life,) = [line for line in lines if line.startswith("Aggregate: ")]
    assert "; the paper's aggregates last minutes" in life


def test_the_figure_gives_the_share_the_terminal_gives(default_run):
    from mcerosion.studies.run_report import figure_rupture_times

    mc, scene = default_run.monte_carlo, default_run.scene
    grains, of_e = mc.slow_shares(scene.flow.correlation_time_value, scene.drum.exposure)
    # the grain share of the kept grains that broke (tail sampling: equal weights)
    t = mc.rupture_times[mc.grain_status == quasi_static.RUPTURED]
    assert grains == pytest.approx(np.mean(t > scene.flow.correlation_time_value), rel=1e-12)
    fig = figure_rupture_times(mc, scene)
    labels = [line.get_label() for ax in fig.axes for line in ax.get_lines()]
    (label,) = [text for text in labels if "tau_c" in text]
    assert f"{100 * grains:.3g} % of the grains that broke" in label
    assert f"carrying {100 * of_e:.3g} % of E" in label
    import matplotlib.pyplot as plt

    plt.close(fig)


# --------------------------------------------------------------------------------------------
# Item 9: numbers at the edges of float64; failed grains; exposure; time-domain caps
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("overrides", [{"flow.mean_force": 1e-30},
                                       {"flow.grain_diameter": 1e-30}])
def test_an_exact_rate_float64_cannot_compute_says_so(overrides, tmp_path):
    result = mcerosion.run(mcerosion.default_scene().replace(overrides), grains=200)
    summary = json.loads(cli.dumps(result.to_summary()))
    bound = summary["log10_analytic_bound"]["erosion_rate_analytic_exact"]
    assert bound < -1e25  # a finite log10, of an upper bound
    # E's exponent is P(f > F_th)'s: the bound holds it to all printed digits
    assert summary["log10_erosion_rate"] <= bound * (1 - 1e-12)
    (warning,) = [w for w in summary["warnings"] if w.startswith("exact rupture times")]
    assert "F0 / F_th = " in warning and f"at most 10^{bound:.4g}" in warning
    text = run_text(summary, tmp_path)
    assert f"Analytic E_s, exact rupture time:  not computable (at most 10^{bound:.4g}" in text
    assert "rupture time:  0 " not in text and "= 0 (" not in text


def test_failed_grains_are_counted_and_give_no_estimate(tmp_path):
    """surface_tension = 1e30: every grain reaches the step limit; E would have been 0 with a
    CI [0, 0] and no word."""
    scene = mcerosion.default_scene().replace({"liquid.surface_tension": 1e30})
    result = mcerosion.run(scene, grains=100)
    summary = json.loads(cli.dumps(result.to_summary()))
    failures = summary["solver_failures"]
    assert failures["count"] == 100 and failures["share"] == 1.0
    assert failures["statuses"] == {"solver failure: step limit reached": 100}
    assert failures["changes_estimate"] is True and summary["estimate_available"] is False
    (warning,) = [w for w in summary["warnings"] if w.startswith("solver failures")]
    assert "100 of 100 grains (100 %) failed to solve (step limit reached: 100)" in warning
    assert "E cannot be given (exit status 1)" in warning
    lines = run_text(summary, tmp_path).splitlines()
    assert lines[0].startswith("Monte Carlo E (quasi-static): not available")
    assert "not available" in lines[1]
    assert not any(line.startswith("Aggregate: ") for line in lines)


def test_a_few_failed_grains_leave_the_estimate(default_run):
    """Two grains marked failed (made so) of 3000: counted and bounded, E stands."""
    mc = default_run.monte_carlo
    status = mc.grain_status.copy()
    status[:2] = Status.MAX_STEPS
    counts = dict(mc.status)
    counts["ruptured"] -= 2
    counts["solver failure: step limit reached"] = 2
    marked = dataclasses.replace(default_run, monte_carlo=dataclasses.replace(
        mc, grain_status=status, status=counts))
    failures = marked.solver_failures
    assert failures["count"] == 2 and not failures["changes_estimate"]
    assert marked.estimate_available
    bound = 10 ** failures["log10_bound"]
    assert 0 < bound < 1.96 * mc.std_error  # what they could add is inside the CI
    (warning,) = [w for w in marked.warnings if w.startswith("solver failures")]
    assert "2 of 3000 grains" in warning and "E is low by at most that" in warning


def test_the_cli_exits_1_where_no_estimate_can_be_given(tmp_path, capsys):
    code = cli.main(["run", "--set", "liquid.surface_tension=1e30", "--grains", "100",
                     "--out", str(tmp_path / "o"), "--quiet"])
    captured = capsys.readouterr()
    assert code == 1 and "Warning: solver failures: 100 of 100 grains" in captured.out
    assert captured.err.strip().splitlines() == [
        "mcerosion: no estimate of E: 100 grains failed to solve (see the Warning line and "
        "summary.json's solver_failures)"]


def test_an_exposure_below_the_float_range_is_refused(tmp_path, capsys):
    scene = mcerosion.default_scene().replace({"drum.period": 1e-300,
                                               "drum.erosion_angle": 1e-300})
    for call in (lambda: mcerosion.analytic_erosion_rate(scene),
                 lambda: mcerosion.erosion_rate_quasi_static(scene, grains=10),
                 lambda: mcerosion.run(scene, grains=10)):
        with pytest.raises(ValueError) as info:
            call()
        assert str(info.value).startswith("drum.period = 1e-300 s with drum.erosion_angle = "
                                          "1e-300 rad is not allowed: the exposure")
    code = cli.main(["run", "--set", "drum.period=1e-300", "--set", "drum.erosion_angle=1e-300",
                     "--out", str(tmp_path / "o"), "--quiet"])
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert code == 2 and "math domain error" not in line
    assert "drum.period = 1e-300 s with drum.erosion_angle = 1e-300 rad" in line
    # each alone is fine: the product is what underflows
    assert mcerosion.analytic_erosion_rate(
        mcerosion.default_scene().replace({"drum.period": 1e-300})) > 0


def _time_domain(scene, capped: int, ci=(-576.8, 8077.0)) -> TimeDomainResult:
    layers = np.array([[0], [0], [0], [14000]])
    return TimeDomainResult(
        layers=layers, erosion_rate=3500.0, erosion_rate_ci=ci, erosion_rate_std_error=1300.0,
        times=np.array([24.0]), diameter=np.array([0.02]), aggregate_gone=False,
        gone_revolution=None, segments=2400, capped_segments=capped, sites=4, revolutions=1,
        correlation_time=0.01, period=24.0, exposure=6.0)


def test_capped_segments_warn_in_the_summary_and_the_ci_respects_zero(monkeypatch, tmp_path):
    scene = mcerosion.default_scene()

    def fake(*args, **kwargs):  # the simulation's own Python warning, then its result
        warnings.warn("time-domain simulation: 1 segments reached the cap of 10000 ruptures; "
                      "E is a lower bound", RuntimeWarning, stacklevel=2)
        return _time_domain(scene, capped=1)

    monkeypatch.setattr(run_module, "simulate_time_domain", fake)
    monkeypatch.setattr(run_module, "check_time_domain_scene", lambda scene: None)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the Python warning does not escape: it is carried
        result = run_module.run(scene, mode="time-domain", sites=4)
    summary = json.loads(cli.dumps(result.to_summary()))
    (warning,) = [w for w in summary["warnings"] if w.startswith("time-domain segments capped")]
    assert "1 force segment reached the cap of 10000 ruptures" in warning
    assert "E and its 95 % interval are lower bounds" in warning
    assert summary["erosion_rate_ci"] == [0.0, 8077.0] and summary["erosion_rate_ci_clipped"]
    assert summary["diameter_rate_ci"][0] == 0.0 and result.erosion_rate_ci == (0.0, 8077.0)
    text = run_text(summary, tmp_path)
    assert "95 % CI [0, 8077] (lower end clipped at 0: E >= 0)" in text
    assert f"Warning: {warning}" in text
    # an interval above 0 is left as it is
    plain = RunResult(scene, "time-domain", _time_domain(scene, 0, (100.0, 200.0)), 1.0, 1.0)
    assert plain.erosion_rate_ci == (100.0, 200.0) and not plain.ci_clipped
    assert not any(w.startswith("time-domain") for w in plain.warnings)


def test_a_quasi_static_ci_below_zero_is_clipped(default_run):
    mc = default_run.monte_carlo
    wide = dataclasses.replace(default_run, monte_carlo=dataclasses.replace(
        mc, erosion_rate_ci=(-5.0, 2 * mc.erosion_rate)))
    summary = wide.to_summary()
    assert summary["erosion_rate_ci"] == [0.0, 2 * mc.erosion_rate]
    assert summary["erosion_rate_ci_clipped"] is True
    assert default_run.to_summary()["erosion_rate_ci_clipped"] is False
