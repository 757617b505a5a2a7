"""``mcerosion fit`` on data a user may bring: extreme rates refused in one line, no interval
where the rows cannot give one, a byte-order mark read as the encoding it is, and files of many
rows of a few scenes whose model is computed once per scene."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import mcerosion
from mcerosion import cli
from mcerosion.studies import fitting
from mcerosion.studies.fitting import fit as fit_mod
from mcerosion.studies.fitting import report

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _write(path: Path, lines: list[str], encoding: str = "utf-8") -> Path:
    path.write_text("\n".join(lines) + "\n", encoding=encoding)
    return path


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "Warning" not in err
    return lines[0]


def refused(capsys, argv: list[str]) -> str:
    """The one line of a refused command (exit 2, nothing on stdout)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # matplotlib's overflow warnings were the symptom
        assert cli.main(argv) == 2
    out, err = capsys.readouterr()
    assert out == ""
    return one_line(err)


def _model_rates(mean_force: float, rows: list[dict]) -> list[float]:
    base = mcerosion.default_scene()
    return [math.exp(fitting.RowModel(base.replace({**ov, "flow.mean_force": "bagnold"}))(
        mean_force)) for ov in rows]


# --------------------------------------------------------------------------------------------
# rates beyond what float64 and the figure carry: refused in one line
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("cells", "row", "column", "value"), [
    (["0.01,1e300", "0.1,1e-300"], 1, "erosion_rate", "1e300"),
    (["0.01,2", "0.1,1e-300"], 2, "erosion_rate", "1e-300"),
    (["0.01,2,1e-200", "0.1,3,0.1"], 1, "erosion_rate_error", "1e-200"),
    (["0.01,1e50,1e-60", "0.1,3,0.1"], 1, "erosion_rate_error", "1e-60"),
])
def test_extreme_rates_are_refused_in_one_line(tmp_path, capsys, cells, row, column, value):
    header = "liquid.viscosity,erosion_rate" + (",erosion_rate_error" if "error" in column
                                                else "")
    path = _write(tmp_path / "extreme.csv", [header, *cells])
    out = tmp_path / "out"
    line = refused(capsys, ["fit", str(path), "--out", str(out)])
    assert line.startswith(f"mcerosion: error: row {row} (line {row + 1}), column {column!r}: "
                           f"{value!r} is not allowed")
    assert "1e-100" in line and "1e+100" in line
    assert not (out / "fit.json").exists()


def test_rates_at_the_limits_fit_without_warnings(tmp_path, capsys):
    path = _write(tmp_path / "limits.csv", ["liquid.viscosity,erosion_rate", "0.01,1e100",
                                            "0.1,1e-100"])
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cli.main(["fit", str(path), "--out", str(out)]) == 0
    text, err = capsys.readouterr()
    assert err == "" and "F = " in text
    doc = json.loads((out / "fit.json").read_text())
    assert len(doc["rows"]) == 2 and (out / "fit.png").stat().st_size > 1000


# --------------------------------------------------------------------------------------------
# no interval where the rows cannot carry one
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("cells", "free", "what"), [
    (["0.1,100"], [], "1 row and no"),
    (["0.1,100", "0.1,100"], [], "2 rows (1 distinct) and no"),
    (["0.1,100", "0.2,50", "0.2,50"], ["--free", "prefactor"], "3 rows (2 distinct) and no"),
])
def test_too_few_distinct_rows_without_errors_are_refused(tmp_path, capsys, cells, free, what):
    path = _write(tmp_path / "few.csv", ["liquid.viscosity,erosion_rate", *cells])
    line = refused(capsys, ["fit", str(path), "--out", str(tmp_path / "out"), *free])
    assert line.startswith(f"mcerosion: error: data = {str(path)!r}: {what} 'erosion_rate_error' "
                           "column are too few for an uncertainty")
    assert "at least 2 (3 with free = 'prefactor'" in line
    with pytest.raises(ValueError, match="too few for an uncertainty"):
        fitting.fit_mean_force(fitting.read_erosion_csv(path),
                               free=("prefactor",) if free else ())


def test_a_prefactor_on_one_scene_is_refused(tmp_path, capsys):
    path = _write(tmp_path / "one-scene.csv", ["liquid.viscosity,erosion_rate,erosion_rate_error",
                                               "0.1,100,5", "0.1,120,5", "0.1,90,5"])
    line = refused(capsys, ["fit", str(path), "--out", str(tmp_path / "o"), "--free",
                            "prefactor"])
    assert "free = 'prefactor' is not allowed with rows of one scene" in line
    assert "at least 2 different scenes" in line


