"""Pivot extraction against normal extraction on the default scene: thresholds and solve speed.

Draws the pockets of ``--n`` grains (:func:`mcerosion.grain.pivot.pivot_geometry`), their
pivot thresholds, and one tail force per grain above both thresholds (the q-model's Gamma(3)
law conditioned on ``f > max(N_c F(delta), f_th,pivot)``, :func:`mcerosion.physics.qmodel.
tail_forces_for_indices`). Times, in the same run and on the same forces,
:func:`mcerosion.grain.pivot.pivot_rupture_times` and ``rupture_time(model="full")`` at the
same ``rtol`` (compilation apart, the best of ``--repeats`` runs), with their accepted steps and
statuses, and summarises the pivot thresholds against the normal one.

Run:  python benchmarks/bench_pivot.py [--n 20000] [--rtol 1e-6] [--repeats 2]
      [--out benchmarks/results]
Writes pivot.json and pivot.md in the output folder and prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import numpy as np

import mcerosion
from mcerosion.grain import pivot
from mcerosion.grain.status import status_counts
from mcerosion.physics import qmodel


def best_of(fn, repeats):
    best = np.inf
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def threshold_summary(scene, thr):
    d = scene.derived
    ratio = thr / d.threshold_force
    lowering = d.threshold_force / thr
    return {
        "normal_threshold_N": d.threshold_force,
        "bridges_per_grain_Nc": d.bridges_per_grain,
        "mean_ratio": float(ratio.mean()),
        "median_ratio": float(np.median(ratio)),
        "quantiles_ratio": {q: float(np.quantile(ratio, q)) for q in (0.05, 0.25, 0.75, 0.95)},
        "fraction_below_normal": float(np.mean(ratio < 1.0)),
        "largest_lowering": float(lowering.max()),
        "mean_lowering": float(lowering.mean()),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000, help="grains (forces) of the batch")
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)

    scene = mcerosion.default_scene()
    d = scene.derived
    key = jax.random.key(args.seed)
    idx = np.arange(args.n)
    t0 = time.perf_counter()
    geo = pivot.pivot_geometry(scene, key, idx)
    geometry_s = time.perf_counter() - t0
    thr = pivot.pivot_threshold(scene, geo)
    smallest = np.where(geo.lever > 0, geo.lever, np.inf).min(axis=1)
    final_angle = (d.rupture_distance - d.roughness) / smallest
    both = np.maximum(thr, d.threshold_force)
    forces = np.asarray(qmodel.tail_forces_for_indices(
        key=jax.random.fold_in(key, 1), force_scale=d.force_scale, threshold=both,
        indices=idx, force_law=scene.flow.force_law, force_shape=scene.flow.force_shape))

    # compile both kernels on the batch shapes first
    t0 = time.perf_counter()
    pivot.pivot_rupture_times(scene, forces[:300], pivot.subset_geometry(geo, idx[:300]),
                              rtol=args.rtol)
    compile_pivot = time.perf_counter() - t0
    t0 = time.perf_counter()
    mcerosion.rupture_time(scene, forces[:300], model="full", rtol=args.rtol)
    compile_full = time.perf_counter() - t0

    t_pivot, (tp, sp, np_steps) = best_of(
        lambda: pivot.pivot_rupture_times(scene, forces, geo, rtol=args.rtol), args.repeats)
    t_full, res = best_of(
        lambda: mcerosion.rupture_time(scene, forces, model="full", rtol=args.rtol,
                                       return_info=True), args.repeats)

    ok = np.isfinite(tp) & np.isfinite(res.time)
    result = {
        "scene": "default (silicone oil V100, Willett full, W = 0.3 %)",
        "n": args.n,
        "rtol": args.rtol,
        "seed": args.seed,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "jax": jax.__version__,
                    "load_average": os.getloadavg()},
        "geometry": {
            "draw_s": geometry_s,
            "mean_count": float(geo.count.mean()),
            "count_fractions": {int(c): float(np.mean(geo.count == c))
                                for c in np.unique(geo.count)},
            "crowded_fraction": float(np.mean(geo.crowded)),
            "mean_drive_lever_over_r": float(geo.drive_lever.mean()
                                             / scene.aggregate.grain_radius),
            "mean_sum_levers_over_r": float(geo.lever.sum(axis=1).mean()
                                            / scene.aggregate.grain_radius),
            # the small-angle model's reach: the angle at which the last bridge breaks
            "final_angle_rad_quantiles": {q: float(np.quantile(final_angle, q))
                                          for q in (0.5, 0.9, 0.99)},
            "final_angle_over_half_rad": float(np.mean(final_angle > 0.5)),
        },
        "thresholds": threshold_summary(scene, thr),
        "pivot": {"seconds": t_pivot, "solves_per_s": args.n / t_pivot,
                  "compile_s": compile_pivot, "steps_mean": float(np_steps.mean()),
                  "steps_max": int(np_steps.max()), "status": status_counts(sp)},
        "full": {"seconds": t_full, "solves_per_s": args.n / t_full,
                 "compile_s": compile_full, "steps_mean": float(np.mean(res.steps)),
                 "steps_max": int(np.max(res.steps)), "status": status_counts(res.status)},
        "time_ratio_pivot_over_normal": {
            "median": float(np.median(tp[ok] / res.time[ok])),
            "mean": float(np.mean(tp[ok] / res.time[ok])),
        },
    }
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "pivot.json"), "w") as fh:
        json.dump(result, fh, indent=2)
    th = result["thresholds"]
    lines = [
        "# Pivot extraction against normal extraction (default scene)",
        "",
        f"{args.n} grains, one Gamma(3) tail force each above both thresholds, rtol "
        f"{args.rtol:g}, float64, same run; {platform.platform()}, {os.cpu_count()} cores "
        f"(load average {os.getloadavg()[0]:.1f} at the end: the machine was shared).",
        "",
        "| model | solves/s | mean / max steps | compile [s] | status |",
        "|---|---|---|---|---|",
        f"| pivot (`pivot_rupture_times`) | {result['pivot']['solves_per_s']:.0f} | "
        f"{result['pivot']['steps_mean']:.0f} / {result['pivot']['steps_max']} | "
        f"{compile_pivot:.1f} | {result['pivot']['status']} |",
        f"| normal (`rupture_time(model=\"full\")`) | {result['full']['solves_per_s']:.0f} | "
        f"{result['full']['steps_mean']:.0f} / {result['full']['steps_max']} | "
        f"{compile_full:.1f} | {result['full']['status']} |",
        "",
        f"Pocket draw: {geometry_s:.1f} s for {args.n} grains (compilation included); mean "
        f"count {result['geometry']['mean_count']:.4f} (N_c = {d.bridges_per_grain:.4f}), "
        f"crowded pockets {result['geometry']['crowded_fraction']:.2%}; mean l_f = "
        f"{result['geometry']['mean_drive_lever_over_r']:.3f} r, mean sum of l_k = "
        f"{result['geometry']['mean_sum_levers_over_r']:.3f} r. Angle at which the last "
        "bridge breaks (small-angle model): median / 90 % / 99 % "
        + " / ".join(f"{v:.3f}" for v in result["geometry"]["final_angle_rad_quantiles"]
                     .values())
        + f" rad; {result['geometry']['final_angle_over_half_rad']:.1%} of the grains beyond "
        "0.5 rad.",
        "",
        "Pivot threshold over the normal one, N_c F(delta) = "
        f"{th['normal_threshold_N']:.4e} N: mean {th['mean_ratio']:.3f}, median "
        f"{th['median_ratio']:.3f}, 5/25/75/95 % quantiles "
        + ", ".join(f"{v:.3f}" for v in th["quantiles_ratio"].values())
        + f"; {th['fraction_below_normal']:.1%} of the grains below the normal threshold; "
        f"largest lowering N_c F(delta)/f_th = {th['largest_lowering']:.3f} (the paper's bound "
        f"3(1 + s_c/r) = {d.bridges_per_grain:.3f}).",
        "",
        "Rupture time, pivot over normal, same force: median "
        f"{result['time_ratio_pivot_over_normal']['median']:.3f}, mean "
        f"{result['time_ratio_pivot_over_normal']['mean']:.3f}.",
        "",
    ]
    with open(os.path.join(args.out, "pivot.md"), "w") as fh:
        fh.write("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
