"""Part 1 of the report: the paper's summed rupture time against the full model's exact one
on the plane of the Stokes number and the force ratio.

The summed time is the sum of the paper's inertial and viscous times (eqs. (8)-(9) of
Lefebvre & Jop), ``t_s = a/sqrt(f - F_cap) + b/(f - F_cap)``; the exact time ``t_e`` is
:func:`mcerosion.simulation.rupture.rupture_time` with ``model="full"``.
"""

from __future__ import annotations

import numpy as np

from ...physics.scene import Scene
from ...simulation.rupture import rupture_time
from .sizes import RTOL

__all__ = ["relative_error", "rupture_time_map"]


def relative_error(t_summed: np.ndarray, t_exact: np.ndarray) -> np.ndarray:
    """Relative error of the summed rupture time, ``t_s/t_e - 1`` [-].

    Parameters
    ----------
    t_summed, t_exact : ndarray
        Summed and exact rupture times [s] (``inf`` where the bridge never breaks).

    Returns
    -------
    ndarray
        ``t_s/t_e - 1``; ``inf`` where the summed model never breaks the bridge and the full
        model does.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        err = t_summed / t_exact - 1.0
    return np.where(np.isinf(t_summed) & np.isfinite(t_exact), np.inf, err)


def rupture_time_map(base: Scene, viscosities, force_ratios, *,
                     capillary: str = "constant") -> dict:
    """Summed against exact rupture times on the (St, f/F_th) plane.

    Parameters
    ----------
    base : Scene
        The scene the viscosity of each column replaces.
    viscosities : array_like
        Viscosities [Pa s]; each gives a Stokes number ``St = m v / (eta d^2)``.
    force_ratios : array_like
        ``f/F_th`` [-], ``F_th`` the threshold (capillary force at contact) of the law.
    capillary : str
        Capillary law of the full model (``model.capillary``).

    Returns
    -------
    dict
        ``viscosity`` [Pa s], ``stokes`` [-], ``force_ratio`` [-], ``t_exact``, ``t_summed``
        [s] (shape (forces, viscosities)), ``error`` = ``t_s/t_e - 1`` (``inf`` where the
        summed model gives no rupture: ``f <= F_cap``), ``threshold_ratio`` ``F_th/F_cap``.
    """
    viscosities = np.asarray(viscosities, dtype=float)
    ratios = np.asarray(force_ratios, dtype=float)
    te = np.empty((ratios.size, viscosities.size))
    ts = np.empty_like(te)
    stokes = np.empty(viscosities.size)
    thr = np.empty(viscosities.size)
    for j, eta in enumerate(viscosities):
        sc = base.replace({"liquid.viscosity": float(eta), "model.capillary": capillary})
        d = sc.derived
        f = d.threshold_force * ratios
        te[:, j] = rupture_time(sc, f, model="full", rtol=RTOL)
        ts[:, j] = rupture_time(sc, f, model="summed")
        stokes[j] = d.stokes
        thr[j] = d.threshold_force / d.capillary_force
    return {"capillary": capillary, "viscosity": viscosities, "stokes": stokes,
            "force_ratio": ratios, "t_exact": te, "t_summed": ts,
            "error": relative_error(ts, te), "threshold_ratio": thr}
