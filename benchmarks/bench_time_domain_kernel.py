"""The time-domain mode on the compiled CPU kernel (numba) against the JAX kernel, same run.

:func:`mcerosion.simulate_time_domain` with ``kernel="numba"`` and ``kernel="jax"`` on the
same sites, revolutions and seed, on the default scene, V10000 (stiff: grains pulled for long
against the viscous force), water (inertial) and the default scene with grains of their own
size (200-400 um, uniform by number), also with neighbours of drawn sizes (``ceil(N_c) = 4``
bridges of their own per grain), each on every core (one worker thread per
core, the default). For each: site-segments per second of both (the constant-force segments
under the flow over the wall time, best of ``--repeats`` rounds, the kernels alternating in each
round, compilation apart), their ratio, a check that both give the same layers per site and
revolution, and the compiled kernel's cost per lane-pass (the wall time of its calls, summed
over the threads, over the slots its passes covered) and the share of its wall time spent
drawing the forces (JAX, on the host). Targets (issue 29): at least 5x the JAX kernel on
each scene, and 3e5 site-segments/s on the default scene on 2 cores of a quiet machine (the
JAX kernel ran 4-6e4 there).

Run:  python benchmarks/bench_time_domain_kernel.py [--sites 256] [--jax-sites 256]
      [--repeats 2] [--out benchmarks/results]
Writes time-domain-kernel.json and time-domain-kernel.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import threading
import time

import machine
import numpy as np
from write_results import write_json, write_table

import mcerosion
from mcerosion import simulate_time_domain
from mcerosion.numerics import lanes
from mcerosion.surface import time_domain_compiled as tdc

SCENES = {
    "default scene": {},
    "V10000 (stiff)": {"liquid.name": "silicone-v10000"},
    "water (inertial)": {"liquid.name": "water"},
    "sizes 200-400 um": {"aggregate.size_distribution": "uniform",
                         "aggregate.size_min": 200e-6, "aggregate.size_max": 400e-6},
    "sizes, neighbours of drawn sizes": {"aggregate.size_distribution": "uniform",
                                         "aggregate.size_min": 200e-6,
                                         "aggregate.size_max": 400e-6,
                                         "aggregate.neighbours": "random"},
}
TARGET_RATIO = 5.0


class Counters:
    """Wall time and lane-passes of the compiled kernel's calls, and of the force draws."""

    def __init__(self):
        self.lock = threading.Lock()
        self.reset()

    def reset(self):
        self.kernel = self.draw = 0.0
        self.passes = 0

    def install(self):
        compiled, draw = tdc.compiled, tdc.draw_block

        def timed_compiled(*a):
            kernel = compiled(*a)

            def timed(*args):
                t0 = time.perf_counter()
                passes = kernel(*args)
                with self.lock:
                    self.kernel += time.perf_counter() - t0
                    self.passes += passes
                return passes
            return timed

        def timed_draw(*a):
            t0 = time.perf_counter()
            out = draw(*a)
            with self.lock:
                self.draw += time.perf_counter() - t0
            return out

        tdc.compiled, tdc.draw_block = timed_compiled, timed_draw


def run(scene, kernel, sites, revolutions, seed):
    t0 = time.perf_counter()
    res = simulate_time_domain(scene, sites=sites, revolutions=revolutions, seed=seed,
                               kernel=kernel)
    return time.perf_counter() - t0, res


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sites", type=int, default=256, help="sites of the compiled runs")
    parser.add_argument("--jax-sites", type=int, default=256,
                        help="sites of the JAX runs (the first sites of the compiled runs)")
    parser.add_argument("--revolutions", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results"))
    args = parser.parse_args(argv)
    workers = lanes.threads()
    counters = Counters()
    counters.install()
    rows = []
    for name, overrides in SCENES.items():
        scene = mcerosion.load_scene(overrides=overrides)
        for kernel, n in (("numba", args.sites), ("jax", args.jax_sites)):
            run(scene, kernel, min(n, 16), 1, 99)  # compile
        best = {"numba": float("inf"), "jax": float("inf")}
        results = {}
        kernel_s = draw_s = passes = 0
        for _ in range(args.repeats):
            for kernel, n in (("numba", args.sites), ("jax", args.jax_sites)):
                counters.reset()
                seconds, res = run(scene, kernel, n, args.revolutions, 0)
                if seconds < best[kernel]:
                    best[kernel] = seconds
                    results[kernel] = res
                    if kernel == "numba":
                        kernel_s, draw_s, passes = (counters.kernel, counters.draw,
                                                    counters.passes)
        c, j = results["numba"], results["jax"]
        same = bool(np.array_equal(c.layers[:args.jax_sites], j.layers))
        rate_c, rate_j = c.segments / best["numba"], j.segments / best["jax"]
        row = {"scene": name, "sites_numba": args.sites, "sites_jax": args.jax_sites,
               "revolutions": args.revolutions, "segments_numba": c.segments,
               "segments_jax": j.segments, "seconds_numba": best["numba"],
               "seconds_jax": best["jax"], "segments_per_s_numba": rate_c,
               "segments_per_s_jax": rate_j, "ratio": rate_c / rate_j,
               "same_layers": same, "erosion_rate": c.erosion_rate,
               "ns_per_lane_pass": kernel_s / max(passes, 1) * 1e9,
               "lane_passes_per_segment": passes / c.segments,
               "draw_share": draw_s / max(kernel_s + draw_s, 1e-12), "threads": workers}
        rows.append(row)
        print(row, flush=True)
        if not same:
            raise SystemExit(f"{name}: the kernels' layers differ")
    info = machine.report(workers)
    lines = ["# Time domain: the compiled CPU kernel against the JAX kernel (same run)", "",
             *machine.lines(info), "",
             f"{platform.platform()}, {workers} worker threads; best of {args.repeats} rounds "
             "(the kernels alternating), compilation apart; both kernels on the same seed, the "
             "JAX kernel on the first sites. Target: at least "
             f"{TARGET_RATIO:g}x the JAX kernel's site-segments/s.", "",
             "| scene | numba: site-segments/s | JAX: site-segments/s | ratio | same layers | "
             "core-ns per lane-pass | lane-passes per segment | force draws | "
             "E [layers/rev] |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        verdict = "meets" if r["ratio"] >= TARGET_RATIO else "below"
        lines.append(
            f"| {r['scene']} | {r['segments_per_s_numba']:.3g} | {r['segments_per_s_jax']:.3g} "
            f"| {r['ratio']:.1f}x ({verdict} {TARGET_RATIO:g}x) | {r['same_layers']} | "
            f"{r['ns_per_lane_pass']:.0f} | {r['lane_passes_per_segment']:.0f} | "
            f"{r['draw_share']:.1%} of the wall time | {r['erosion_rate']:.4g} |")
    os.makedirs(args.out, exist_ok=True)
    write_json(args.out, "time-domain-kernel.json", {"machine": info, "rows": rows})
    write_table(args.out, "time-domain-kernel.md", lines)


if __name__ == "__main__":
    main()