def test_replicates_of_one_scene_and_one_row_with_its_error_give_an_interval():
    """Two rates of one scene scatter (replicates); one row with its error carries its own."""
    for header, rows in ((["liquid.viscosity", "erosion_rate"], [["0.1", "100"], ["0.1", "130"]]),
                         (["liquid.viscosity", "erosion_rate", "erosion_rate_error"],
                          [["0.1", "100", "5"]])):
        fit = fitting.fit_mean_force(fitting.parse_erosion_table(header, rows), bootstrap=0)
        assert fit.uncertainty_available
        assert math.isfinite(fit.mean_force_error) and fit.mean_force_error > 0
        assert fit.log_error > fit_mod.LN_F_RESOLUTION


def test_rows_on_the_model_to_rounding_print_no_interval(tmp_path, capsys):
    """Rates made by the model itself, without errors: the residuals are the search's rounding,
    no noise to estimate, so the interval is marked not available (never +- 0 or nan)."""
    rows = [{"liquid.viscosity": eta} for eta in (0.01, 0.1, 1.0)]
    rates = _model_rates(6e-5, rows)
    path = _write(tmp_path / "exact.csv", ["liquid.viscosity,erosion_rate"] + [
        f"{ov['liquid.viscosity']},{e!r}" for ov, e in zip(rows, rates)])
    fit = fitting.fit_mean_force(fitting.read_erosion_csv(path))
    assert fit.mean_force == pytest.approx(6e-5, rel=1e-5)
    assert not fit.uncertainty_available and "resolution" in fit.uncertainty_note
    assert math.isnan(fit.mean_force_error) and fit.bootstrap == {}
    out = tmp_path / "out"
    assert cli.main(["fit", str(path), "--out", str(out)]) == 0
    text, err = capsys.readouterr()
    first = text.splitlines()[0]
    assert err == "" and "uncertainty not available" in first
    assert "+-" not in first and "nan" not in first
    assert "no bootstrap" in text
    doc = json.loads((out / "fit.json").read_text())
    assert doc["uncertainty_available"] is False and doc["uncertainty_note"]
    assert doc["reference_mean_force_error_N"] is None and doc["interval_68_N"] == [None, None]


def test_an_interval_is_printed_with_digits_that_tell_its_ends_apart():
    assert report._interval(5.978e-05, 6.01e-05) == "[5.978e-05, 6.01e-05]"
    lo, hi = report._interval(5.99589e-05, 5.99597e-05)[1:-1].split(", ")
    assert lo != hi and float(lo) < float(hi)


def test_a_fit_at_the_search_bound_warns(tmp_path, capsys):
    path = _write(tmp_path / "far.csv", ["liquid.viscosity,erosion_rate", "0.01,1e60",
                                         "0.1,1e59"])
    assert cli.main(["fit", str(path), "--out", str(tmp_path / "o")]) == 0
    text = capsys.readouterr().out
    assert "Warning: the fitted F lies at an end of the search interval" in text


# --------------------------------------------------------------------------------------------
# the file's encoding
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16"])
def test_a_byte_order_mark_is_read_as_its_encoding(tmp_path, encoding):
    lines = (EXAMPLES / "synthetic_erosion.csv").read_text().splitlines()
    marked = fitting.read_erosion_csv(_write(tmp_path / "marked.csv", lines, encoding))
    plain = fitting.read_erosion_csv(EXAMPLES / "synthetic_erosion.csv")
    assert marked.columns == plain.columns and marked.columns[0] == "liquid.viscosity"
    assert marked.overrides == plain.overrides
    assert np.array_equal(marked.rates, plain.rates)


def test_a_file_that_is_no_text_is_refused_in_one_line(tmp_path, capsys):
    path = tmp_path / "latin.csv"
    path.write_bytes("liquid.viscosity,erosion_rate\n0.1,2\n0.2,1 \xb5\n".encode("latin-1"))
    line = refused(capsys, ["fit", str(path), "--out", str(tmp_path / "o")])
    assert f"data = {str(path)!r} is not a UTF-8 or UTF-16 text file" in line


# --------------------------------------------------------------------------------------------
# many rows, few scenes: each scene's model once
# --------------------------------------------------------------------------------------------
def _repeated(path: Path, n: int, scenes: int = 3) -> Path:
    """``n`` rows cycling over the first ``scenes`` rows of the example."""
    lines = (EXAMPLES / "synthetic_erosion.csv").read_text().splitlines()
    body = lines[1:1 + scenes]
    return _write(path, [lines[0]] + [body[i % scenes] for i in range(n)])


