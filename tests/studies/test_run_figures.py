"""The figures of the studies can be read, and tell the truth: ``mcerosion run``'s figures
(mcerosion.studies.run_report) on fake results, D(t) in both modes, extreme inputs; the paper's
figures, the fit's and the solver benchmark's on small fake inputs. No Monte Carlo run, no jax
compilation."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import mcerosion
from mcerosion.output import plots
from mcerosion.studies import run_report
from mcerosion.studies.paper_figures.plot import plot_figures

plt = plots.pyplot()
QS_FILES = ["erosion_rate_convergence.png", "rupture_times.png", "diameter.png"]
TD_FILES = ["diameter.png", "layers.png"]


@pytest.fixture(scope="module")
def scene():
    return mcerosion.default_scene()


@pytest.fixture(autouse=True)
def _close_all():
    yield
    plt.close("all")


def quasi_static(e=714.0, ci=(706.4, 721.4), times=None, convergence=None, grains=20_000):
    rng = np.random.default_rng(1)
    if times is None:
        times = np.exp(rng.normal(np.log(5e-3), 1.0, 2000))
    if convergence is None:
        convergence = [(4096 * k, e * (1 + 0.02 / k), 7.0 / math.sqrt(k)) for k in range(1, 6)]
    times = np.asarray(times, dtype=float)
    return SimpleNamespace(erosion_rate=e, erosion_rate_ci=ci, convergence=convergence,
                           rupture_times=times, forces=np.full(times.shape, 1e-4),
                           sampling="tail", grains=grains)


def time_domain(scene, e=667.0, ci=(655.9, 678.7), sites=16, revolutions=3, layers=None):
    if layers is None:
        rng = np.random.default_rng(2)
        layers = rng.poisson(max(e, 0.0), size=(sites, revolutions))
    layers = np.asarray(layers)
    period = scene.drum.period
    cum = np.cumsum(layers.mean(axis=0)) if layers.size else np.zeros(layers.shape[1])
    diameter = np.maximum(
        scene.aggregate.diameter - 2.0 * scene.aggregate.layer_thickness_value * cum, 0.0)
    return SimpleNamespace(erosion_rate=e, erosion_rate_ci=ci, layers=layers,
                           times=period * np.arange(1, layers.shape[1] + 1),
                           diameter=diameter, period=period)


def saved(tmp_path, plot, *args):
    """Run a ``plot_*`` function; its file names and the figures it saved."""
    with plots.record_figures() as figs:
        names = plot(tmp_path, *args)
    for name in names:
        assert (Path(tmp_path) / name).stat().st_size > 1000
    assert set(names) == set(figs)
    return names, figs


def unsaved(monkeypatch, module, name="close_figure"):
    """Figures that ``module`` would save, kept by file name instead (their files are tested
    elsewhere; saving is the slow part)."""
    figs = {}

    def keep(fig, *where):
        figs[Path(where[-1]).name] = fig
        return Path(where[-1]).name

    monkeypatch.setattr(module, name, keep)
    return figs


def assert_all_legible(figs):
    problems = {name: plots.legibility_problems(fig) for name, fig in figs.items()}
    assert problems == {name: [] for name in figs}


def by_gid(fig, gid):
    return [a for ax in fig.axes for a in list(ax.lines) + list(ax.collections)
            if a.get_gid() == gid]


# --------------------------------------------------------------------------------------------
# depletion time and the D(t) line
# --------------------------------------------------------------------------------------------
def _t_gone(scene, e):
    return run_report.depletion_time(scene.aggregate.diameter, e, scene.drum.period,
                                     layer_thickness=scene.aggregate.layer_thickness_value)


def test_depletion_time():
    def t_gone(e):
        return run_report.depletion_time(0.03, e, 24.0, layer_thickness=3e-4)

    # one layer of thickness ell takes 2 ell off the diameter: t_gone = D0 T / (2 ell E)
    assert t_gone(714.0) == pytest.approx(0.03 * 24.0 / (2.0 * 3e-4 * 714.0), rel=1e-12)
    assert t_gone(0.0) == math.inf
    assert t_gone(-1.0) == math.inf
    assert t_gone(math.inf) == 0.0
    assert math.isnan(t_gone(math.nan))
    assert t_gone(1e-320) == math.inf  # overflows


def test_depletion_time_and_diameter_history_refuse_the_former_signature():
    """The former ``(D0, d, E, T)`` and ``(D0, d, layers)``: an error, never a reading of
    ``d`` as ``E`` or of ``E`` as the period."""
    from mcerosion.surface.estimators import diameter_history

    with pytest.raises(TypeError, match="keyword layer_thickness"):
        run_report.depletion_time(0.03, 3e-4, 714.0, 24.0)
    with pytest.raises(TypeError, match="keyword layer_thickness"):
        run_report.depletion_time(0.03, 714.0, 24.0)
    with pytest.raises(TypeError, match="keyword layer_thickness"):
        diameter_history(0.03, 3e-4, [1.0, 2.0])
    with pytest.raises(TypeError, match="keyword layer_thickness"):
        diameter_history(0.03, [1.0, 2.0])
    for bad in (0.0, -1e-4, math.nan, math.inf, "grain", True):
        with pytest.raises(ValueError, match=r"layer_thickness = .* is not allowed"):
            diameter_history(0.03, [1.0], layer_thickness=bad)
    np.testing.assert_array_equal(
        diameter_history(0.03, [0.0, 10.0, 1e6], layer_thickness=2e-4),
        [0.03, 0.03 - 2.0 * 2e-4 * 10.0, 0.0])


def test_diameter_line_stops_at_zero_at_the_depletion_time(scene):
    t, d = run_report.diameter_line(scene, 714.0)
    t_gone = _t_gone(scene, 714.0)
    assert t[0] == 0.0 and d[0] == scene.aggregate.diameter
    assert t[-1] == pytest.approx(t_gone, rel=1e-2) and d[-1] == 0.0
    assert np.all(d >= 0.0) and np.all(np.diff(d) < 0)
    for e in (0.0, -3.0, math.nan, math.inf):
        assert run_report.diameter_line(scene, e) is None


# --------------------------------------------------------------------------------------------
# the run figures
# --------------------------------------------------------------------------------------------
def test_quasi_static_figures_are_legible(tmp_path, scene):
    names, figs = saved(tmp_path, run_report.plot_quasi_static, quasi_static(), scene,
                        437.0, 710.0)
    assert names == QS_FILES
    assert_all_legible(figs)


def test_time_domain_figures_are_legible(tmp_path, scene):
    names, figs = saved(tmp_path, run_report.plot_time_domain, time_domain(scene), scene)
    assert names == TD_FILES
    assert_all_legible(figs)


def test_rupture_times_mark_the_correlation_time(scene):
    fig = run_report.figure_rupture_times(quasi_static(), scene)
    tau = scene.flow.correlation_time
    marks = [line for line in fig.axes[0].lines if np.allclose(line.get_xdata(), tau)]
    assert len(marks) == 1 and "τ_c = 10 ms" in marks[0].get_label().replace("$\\tau_c$",
                                                                              "τ_c")


def test_diameter_figure_never_below_zero_and_ends_at_t_gone(scene):
    e = 714.0
    fig = run_report.figure_diameter(scene, e, (706.4, 721.4))
    (line,) = by_gid(fig, "diameter-line")
    t, d = line.get_xdata(), line.get_ydata()
    t_gone = _t_gone(scene, e)
    assert t_gone == pytest.approx(0.03 * 24.0 / (2 * 3e-4 * e), rel=1e-12)  # ell = 2 r
    assert np.all(d >= 0.0) and d[-1] == 0.0
    assert t[-1] == pytest.approx(t_gone, rel=1e-2)
    (gone,) = by_gid(fig, "diameter-gone")
    assert np.allclose(gone.get_xdata(), t_gone)
    assert "aggregate gone at t = 1.68 s (= 0.07 revolutions)" in gone.get_label()
    (band,) = by_gid(fig, "diameter-band")
    v = np.concatenate([p.vertices for p in band.get_paths()])
    assert np.all(v[:, 1] >= 0.0) and v[:, 0].max() <= 1.01 * _t_gone(scene, 706.4)
    assert fig.axes[0].get_xlim()[1] < 1.1 * v[:, 0].max()  # no long flat line at D = 0
    assert plots.legibility_problems(fig) == []


def test_both_modes_draw_the_same_diameter(scene):
    e, ci = 714.0, (706.4, 721.4)
    qs = run_report.figure_diameter(scene, e, ci, mode="quasi-static")
    # a slow erosion: revolutions' points lie on the line
    td_result = time_domain(scene, e=e, ci=ci)
    td = run_report.figure_diameter(scene, e, ci, mode="time-domain", times=td_result.times,
                                    diameter=td_result.diameter)
    for gid in ("diameter-line", "diameter-gone"):
        (a,), (b,) = by_gid(qs, gid), by_gid(td, gid)
        np.testing.assert_array_equal(a.get_xydata(), b.get_xydata())
        assert (a.get_color(), a.get_linestyle(), a.get_label()) == (
            b.get_color(), b.get_linestyle(), b.get_label())
    (a,), (b,) = by_gid(qs, "diameter-band"), by_gid(td, "diameter-band")
    for pa, pb in zip(a.get_paths(), b.get_paths()):
        np.testing.assert_array_equal(pa.vertices, pb.vertices)
    assert (qs.axes[0].get_xlabel(), qs.axes[0].get_ylabel()) == (
        td.axes[0].get_xlabel(), td.axes[0].get_ylabel())
    assert qs.axes[0].get_ylim() == td.axes[0].get_ylim()
    assert not by_gid(qs, "diameter-points")


def test_diameter_figure_takes_the_runs_layer_thickness_with_mixed_sizes(tmp_path):
    """With mixed sizes D(t) uses the run's layer thickness by volume (RunResult), so that its
    depletion time is summary.json's, not the median grain's 2 r."""
    from mcerosion.physics.sizes import layer_thickness_by_volume
    from mcerosion.studies.run import RunResult

    poly = mcerosion.default_scene().replace({"aggregate.size_distribution": "uniform"})
    d = np.array([2.2e-4, 3.0e-4, 3.8e-4])
    w, e_nodes = np.array([0.3, 0.4, 0.3]), np.array([1500.0, 700.0, 350.0])
    mc = SimpleNamespace(**vars(quasi_static(e=600.0, ci=(590.0, 610.0))), node_diameters=d,
                         node_weights=w, node_rates=e_nodes)
    run = RunResult(poly, "quasi-static", mc, 600.0, 600.0)
    ell = run.layer_thickness
    # independently: sum p d^3 / sum s d^2 with s = (p / E) normalised (steady surface)
    s = (w / e_nodes) / np.sum(w / e_nodes)
    assert ell == pytest.approx(np.sum(w * d**3) / np.sum(s * d**2), rel=1e-12)
    assert ell == pytest.approx(layer_thickness_by_volume("steady", d, w, e_nodes), rel=0)
    assert abs(ell / poly.aggregate.layer_thickness_value - 1.0) > 0.05
    fig = run_report.figure_diameter(poly, 600.0, (590.0, 610.0), layer_thickness=ell)
    (gone,) = by_gid(fig, "diameter-gone")
    assert np.allclose(gone.get_xdata(), run.depletion_time, rtol=1e-12)
    (line,) = by_gid(fig, "diameter-line")
    assert line.get_xdata()[-1] == pytest.approx(run.depletion_time, rel=1e-12)
    assert f"layer ℓ = {ell * 1e3:.3g} mm" in fig.axes[0].get_title()
    # default: the scene's value, as before
    t_old, _ = run_report.diameter_line(poly, 600.0)
    t_new, _ = run_report.diameter_line(poly, 600.0, layer_thickness=ell)
    assert t_old[-1] == pytest.approx(_t_gone(poly, 600.0), rel=1e-12)
    assert t_new[-1] / t_old[-1] == pytest.approx(poly.aggregate.layer_thickness_value / ell,
                                                  rel=1e-12)
    # plot_quasi_static hands it to the D(t) figure
    with plots.record_figures() as figs:
        run_report.plot_quasi_static(tmp_path, mc, poly, 437.0, 710.0, layer_thickness=ell)
    (gone,) = by_gid(figs["diameter.png"], "diameter-gone")
    assert np.allclose(gone.get_xdata(), run.depletion_time, rtol=1e-12)
    for bad in (0.0, -1e-4, math.nan, math.inf):
        with pytest.raises(ValueError, match=r"layer_thickness = .* is not allowed"):
            run_report.diameter_line(poly, 600.0, layer_thickness=bad)


def test_time_domain_points_stop_at_the_first_zero(scene):
    # D0 / (2 ell) = 50 layers (ell = 2 r = 300 um): gone during the fourth revolution
    layers = np.full((4, 6), 15)
    res = time_domain(scene, e=15.0, ci=(14.5, 15.5), layers=layers)
    assert np.sum(res.diameter == 0.0) == 3
    fig = run_report.figure_diameter(scene, res.erosion_rate, res.erosion_rate_ci,
                                     mode="time-domain", times=res.times, diameter=res.diameter)
    (pts,) = by_gid(fig, "diameter-points")
    d = pts.get_ydata()
    assert d.size == 5 and d[-1] == 0.0 and np.all(d[:-1] > 0)  # D0, 3 revolutions, first 0
    (line,) = by_gid(fig, "diameter-line")
    # the simulated points lie on the line D0 - 2 ell E t/T
    np.testing.assert_allclose(np.interp(pts.get_xdata()[:-1], line.get_xdata(),
                                         line.get_ydata()), d[:-1], rtol=1e-9)
    assert plots.legibility_problems(fig) == []


# --------------------------------------------------------------------------------------------
# extreme inputs write their files
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs", [
    # no erosion; a single rupture time; one batch
    {"e": 0.0, "ci": (0.0, 0.0), "times": [4e-3], "convergence": [(4096, 0.0, 0.0)]},
    # no estimate; no finite rupture time; no batch
    {"e": math.nan, "ci": (math.nan, math.nan), "times": [np.inf, np.nan, np.inf],
     "convergence": []},
    # infinite E, no interval; rupture times over 600 decades; a batch without a number
    {"e": math.inf, "ci": None, "times": np.logspace(-300, 300, 500),
     "convergence": [(4096, math.nan, math.nan)]},
])
def test_extreme_quasi_static_inputs_write_files(tmp_path, scene, kwargs):
    names, figs = saved(tmp_path, run_report.plot_quasi_static, quasi_static(**kwargs), scene,
                        437.0, 710.0)
    assert names == QS_FILES
    assert_all_legible(figs)


@pytest.mark.parametrize("kwargs", [
    {"e": 0.0, "ci": (0.0, 0.0), "layers": np.zeros((4, 2), int)},
    {"e": 667.0, "ci": (math.nan, math.nan), "sites": 1},   # one site: no CI
    {"e": math.nan, "ci": (math.nan, math.nan), "layers": np.zeros((0, 3), int)},
])
def test_extreme_time_domain_inputs_write_files(tmp_path, scene, kwargs):
    names, figs = saved(tmp_path, run_report.plot_time_domain, time_domain(scene, **kwargs),
                        scene)
    assert names == TD_FILES
    assert_all_legible(figs)


def test_more_extreme_inputs_draw(scene):
    """The figures themselves (not saved, to keep the tests fast) of more odd inputs."""
    figs = {
        "an interval of nan": run_report.figure_diameter(scene, 714.0, (math.nan, math.nan)),
        "an interval that holds 0": run_report.figure_diameter(scene, 5.0, (-3.0, 13.0)),
        "all rupture times equal": run_report.figure_rupture_times(
            quasi_static(times=[2e-3] * 50), scene),
        "no grain kept": run_report.figure_rupture_times(quasi_static(times=[]), scene),
        "all layers equal": run_report.figure_layers(
            time_domain(scene, e=5.0, ci=(5.0, 5.0), layers=np.full((3, 2), 5)), scene),
        "1e300 layers": run_report.figure_layers(
            time_domain(scene, e=1e300, ci=(1e299, 2e300), layers=np.full((2, 2), 1e300)),
            scene),
        "no finite analytic rate": run_report.figure_convergence(quasi_static(), scene, 0.0,
                                                                 math.inf),
        "nan and 1e300 analytic rates": run_report.figure_convergence(quasi_static(), scene,
                                                                      math.nan, 1e300),
    }
    assert_all_legible(figs)


# --------------------------------------------------------------------------------------------
# the paper's figures, on fake numbers
# --------------------------------------------------------------------------------------------
def _family(label, parameter, n=6, mc=(1, 4), offset=0.0):
    points = []
    for i, t in enumerate(np.linspace(0.0, 1.0, n)):
        e = 10.0 ** (3.0 - 2.0 * t + offset)
        p = {"gamma_cos_theta": 0.02 + 0.05 * t, "viscosity": 10.0 ** (-3 + 4 * t),
             "rupture_distance_ratio": 0.18 + 0.2 * t, "flow_grain_density": 1000 + 6900 * t,
             "flow_grain_diameter": 2e-4 * 6.5 ** t, "capillary_force": (70 + 170 * t) * 1e-6,
             "x_cap": 0.5 + 10 * t + offset, "x_threshold": 0.5 + 8.5 * t + offset,
             "E_summed": 0.6 * e, "E_exact": e, "rescaled_summed": 0.6 * e,
             "rescaled_exact": e, "master_cap_summed": 0.6 * math.exp(-10 * t),
             "master_cap_exact": math.exp(-10 * t), "master_th_exact": math.exp(-8 * t)}
        if i in mc:
            for key in ("E", "rescaled", "master_cap", "master_th"):
                y = p[f"{key}_exact"] * 1.01
                p[f"{key}_mc"] = y
                p[f"{key}_mc_ci"] = [0.99 * y, 1.01 * y]
        points.append(p)
    return {"label": label, "parameter": parameter, "points": points}


def fake_figure_data():
    return {
        "surface_tension": {f"eta{k}": _family(f"eta = {k} mPa s", "liquid.surface_tension",
                                               offset=0.1 * k) for k in (10, 20)},
        "viscosity": {"glass-200-400": _family("flow: glass 200-400 um", "liquid.viscosity"),
                      "glass-800-1000": _family("flow: glass 0.8-1 mm", "liquid.viscosity",
                                                offset=0.5)},
        "liquid_content": {"silicone-v100": _family("silicone oil V100",
                                                    "aggregate.liquid_content"),
                           "weg": _family("water-ethylene glycol", "aggregate.liquid_content",
                                          offset=0.3)},
        "flow_density": {"v100-500um": _family("500 um beads, V100", "flow.grain_density")},
        "flow_diameter": {f"v{k}": _family(f"glass beads, V{k}", "flow.grain_diameter",
                                           offset=-0.4 * i)
                          for i, k in enumerate((10, 100, 1000))},
        "liquids": {"table-ii": _family("the paper's liquids (Table II)", "liquid.name",
                                        n=9, mc=(1, 4, 7))},
    }


def test_paper_figures_are_legible(tmp_path, monkeypatch):
    from mcerosion.studies.paper_figures import plot as paper_plot

    figs = unsaved(monkeypatch, paper_plot)
    names = plot_figures(fake_figure_data(), tmp_path)
    assert len(names) == 6 and set(names) == set(figs)
    assert_all_legible(figs)
    texts = " ".join(t.get_text() for fig in figs.values() for leg in fig.legends
                     for t in leg.texts)
    assert "surface_tension:" not in texts and "eta =" not in texts and " um" not in texts
    assert "silicone oil V100" in texts and "Monte Carlo" in texts


# --------------------------------------------------------------------------------------------
# the fit's figure and the solver benchmark's
# --------------------------------------------------------------------------------------------
def test_fit_figure_is_legible(tmp_path, monkeypatch):
    from mcerosion.studies import fitting
    from mcerosion.studies.fitting import report
    from mcerosion.studies.fitting.report import plot_fit

    figs = unsaved(monkeypatch, report)
    base = mcerosion.default_scene()
    header = ["liquid.viscosity", "erosion_rate", "erosion_rate_error"]
    rows = []
    for k, eta in enumerate((0.01, 0.1, 1.0)):
        sc = base.replace({"liquid.viscosity": eta, "flow.mean_force": "bagnold"})
        e = math.exp(fitting.RowModel(sc, "summed")(6e-5)) * (1.0 + 0.03 * (k - 1))
        rows.append([str(eta), repr(e), repr(0.05 * e)])
    data = fitting.parse_erosion_table(header, rows)
    fit = fitting.fit_mean_force(data, model="summed", bootstrap=0)
    assert plot_fit(tmp_path, data, fit) == ["fit.png"]
    assert_all_legible(figs)
    title = figs["fit.png"]._suptitle.get_text()
    assert plots.format_uncertain(fit.mean_force, fit.mean_force_error, "N") in title
    labels = [ax.get_xlabel() for ax in figs["fit.png"].axes]
    assert "liquid viscosity η [Pa s]" in labels


def test_solver_benchmark_figure_is_legible(tmp_path, monkeypatch):
    from mcerosion.studies.solver_benchmark import report
    from mcerosion.studies.solver_benchmark.report import plot_problem

    figs = unsaved(monkeypatch, report, "save_figure")
    records = []
    for k, solver in enumerate(("rodas4", "scipy-Radau", "scipy-LSODA", "sundials-CVODE",
                                "kvaerno5", "tsit5", "dopri5", "bosh3")):
        for prec in ("float64", "float32") if solver == "rodas4" else ("float64",):
            for j, rtol in enumerate((1e-4, 1e-6, 1e-8, 1e-10)):
                failed = solver in ("tsit5", "bosh3")
                records.append({"problem": "v100-willett", "solver": solver, "family": "x",
                                "precision": prec, "rtol": rtol,
                                "status": "failed" if failed else "ok",
                                "reason": "step limit reached" if failed else "",
                                "error": rtol * 10.0 ** (1 - k % 3),
                                "time_per_solve": 1e-5 * 10.0 ** (k + 0.3 * j)})
    records.append({"problem": "v100-willett", "solver": "summed", "family": "reduced",
                    "precision": "float64", "rtol": None, "status": "ok", "reason": "",
                    "error": 0.3, "time_per_solve": 3e-6})
    result = SimpleNamespace(records=records, config=SimpleNamespace(n_batch=64))
    plot_problem(result, "v100-willett", str(tmp_path / "wp_v100-willett.png"))
    assert set(figs) == {"wp_v100-willett.png"}
    assert_all_legible(figs)
