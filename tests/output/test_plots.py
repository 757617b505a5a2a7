"""The plotting helpers (mcerosion.output.plots): the style, the legibility checker, numbers with
their uncertainty, bins that survive any input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mcerosion
from mcerosion.output import plots

plt = plots.pyplot()


def assert_legible(fig) -> None:
    """The checker the figure tests use: no :func:`mcerosion.output.plots.legibility_problems`."""
    plots.assert_legible(fig)


@pytest.fixture
def close_all():
    yield
    plt.close("all")


# --------------------------------------------------------------------------------------------
# format_uncertain
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("value", "error", "unit", "text"), [
    (5.99612345e-05, 1.8e-07, "N", "(5.996 ± 0.018)e-5 N"),
    (713.94, 3.83, "layers/rev", "713.9 ± 3.8 layers/rev"),
    (713.94, 7.52, "", "713.9 ± 7.5"),
    (1.23456, 0.0996, "", "1.23 ± 0.10"),          # the error rounds up to a new decade
    (12345.6, 78.0, "", "(1.2346 ± 0.0078)e4"),
    (3.0, 120.0, "", "0 ± 120"),                   # value rounded to the error's place
    (-2.5e-8, 3.3e-10, "m", "(-2.500 ± 0.033)e-8 m"),
    (0.0, 0.5, "", "0.00 ± 0.50"),
    (0.0123, 0.00045, "", "0.01230 ± 0.00045"),
    (1e300, 1e299, "", "(1.00 ± 0.10)e300"),
])
def test_format_uncertain_rounds_error_to_two_figures(value, error, unit, text):
    assert plots.format_uncertain(value, error, unit) == text


def test_format_uncertain_odd_errors():
    assert plots.format_uncertain(5.0, 0.0) == "5"
    assert plots.format_uncertain(1.0, math.nan, "N") == "1 ± nan N"
    assert plots.format_uncertain(1.0, math.inf) == "1 ± inf"
    assert plots.format_uncertain(math.inf, 1.0, "N") == "inf N"
    assert plots.format_uncertain(math.nan, 1.0) == "nan"
    assert plots.format_uncertain(2.0, -1.0) == "2"


# --------------------------------------------------------------------------------------------
# bins and values of any input
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("values", [
    [3.0], [3.0, 3.0, 3.0], [1e-300, 1e300], [5e-324], [1.7e308, 1.79e308],
    [np.nan, 2.0, np.inf, -1.0, 0.0], np.logspace(-300, 300, 1000),
])
def test_log_bins_cover_the_values(values):
    edges = plots.log_bins(values, 60)
    x = plots.finite_positive(values)
    assert edges is not None and edges.size >= 2
    assert np.all(np.isfinite(edges)) and np.all(edges > 0) and np.all(np.diff(edges) > 0)
    assert edges[0] <= x.min() and edges[-1] >= x.max()
    counts, _ = np.histogram(x, bins=edges)
    assert counts.sum() == x.size


def test_log_bins_of_nothing_finite():
    assert plots.log_bins([]) is None
    assert plots.log_bins([np.nan, np.inf, -np.inf, 0.0, -3.0]) is None


# --------------------------------------------------------------------------------------------
# names a reader knows
# --------------------------------------------------------------------------------------------
def test_display_names():
    assert plots.display_name("silicone-v100") == "silicone oil V100"
    assert plots.display_name("water") == "water"
    assert plots.display_name("glass-200-400") == "glass beads 200-400 µm"
    assert plots.display_name("willett-full") == "Willett et al. (2000) full fit"
    assert plots.display_name("some-key") == "some key"
    assert plots.parameter_label("liquid.viscosity", "Pa s") == "liquid viscosity η [Pa s]"
    assert "liquid.viscosity" not in plots.parameter_label("liquid.viscosity")


def test_scene_caption_names_presets_and_changes():
    scene = mcerosion.default_scene()
    assert plots.scene_caption(scene) == "glass beads 200-400 µm, silicone oil V100, W = 0.3 %"
    text = plots.scene_caption(scene.replace({"liquid.surface_tension": 0.05,
                                              "flow.grain_diameter": 5e-4}))
    assert "silicone oil V100 with γ = 0.05 N/m" in text and "d = 500 µm" in text


def test_series_styles_are_distinct():
    styles = [plots.series_style(i) for i in range(24)]
    assert len({(s["color"], s["marker"], s["fillstyle"]) for s in styles}) == 24
    assert len({(s["marker"], s["fillstyle"]) for s in styles}) == 24  # apart in grey too
    assert len({s["color"] for s in styles[:12]}) == 12


def test_style_keeps_text_readable(close_all):
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([1, 2, 3], [3, 1, 2], "o-", label="data")
    ax.set_title("title")
    ax.set_xlabel("x")
    ax.legend(loc="upper right")
    assert_legible(fig)


# --------------------------------------------------------------------------------------------
# the legibility checker finds what a reader cannot read
# --------------------------------------------------------------------------------------------
def _problems(fig, word):
    return [p for p in plots.legibility_problems(fig) if word in p]


def test_checker_finds_small_text(close_all):
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([1, 2], [1, 2], "o-", label="a")
    ax.legend(fontsize=6, loc="upper left")
    ax.tick_params(labelsize=7)
    found = _problems(fig, "pt <")
    assert any("legend text 'a'" in p for p in found)
    assert any("tick label" in p for p in found)


def test_checker_finds_series_that_differ_only_in_colour(close_all):
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([0, 1], [0, 1], "o-", color="C0", label="first")
    ax.plot([0, 1], [1, 2], "o-", color="C1", label="second")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    assert _problems(fig, "differ only in colour")
    fig2, ax2 = plt.subplots(figsize=(6, 4))
    ax2.plot([0, 1], [0, 1], "o-", color="C0", label="first")
    ax2.plot([0, 1], [1, 2], "s--", color="C1", label="second")
    ax2.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    assert_legible(fig2)


def test_checker_finds_a_legend_over_data(close_all):
    rng = np.random.default_rng(0)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(rng.random(400), rng.random(400), "o", ms=3, label="cloud")
    ax.legend(loc="center")
    assert _problems(fig, "covers")
    fig2, ax2 = plt.subplots(figsize=(6, 4))
    ax2.plot(rng.random(400), rng.random(400), "o", ms=3, label="cloud")
    ax2.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    assert_legible(fig2)


def test_checker_finds_a_legend_over_a_line(close_all):
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([0, 1], [0, 1], "-", label="diagonal line with a long, long label")
    ax.legend(loc="center")
    assert _problems(fig, "covers")


def test_checker_finds_hidden_error_bars(close_all):
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.errorbar([1, 2, 3], [1, 2, 3], yerr=[1e-4] * 3, fmt="o", ms=6,
                label="Monte Carlo (95 % CI)")
    ax.legend(loc="upper left")
    assert _problems(fig, "hidden by their markers")
    fig2, ax2 = plt.subplots(figsize=(6, 4))
    ax2.errorbar([1, 2, 3], [1, 2, 3], yerr=[1e-4] * 3, fmt="o", ms=6,
                 label="Monte Carlo (95 % CI smaller than the markers)")
    ax2.legend(loc="upper left")
    assert_legible(fig2)
    fig3, ax3 = plt.subplots(figsize=(6, 4))
    c = ax3.errorbar([1, 2, 3], [1, 2, 3], yerr=[0.5] * 3, fmt="o", ms=6,
                     label="Monte Carlo (95 % CI)")
    ax3.legend(loc="upper left")
    assert not plots.errorbars_hidden(c, fig3)
    assert_legible(fig3)


def test_checker_finds_a_faint_band(close_all):
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.fill_between([0, 1], [0, 1], [1, 2], color="0.9", alpha=0.2, label="CI")
    assert _problems(fig, "barely visible")
    fig2, ax2 = plt.subplots(figsize=(6, 4))
    ax2.fill_between([0, 1], [0, 1], [1, 2], color="C0", alpha=0.3, label="CI")
    assert_legible(fig2)


def test_checker_finds_a_clipping_colour_scale(close_all):
    data = np.linspace(0.0, 10.0, 100).reshape(10, 10)
    fig, ax = plt.subplots(figsize=(6, 4))
    im = ax.imshow(data, vmin=2.0, vmax=8.0)
    fig.colorbar(im, ax=ax)
    found = _problems(fig, "colour scale")
    assert len(found) == 2
    fig2, ax2 = plt.subplots(figsize=(6, 4))
    im2 = ax2.imshow(data, vmin=2.0, vmax=8.0)
    fig2.colorbar(im2, ax=ax2, extend="both")
    assert_legible(fig2)


def test_checker_finds_overlapping_text(close_all):
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.text(0.5, 0.5, "first note", transform=ax.transAxes)
    ax.text(0.52, 0.5, "second note", transform=ax.transAxes)
    assert _problems(fig, "overlaps")


def test_record_figures_collects_saved_figures(tmp_path, close_all):
    with plots.record_figures() as figs:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot([1, 2], [1, 2])
        assert plots.close_figure(fig, tmp_path, "a.png") == "a.png"
    assert set(figs) == {"a.png"} and (tmp_path / "a.png").stat().st_size > 1000
    assert_legible(figs["a.png"])
