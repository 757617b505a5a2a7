"""Reference solutions of the solver benchmark, from :mod:`mcerosion.numerics.reference`.

Rupture problems
    Radau (Hairer & Wanner 1996, *Solving Ordinary Differential Equations II*, sec. IV.8) at
    ``rtol = 1e-13`` by :func:`~mcerosion.numerics.reference.reference_rupture_time` is the
    reference; LSODA (Petzold 1983, SIAM J. Sci. Stat. Comput. 4, 136) at the same tolerance is
    the second solver, whose disagreement is recorded and required to be at most ``1e-10``.
    LSODA runs through :func:`.scipy_solvers.scipy_rupture` (the same scaled problem and the
    same arithmetic) so that its time limit can be enforced. Where LSODA disagrees by more or
    runs past its time limit (it does both just above threshold, where at ``1e-13`` it crawls
    and lands 3e-10 off, while at ``1e-12`` it is within 5e-11), BDF at the same tolerance is
    the second solver, and that is recorded too.
Trajectory
    Radau and LSODA at ``1e-11`` by :func:`~mcerosion.numerics.reference.reference_trajectory`,
    restarted at contact after each rupture; Radau is the reference, their disagreement (state
    at the segment ends, rupture times and counts) is recorded.
"""

from __future__ import annotations

import math

import numpy as np

from ...numerics import reference
from ...physics.scene import load_scene
from .problems import now
from .scaled import Deadline
from .scipy_solvers import scipy_rupture

__all__ = ["reference_rupture_task", "reference_trajectory_task", "reference_history"]


def reference_rupture_task(name, overrides, forces, rtol, agreement, second_budget):
    """Radau and LSODA (BDF where LSODA disagrees or is too slow) at ``rtol`` on ``forces``.

    Parameters
    ----------
    name : str
        Problem name.
    overrides : dict
        Scene overrides of the problem.
    forces : array_like
        Forces [N] above threshold.
    rtol : float
        Tolerance [-] of the three solvers.
    agreement : float
        Largest relative disagreement [-] of the second solver with Radau.
    second_budget : float
        Seconds [s] LSODA may take per force.

    Returns
    -------
    dict
        ``t_ref`` (Radau's times [s]; ``nan`` where Radau failed), each solver's times, the
        second solver per force, the disagreements, ``agree``, notes and ``time_s`` [s].
    """
    scene = load_scene(overrides=overrides)
    t0 = now()
    n = len(forces)
    radau = np.full(n, np.nan)
    lsoda = np.full(n, np.nan)
    bdf = np.full(n, np.nan)
    partner = []
    notes = []
    for i, f in enumerate(forces):
        try:
            radau[i] = reference.reference_rupture_time(scene, f, rtol=rtol, method="Radau")
        except RuntimeError as exc:  # no reference for this force: its errors are not measured
            notes.append(f"Radau failed at force {i}: {exc}")
            partner.append("none")
            continue
        try:
            lsoda[i], _ = scipy_rupture(scene, f, "LSODA", rtol, now() + second_budget)
        except Deadline:
            notes.append(f"LSODA over {second_budget:g} s at force {i}")
        except RuntimeError as exc:
            notes.append(f"LSODA failed at force {i}: {exc}")
        if np.isfinite(lsoda[i]) and abs(lsoda[i] / radau[i] - 1.0) <= agreement:
            partner.append("LSODA")
            continue
        try:
            bdf[i] = reference.reference_rupture_time(scene, f, rtol=rtol, method="BDF")
        except RuntimeError as exc:
            notes.append(f"BDF failed at force {i}: {exc}")
        partner.append("BDF")
    print(f"[scipy] reference {name}: {n} forces, Radau + {'/'.join(sorted(set(partner)))} "
          f"at rtol {rtol:g}, {now() - t0:.1f} s", flush=True)
    second = np.where(np.array(partner) == "LSODA", lsoda, bdf)
    with np.errstate(invalid="ignore"):
        dis = np.abs(second / radau - 1.0)
        dis_lsoda = np.abs(lsoda / radau - 1.0)
    dis = np.where(np.isfinite(dis), dis, np.inf)  # no second solution: no agreement
    return {
        "problem": name, "kind": "rupture", "rtol": rtol, "forces": list(map(float, forces)),
        "t_ref": radau.tolist(), "radau": radau.tolist(), "lsoda": lsoda.tolist(),
        "bdf": bdf.tolist(), "second_solver": partner,
        "disagreement": float(np.max(dis)),
        "disagreement_radau_lsoda": (float(np.nanmax(dis_lsoda)) if np.isfinite(dis_lsoda).any()
                                     else None),
        "agree": bool(np.all(dis <= agreement)), "agreement_required": agreement,
        "notes": notes, "time_s": now() - t0,
    }


