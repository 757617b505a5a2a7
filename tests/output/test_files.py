"""The shared result writers: atomic replacement, JSON without non-finite numbers, CSV."""

import csv
import json
import math

import numpy as np
import pytest

from mcerosion.output import files as output


def test_clean_json_nonfinite_modes():
    obj = {"a": math.inf, "b": [np.float64(-np.inf), np.nan, 1.5], "c": np.arange(2), 3: "x"}
    assert output.clean_json(obj) == {"a": None, "b": [None, None, 1.5], "c": [0, 1], "3": "x"}
    assert output.clean_json(obj, nonfinite="string") == {
        "a": "inf", "b": ["-inf", "nan", 1.5], "c": [0, 1], "3": "x"}
    with pytest.raises(ValueError, match="nonfinite = 'zero'"):
        output.clean_json(obj, nonfinite="zero")


def test_write_json_is_strict_json(tmp_path):
    path = tmp_path / "x.json"
    output.write_json_atomic(path, {"t": math.inf, "n": np.int64(3)}, nonfinite="string")
    assert json.loads(path.read_text(), parse_constant=pytest.fail) == {"t": "inf", "n": 3}


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "x.json"
    output.write_text_atomic(path, "old\n")

    class Unserialisable:
        pass

    with pytest.raises(TypeError):
        output.write_json_atomic(path, {"bad": Unserialisable()})
    assert path.read_text() == "old\n"

    def boom(_tmp):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        output.atomic_write(path, boom, ".tmp")
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_csv_round_trip(tmp_path):
    path = tmp_path / "x.csv"
    output.write_csv_atomic(path, ["i", "v"], [np.arange(3), np.array([0.1, 2.0, np.inf])])
    with path.open() as fh:
        rows = list(csv.reader(fh))
    assert rows == [["i", "v"], ["0", "0.1"], ["1", "2"], ["2", "inf"]]


def test_prepare_output_dir(tmp_path):
    out = output.prepare_output_dir(tmp_path / "new" / "dir", force=False)
    assert out.is_dir()
    (out / "summary.json").write_text("{}")
    with pytest.raises(output.OutputDirError, match="already holds results"):
        output.prepare_output_dir(out, force=False)
    assert output.prepare_output_dir(out, force=True) == out
    with pytest.raises(output.OutputDirError, match="is a file"):
        output.prepare_output_dir(out / "summary.json", force=True)