def test_ten_thousand_rows_of_three_scenes_compute_three_models(tmp_path, monkeypatch):
    built, calls, replaced = [], [0], [0]

    class Counting(fitting.RowModel):
        def __post_init__(self):
            built.append(self.scene)
            super().__post_init__()

        def log_rate_at_mean_force(self, mean_force):
            calls[0] += 1
            return super().log_rate_at_mean_force(mean_force)

    real_replace = mcerosion.Scene.replace

    def counting_replace(self, overrides):
        replaced[0] += 1
        return real_replace(self, overrides)

    monkeypatch.setattr(mcerosion.Scene, "replace", counting_replace)
    data = fitting.read_erosion_csv(_repeated(tmp_path / "many.csv", 10_000))
    assert replaced[0] == 3  # one scene built per distinct set of scene cells
    assert len(data) == 10_000 and len(data.scene_groups[0]) == 3
    monkeypatch.setattr(fit_mod, "RowModel", Counting)
    fit = fitting.fit_mean_force(data, bootstrap=20)
    assert len(built) == 3 and fit.scenes == 3
    assert calls[0] == 3 * fit.evaluations  # each step: the three scenes' models, once
    # the rows get exactly what a model per row gives
    per_row = [fitting.RowModel(data.scenes[i])(fit.mean_force) for i in range(3)]
    assert np.array_equal(np.log(fit.predictions), np.array(per_row)[np.arange(10_000) % 3])


def test_rows_of_equal_scenes_are_grouped_by_value():
    """Scenes built apart but equal share one model (an ErosionData made by hand)."""
    data = fitting.read_erosion_csv(EXAMPLES / "synthetic_erosion.csv")
    copies = [s.replace({}) for s in data.scenes] + [s.replace({}) for s in data.scenes]
    twice = fitting.ErosionData(columns=data.columns, overrides=data.overrides * 2,
                                rates=np.concatenate([data.rates, data.rates]),
                                errors=np.concatenate([data.errors, data.errors]),
                                lines=data.lines * 2, scenes=copies)
    distinct, index = twice.scene_groups
    assert len(distinct) == 12 and np.array_equal(index, np.tile(np.arange(12), 2))


def test_the_example_fits_as_one_model_per_row_did(tmp_path, capsys):
    """Grouping changes no number: the fitted force, error and chi2 of the shipped example are
    those recorded before it (tests/golden/values.json), and fit.json's rows hold what the
    per-row dicts held, one row a line."""
    golden = json.loads((Path(__file__).resolve().parents[1] / "golden" / "values.json")
                        .read_text())["fit"]["summed"]
    out = tmp_path / "out"
    assert cli.main(["fit", str(EXAMPLES / "synthetic_erosion.csv"), "--out", str(out)]) == 0
    capsys.readouterr()
    text = (out / "fit.json").read_text()
    doc = json.loads(text)
    assert doc["reference_mean_force_N"] == pytest.approx(golden["mean_force"], rel=1e-12)
    assert doc["chi2"] == pytest.approx(golden["chi2"], rel=1e-12)
    data = fitting.read_erosion_csv(EXAMPLES / "synthetic_erosion.csv")
    fit = fitting.fit_mean_force(data)
    for i, row in enumerate(doc["rows"]):
        assert row == {"row": i + 1, "line": i + 2, "overrides": data.overrides[i],
                       "erosion_rate": float(data.rates[i]),
                       "erosion_rate_error": float(data.errors[i]),
                       "erosion_rate_model": float(fit.predictions[i]),
                       "log_residual": float(fit.residuals[i]),
                       "sensitivity_dlnE_dlnF": float(fit.sensitivities[i]),
                       "mean_force_N": float(fit.row_mean_forces[i])}
    assert text.count('\n    {"row": ') == len(data)


def test_a_large_file_shows_progress_on_stderr(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(report, "PROGRESS_BYTES", 1)
    path = _repeated(tmp_path / "many.csv", 3000)
    assert cli.main(["fit", str(path), "--out", str(tmp_path / "o")]) == 0
    text, err = capsys.readouterr()
    lines = err.splitlines()
    assert len(lines) == 3 and all(x.startswith("mcerosion fit: ") for x in lines)
    assert "read 3000 rows of 3 distinct scenes" in lines[1]
    assert text.splitlines()[0].startswith("Fitted mean force")