def reference_history(scene, seg_times, forces, method, rtol):
    """One history by :func:`~mcerosion.numerics.reference.reference_trajectory`, restarted at
    contact after each rupture (the next grain, under the same force for the rest of the
    segment).

    Returns
    -------
    s_end : ndarray
        Separation [m] at each segment end.
    ruptures : ndarray
        Rupture times [s].
    """
    nseg = forces.size
    s_end = np.full(nseg, np.nan)
    ruptures = []
    seg, t_start = 0, float(seg_times[0])
    delta = scene.derived.roughness
    while seg < nseg:
        times = np.concatenate([[t_start], seg_times[seg + 1:]])
        t_eval = seg_times[seg + 1:]
        r = reference.reference_trajectory(scene, times, forces[seg:], t_eval, rtol=rtol,
                                           method=method)
        tr = r["rupture_time"]
        valid = t_eval < tr
        s_end[seg:][valid] = r["separation"][valid]
        if not math.isfinite(tr):
            break
        ruptures.append(tr)
        seg = int(np.searchsorted(seg_times, tr, side="right")) - 1
        if tr == seg_times[min(seg, nseg)] and seg > 0:
            s_end[seg - 1] = delta  # a rupture exactly at a segment end: contact there
        if seg >= nseg:
            break
        t_start = tr
    return s_end, np.array(ruptures)


def reference_trajectory_task(name, overrides, seg_times, histories, rtol):
    """Radau and LSODA at ``rtol`` on each history (:func:`reference_history`); Radau is the
    reference.

    Returns
    -------
    dict
        Per history the forces [N], ``s_end`` [m] and ``ruptures`` [s] of both solvers; the
        largest relative disagreement of ``s_end``, of the rupture times [s], whether the
        rupture counts are equal (``agree``) and ``time_s`` [s].
    """
    scene = load_scene(overrides=overrides)
    t0 = now()
    out = {"problem": name, "kind": "trajectory", "rtol": rtol, "histories": []}
    dis_state, counts_equal, dis_times = 0.0, True, 0.0
    for forces in histories:
        sr, tr = reference_history(scene, seg_times, forces, "Radau", rtol)
        sl, tl = reference_history(scene, seg_times, forces, "LSODA", rtol)
        dis_state = max(dis_state, float(np.max(np.abs(sl / sr - 1.0))))
        if tr.size == tl.size:
            if tr.size:
                dis_times = max(dis_times, float(np.max(np.abs(tl - tr))))
        else:
            counts_equal = False
        out["histories"].append({"forces": forces.tolist(), "s_end": sr.tolist(),
                                 "ruptures": tr.tolist(), "s_end_lsoda": sl.tolist(),
                                 "ruptures_lsoda": tl.tolist()})
    out.update(disagreement=dis_state, rupture_time_disagreement_s=dis_times,
               counts_equal=counts_equal, agree=bool(counts_equal), time_s=now() - t0,
               second_solver=["LSODA"] * len(histories))
    return out
