"""Writing run results: atomic files, CSV, JSON and figures.

Every file is written to a temporary name in the same folder and renamed into place, so an
interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["prepare_output_dir", "write_text", "write_json", "write_csv", "plot_quasi_static",
           "plot_time_domain", "json_safe"]

RESULT_FILES = ("summary.json",)


class OutputDirError(ValueError):
    """The output folder cannot be used."""


def prepare_output_dir(path: str | Path, *, force: bool) -> Path:
    """Create ``path`` if needed; refuse one that holds results unless ``force``."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputDirError(f"--out = {str(path)!r} is not allowed: it is a file, not a folder")
    if any((path / name).exists() for name in RESULT_FILES) and not force:
        raise OutputDirError(f"--out = {str(path)!r} is not allowed: it already holds results "
                             "(summary.json); pass --force to overwrite them")
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def json_safe(obj):
    """Replace non-finite floats by strings ("inf", "nan"): JSON has none."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    return obj


def write_json(path: Path, obj) -> None:
    write_text(path, json.dumps(json_safe(obj), indent=2) + "\n")


def write_csv(path: Path, header: list[str], columns: list[np.ndarray]) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    for row in zip(*columns):
        writer.writerow([f"{v:.10g}" if isinstance(v, (float, np.floating)) else v for v in row])
    write_text(path, buf.getvalue())


def _save(fig, path: Path) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _finish(plt, fig, out: Path, name: str) -> str:
    """Save ``fig`` as ``out/name`` (atomically), close it, and return the name."""
    _save(fig, out / name)
    plt.close(fig)
    return name


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_quasi_static(out: Path, result, scene, e_summed: float, e_exact: float) -> list[str]:
    """Figures of a quasi-static run; returns the file names written."""
    plt = _pyplot()
    names = []
    # E against the number of grains
    conv = np.asarray(result.convergence, dtype=float)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.fill_between(conv[:, 0], conv[:, 1] - 1.96 * conv[:, 2], conv[:, 1] + 1.96 * conv[:, 2],
                    alpha=0.3, label="95 % CI")
    ax.plot(conv[:, 0], conv[:, 1], label="Monte Carlo E (full model)")
    ax.axhline(e_exact, color="k", ls="--", label="E_s, exact rupture times")
    ax.axhline(e_summed, color="C3", ls=":", label="E_s, summed approximation")
    ax.set_xscale("log")
    ax.set_xlabel("grains")
    ax.set_ylabel("E [layers / revolution]")
    ax.legend()
    names.append(_finish(plt, fig, out, "erosion_rate_convergence.png"))
    # distribution of rupture times
    t = result.rupture_times[np.isfinite(result.rupture_times)]
    if t.size:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.hist(t, bins=np.logspace(np.log10(t.min()), np.log10(t.max()), 60))
        ax.set_xscale("log")
        ax.set_xlabel("rupture time [s]")
        ax.set_ylabel("grains")
        ax.set_title(f"{t.size} ruptured grains ({result.sampling} sampling)")
        names.append(_finish(plt, fig, out, "rupture_times.png"))
    # D(t) from the paper's definition (D - D0)/d = -E t / T
    d0, d = scene.aggregate.diameter, scene.flow.grain_diameter
    period = scene.drum.period
    e = result.erosion_rate
    if e > 0:
        t_end = d0 / (d * e) * period
        tt = np.linspace(0.0, t_end, 200)
        fig, ax = plt.subplots(figsize=(6, 4))
        for ee, style in ((e, "-"), (result.erosion_rate_ci[0], ":"),
                          (result.erosion_rate_ci[1], ":")):
            ax.plot(tt, np.maximum(d0 - d * ee * tt / period, 0.0) * 1e3, "C0" + style)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("aggregate diameter D [mm]")
        ax.set_title("D(t) = D0 - d E t / T (dotted: 95 % CI)")
        names.append(_finish(plt, fig, out, "diameter.png"))
    return names


def plot_time_domain(out: Path, result, scene) -> list[str]:
    """Figures of a time-domain run; returns the file names written."""
    plt = _pyplot()
    names = []
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(np.concatenate([[0.0], result.times]),
            np.concatenate([[scene.aggregate.diameter], result.diameter]) * 1e3, "o-")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("aggregate diameter D [mm]")
    ax.set_title("D(t) from the layers eroded per revolution")
    names.append(_finish(plt, fig, out, "diameter.png"))
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(np.asarray(result.layers).ravel(), bins=40)
    ax.set_xlabel("layers per site per revolution")
    ax.set_ylabel("site-revolutions")
    names.append(_finish(plt, fig, out, "layers.png"))
    return names
