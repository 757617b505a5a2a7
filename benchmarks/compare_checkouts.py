"""Speed of two checkouts of mcerosion, measured alternately in one run.

    python benchmarks/compare_checkouts.py OLD_CHECKOUT [NEW_CHECKOUT] [--rounds 3]

Each round runs every case once in a fresh process per checkout, old and new alternately (so
drifts of this shared machine's speed fall on both), and the figure of a case is the minimum
over rounds of its warm time (compilation excluded: each process warms up first). Only the
public API is used, so any two versions with the same API can be compared. Prints a table and
writes ``benchmarks/results/compare-checkouts.{json,md}`` (``--name`` for another file stem).

The cases are those of the rupture benchmark (``bench_rupture.py``: default scene, V10000,
water, near threshold, constant law, float32) at rtol 1e-8 and all seven at 1e-6 (the
tolerance asked; each checkout runs its integrator at its own rule), and the quasi-static and
time-domain Monte Carlo on the default scene.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: name -> (kind, scene overrides, size)
CASES = {
    "rupture default": ("rupture", {}, 8192),
    "rupture V10000": ("rupture", {"liquid.name": "silicone-v10000"}, 8192),
    "rupture water": ("rupture", {"liquid.name": "water"}, 8192),
    "rupture near threshold": ("near", {}, 2048),
    "rupture constant law": ("rupture", {"model.capillary": "constant"}, 8192),
    "rupture float32": ("float32", {}, 8192),
    "rupture default, rtol 1e-6": ("rupture-1e-6", {}, 8192),
    "rupture V10000, rtol 1e-6": ("rupture-1e-6", {"liquid.name": "silicone-v10000"}, 8192),
    "rupture water, rtol 1e-6": ("rupture-1e-6", {"liquid.name": "water"}, 8192),
    "rupture constant law, rtol 1e-6": ("rupture-1e-6", {"model.capillary": "constant"}, 8192),
    "rupture near threshold, rtol 1e-6": ("near-1e-6", {}, 2048),
    "rupture delta = 1 nm, rtol 1e-6": ("rupture-1e-6", {"aggregate.roughness": 1e-9}, 8192),
    "rupture Pitois, rtol 1e-6": ("rupture-1e-6", {"model.viscous": "pitois"}, 8192),
    "quasi-static 50000 grains": ("quasi-static", {}, 50_000),
    "time-domain 64 sites": ("time-domain", {}, 64),
}

#: The measurement, run in a fresh interpreter with the checkout first on sys.path.
CHILD = r'''
import json, sys, time
import numpy as np
import jax, jax.numpy as jnp
import mcerosion
kind, overrides, size, repeats = json.loads(sys.argv[1])
scene = mcerosion.load_scene(overrides=overrides)
d = scene.derived
if kind in ("rupture", "float32", "rupture-1e-6"):
    f = d.threshold_force + d.force_scale * np.random.default_rng(0).gamma(3.0, 1.0, size)
    dtype = jnp.float32 if kind == "float32" else jnp.float64
    rtol = {"float32": 1e-5, "rupture": 1e-8, "rupture-1e-6": 1e-6}[kind]
    def work():
        return mcerosion.rupture_time(scene, f, model="full", rtol=rtol, dtype=dtype)
elif kind in ("near", "near-1e-6"):
    f = d.threshold_force * (1.0 + np.linspace(1e-6, 2e-6, size))
    rtol = 1e-6 if kind == "near-1e-6" else 1e-8
    def work():
        return mcerosion.rupture_time(scene, f, model="full", rtol=rtol)
elif kind == "quasi-static":
    def work():
        return mcerosion.erosion_rate_quasi_static(scene, grains=size, seed=0).erosion_rate
else:
    def work():
        return mcerosion.simulate_time_domain(scene, sites=size, revolutions=1,
                                              seed=0).erosion_rate
work()  # compile
times = []
for _ in range(repeats):
    t0 = time.perf_counter()
    out = work()
    times.append(time.perf_counter() - t0)
value = float(np.nanmean(np.asarray(out, dtype=float)))
print(json.dumps({"time": min(times), "value": value, "file": mcerosion.__file__,
                  "jax": jax.__version__}))
'''


def measure(checkout: Path, case: tuple, repeats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout), JAX_PLATFORMS="cpu")
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps([*case, repeats])],
                         cwd=checkout, env=env, capture_output=True, text=True, check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if not Path(result["file"]).resolve().is_relative_to(checkout.resolve()):
        raise RuntimeError(f"{checkout} imported mcerosion from {result['file']}")
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path, help="the baseline checkout")
    parser.add_argument("new", type=Path, nargs="?", default=HERE.parent,
                        help="the checkout measured against it (default: this one)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=2, help="timed runs per process")
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    parser.add_argument("--name", default="compare-checkouts",
                        help="file stem of the results in benchmarks/results")
    args = parser.parse_args(argv)
    rows = {name: {"old": [], "new": []} for name in args.cases}
    values = {}
    t_start = time.perf_counter()
    for r in range(args.rounds):
        for name in args.cases:
            for side in (("old", "new") if r % 2 == 0 else ("new", "old")):
                checkout = args.old if side == "old" else args.new
                res = measure(checkout, CASES[name], args.repeats)
                rows[name][side].append(res["time"])
                values.setdefault(name, {})[side] = res["value"]
            print(f"round {r + 1}: {name}: old {min(rows[name]['old']):.4g} s, "
                  f"new {min(rows[name]['new']):.4g} s", file=sys.stderr)
    table = ["| case | old [s] | new [s] | new / old | old per s | new per s | same result |",
             "|---|---|---|---|---|---|---|"]
    summary = {}
    for name in args.cases:
        old, new = min(rows[name]["old"]), min(rows[name]["new"])
        same = values[name]["old"] == values[name]["new"]
        size = CASES[name][2]  # forces, grains or sites per call
        summary[name] = {"old_s": old, "new_s": new, "ratio": new / old,
                         "old_rate": size / old, "new_rate": size / new, "size": size,
                         "same_result": same, "old_all_s": rows[name]["old"],
                         "new_all_s": rows[name]["new"]}
        table.append(f"| {name} | {old:.4g} | {new:.4g} | {new / old:.3f} | "
                     f"{size / old:.3g} | {size / new:.3g} | {'yes' if same else 'NO'} |")
    text = "\n".join(table)
    print(text)
    meta = {"old": str(args.old), "new": str(args.new), "rounds": args.rounds,
            "repeats": args.repeats, "machine": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "wall_s": time.perf_counter() - t_start}
    results = HERE / "results"
    results.mkdir(exist_ok=True)
    (results / f"{args.name}.json").write_text(
        json.dumps({"meta": meta, "cases": summary}, indent=2) + "\n")
    (results / f"{args.name}.md").write_text(
        f"Minimum warm time over {args.rounds} alternating rounds ({args.repeats} timed runs "
        f"per process), {meta['cpus']} cores; 'per s': forces, grains or sites per second of "
        f"one call; 'same result' compares the mean output bit for bit.\n\n{text}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
