"""The ``mcerosion figures`` command: compute, plot, and write ``figures.json``."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ...output.files import prepare_output_dir, provenance, write_json_atomic
from ...physics.scene import default_scene
from ..sweep.executors import check_executor
from ..validation.features import feature_effects
from ..validation.report import plot_features
from .compute import SIZES, compute_figures
from .plot import plot_figures

__all__ = ["run_figures", "main_figures"]


def run_figures(out: str | Path, quick: bool = True, sizes: dict | None = None, *,
                executor: str = "local", scheduler=None, workers: int | None = None) -> dict:
    """Compute the figures' numbers, draw them and write ``figures.json`` into ``out``.

    The figures' scenes run through the sweep engine (:func:`compute_figures`) on
    ``executor``: in this process or on a Dask distributed cluster.

    Parameters
    ----------
    out : str or Path
        Output folder (created if needed).
    quick : bool
        Quick or full sizes (:data:`~mcerosion.studies.paper_figures.compute.SIZES`).
    sizes : dict, optional
        Overrides of the sizes.
    executor : {"local", "dask"}
        Where the points run: ``local``, one after another in this process; ``dask``, one
        task per point on a Dask distributed cluster.
    scheduler : str or distributed.Client, optional
        With ``dask``: the cluster's scheduler (default: a ``LocalCluster`` started here).
    workers : int, optional
        ``local``: solver threads (default: the cores); ``dask`` without a scheduler: the
        ``LocalCluster``'s worker processes (default: one per core).

    Returns
    -------
    dict
        The ``figures.json`` document: ``quick``, ``sizes``, ``figures`` (file names),
        ``axes`` (what each plotted quantity is, with its unit), ``data``, ``features``
        (:func:`mcerosion.studies.validation.features.feature_effects`) and ``elapsed_s``
        [s].
    """
    t0 = time.perf_counter()
    check_executor(executor, scheduler, workers)  # before any work
    out = prepare_output_dir(out, result_files=(), name="out")
    sz = {**SIZES[bool(quick)], **(sizes or {})}
    data = compute_figures(quick, sz, executor=executor, scheduler=scheduler, workers=workers)
    names = plot_figures(data, out)
    # what each feature of the experiments' grains moves (the validation report's part 8)
    features = feature_effects(default_scene(), sz)
    names.append(plot_features(out, features))
    doc = {
        **provenance("figures"),
        "quick": bool(quick),
        "sizes": sz,
        "figures": names,
        "axes": {
            "E": "erosion rate [layers of grains per drum revolution]",
            "rescaled": "E eta N_c r^2 ln(s_c/delta) / F_cap^2 = E b / (1.5 pi F_cap^2) [s/N]",
            "master_cap": "E 2 F0 b / ((alpha T / 2 pi) F_cap^2) [-], against x_cap = "
                          "F_cap/F0; eq. (11) gives e^(-x) I",
            "master_th": "E 2 F0 b / ((alpha T / 2 pi) F_th^2) [-], against x_threshold = "
                         "F_th/F0",
            "features": "E / E(default model) and fitted F / fitted F (default model) [-] of "
                        "each option on the standard set-up (features.png)",
            "units": "SI in this file: N, Pa s, N/m, kg/m^3, m",
        },
        "data": data,
        "features": features,
        "elapsed_s": time.perf_counter() - t0,
    }
    write_json_atomic(out / "figures.json", doc)
    return doc


def main_figures(out: str, quick: bool = True, executor: str = "local", scheduler=None,
                 workers: int | None = None) -> int:
    """Write the model's counterparts of the paper's figures and ``figures.json`` into ``out``.

    The scenes run through the sweep engine (:func:`run_figures`), so that
    ``mcerosion figures --executor dask --scheduler ADDRESS`` runs them on a Dask cluster.

    Parameters
    ----------
    out : str
        Output folder (created if needed).
    quick : bool
        Fewer curve points and a few thousand grains per Monte Carlo point (under a minute
        on 2 cores); otherwise 32 points per curve and 65 536 grains per point.
    executor : {"local", "dask"}
        Where the points run (``--executor``).
    scheduler : str or distributed.Client, optional
        With ``dask``: the scheduler's address (``--scheduler``; default: a ``LocalCluster``
        started here).
    workers : int, optional
        ``local``: solver threads; ``dask`` without a scheduler: worker processes
        (``--workers``).

    Returns
    -------
    int
        0.
    """
    doc = run_figures(out, quick, executor=executor, scheduler=scheduler, workers=workers)
    print(f"wrote {len(doc['figures'])} figures and figures.json to {out} "
          f"in {doc['elapsed_s']:.1f} s: {', '.join(doc['figures'])}")
    std = doc["data"]["viscosity"]["glass-200-400"]["points"]
    k = int(np.argmin([abs(math.log(p["viscosity"] / 0.1)) for p in std]))
    p = std[k]
    print(f"at eta = {p['viscosity']:.3g} Pa s (standard flow): E_s summed = "
          f"{p['E_summed']:.4g}, exact = {p['E_exact']:.4g} layers/rev")
    return 0
