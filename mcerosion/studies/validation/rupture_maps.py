"""Part 1 of the report: the paper's summed rupture time against the full model's exact one
on the plane of the Stokes number and the force ratio.

The summed time is the sum of the paper's inertial and viscous times (eqs. (8)-(9) of
Lefebvre & Jop), ``t_s = a/sqrt(f - F) + b/(f - F)``. The map compares it with the exact time
of the same threshold and the same law: ``F = F_th``, the law's threshold (the capillary force
at contact), and the exact time under a constant capillary force equal to ``F_th``
(:func:`mcerosion.surface.analytic.at_threshold_scene`), the law the summed time is derived
for. That isolates the summed-time approximation, the factor ``(3)/(2)`` of the chain
``mcerosion run`` prints. The law's own decline with separation, the factor ``(4)/(3)``, is
mapped beside it: the exact time under the scene's law against the exact time under the
constant force ``F_th``. Under the constant law ``F_th = F_cap`` and the second map is 0.
"""

from __future__ import annotations

import numpy as np

from ...grain.rupture import rupture_time
from ...physics.scene import Scene
from ...surface.analytic import at_threshold_scene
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
    """Summed against exact rupture times on the (St, f/F_th) plane, at the same threshold
    and law (module docstring), and the law's decline with separation beside it.

    Parameters
    ----------
    base : Scene
        The scene the viscosity of each column replaces.
    viscosities : array_like
        Viscosities [Pa s]; each gives a Stokes number ``St = m v / (eta d^2)``.
    force_ratios : array_like
        ``f/F_th`` [-], all > 1, ``F_th`` the threshold (capillary force at contact) of the
        law.
    capillary : str
        Capillary law (``model.capillary``) whose threshold both times use.

    Returns
    -------
    dict
        ``viscosity`` [Pa s], ``stokes`` [-], ``force_ratio`` [-]; ``t_summed`` (summed time
        at ``F_th``), ``t_exact`` (exact time under a constant force ``F_th``) and
        ``t_exact_law`` (exact time under ``capillary``) [s], shape (forces, viscosities);
        ``error`` = ``t_summed/t_exact - 1`` (the summed-time approximation) and
        ``law_error`` = ``t_exact_law/t_exact - 1`` (the law's decline with separation);
        ``threshold_ratio`` ``F_th/F_cap``.
    """
    viscosities = np.asarray(viscosities, dtype=float)
    ratios = np.asarray(force_ratios, dtype=float)
    te = np.empty((ratios.size, viscosities.size))
    ts = np.empty_like(te)
    tl = np.empty_like(te)
    stokes = np.empty(viscosities.size)
    thr = np.empty(viscosities.size)
    for j, eta in enumerate(viscosities):
        sc = base.replace({"liquid.viscosity": float(eta), "model.capillary": capillary})
        at = at_threshold_scene(sc)  # constant law, F_cap = F_th of `capillary`
        d = sc.derived
        f = d.threshold_force * ratios
        te[:, j] = rupture_time(at, f, model="full", rtol=RTOL)
        ts[:, j] = rupture_time(at, f, model="summed")
        tl[:, j] = te[:, j] if capillary == "constant" else rupture_time(
            sc, f, model="full", rtol=RTOL)
        stokes[j] = d.stokes
        thr[j] = d.threshold_force / d.capillary_force
    return {"capillary": capillary, "viscosity": viscosities, "stokes": stokes,
            "force_ratio": ratios, "t_exact": te, "t_summed": ts, "t_exact_law": tl,
            "error": relative_error(ts, te), "law_error": tl / te - 1.0,
            "threshold_ratio": thr}
