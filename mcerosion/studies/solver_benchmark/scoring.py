"""Errors of the benchmark's points against the references, and the fastest point per level.

Error
    Rupture problems: the largest ``|t - t_ref| / t_ref`` [-] over the forces of the point (a
    subset of the reference forces, spread over the sorted batch, the one nearest the threshold
    included); forces whose reference solve failed are left out. Trajectory: the largest
    relative error of ``s`` [-] at the segment ends (``s(T_end)`` included), and a rupture
    count different from the reference's counts as error 1; ``rupture_time_error`` [s] is the
    largest difference of the rupture times where the counts agree.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["finish_record", "fastest"]


def finish_record(rec: dict, ref: dict | None) -> dict:
    """Fill ``error`` (and the trajectory fields) from the raw results; drop the raw fields."""
    raw_t = rec.pop("_t", None)
    idx = rec.pop("_idx", None)
    traj = rec.pop("_traj", None)
    rec.pop("wall_s", None)
    if ref is None:
        return rec
    if ref["kind"] == "rupture" and raw_t is not None:
        t = np.asarray(raw_t, dtype=float)
        t_ref = np.asarray(ref["t_ref"], dtype=float)[np.asarray(idx, dtype=int)]
        known = np.isfinite(t_ref)  # forces whose reference solve failed are left out
        t, t_ref = t[known], t_ref[known]
        if not known.any():
            rec["reason"] = (rec["reason"] + "; " if rec["reason"] else "") + "no reference"
            return rec
        finite = np.isfinite(t)
        if finite.all():
            rec["error"] = float(np.max(np.abs(t / t_ref - 1.0)))
        elif rec["status"] == "ok":
            rec.update(status="failed", reason=f"no rupture time for {int((~finite).sum())} of "
                       f"{t.size} reference forces" + (
                           " (the summed model's threshold is the first-order F_cap, above "
                           "this law's threshold)" if rec["solver"] == "summed" else ""))
        else:
            rec["error"] = (float(np.max(np.abs(t[finite] / t_ref[finite] - 1.0)))
                            if finite.any() else None)
    elif ref["kind"] == "trajectory" and traj is not None:
        err, count_ok, t_err = 0.0, True, 0.0
        counts, counts_ref = 0, 0
        for mine, theirs in zip(traj, ref["histories"]):
            s = np.asarray(mine["s_end"], dtype=float)
            s_ref = np.asarray(theirs["s_end"], dtype=float)
            with np.errstate(invalid="ignore"):
                e = np.abs(s / s_ref - 1.0)
            err = max(err, float(np.max(e)) if np.isfinite(e).all() else math.inf)
            r, r_ref = np.asarray(mine["ruptures"]), np.asarray(theirs["ruptures"])
            counts += r.size
            counts_ref += r_ref.size
            if r.size != r_ref.size:
                count_ok = False
            elif r.size:
                t_err = max(t_err, float(np.max(np.abs(r - r_ref))))
        rec.update(rupture_count=counts, rupture_count_ref=counts_ref,
                   rupture_time_error=t_err if count_ok else None)
        rec["error"] = err if count_ok else max(err, 1.0)
        if not math.isfinite(rec["error"]):
            rec["error"] = None
            if rec["status"] == "ok":
                rec.update(status="failed", reason="non-finite separation at a segment end")
    return rec




def fastest(records, problem: str, level: float, *, single: bool = False) -> dict | None:
    """The record of ``problem`` with the smallest time per solve among those that succeeded
    with ``error <= level``."""
    key = "time_per_solve_single" if single else "time_per_solve"
    ok = [r for r in records if r["problem"] == problem and r["status"] == "ok"
          and r["error"] is not None and r["error"] <= level and r[key] is not None]
    return min(ok, key=lambda r: r[key]) if ok else None


