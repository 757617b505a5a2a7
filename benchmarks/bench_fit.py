"""``mcerosion fit`` on files of many rows of a few scenes: rows per second, now and before.

The files repeat the 12 rows of ``examples/synthetic_erosion.csv`` (12 scenes) to 1e3, 1e4 and
1e5 rows. Each size runs ``main_fit`` (what ``mcerosion fit`` does after its start-up: read,
fit with the 200-resample bootstrap, draw ``fit.png``, write ``fit.json``) in this process,
with the current package and with the fitting package as it was before the model was computed
once per scene (``--before``, default the commit before that change: one model, one scene
build per row), loaded from git beside the current one. Both runs of a size alternate in the
same run, so the ratios hold on this shared machine; the fitted force, its error and chi2 of
the two are asserted equal. The package before is run up to ``--before-max`` rows (its 1e5
took 163 s).

Run:  python benchmarks/bench_fit.py [--sizes 1e3 1e4 1e5] [--before-max 1e4] [--out DIR]
Writes ``fit.json`` and ``fit.md`` into ``--out`` (default ``benchmarks/results``) and prints the
table.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXAMPLE = ROOT / "examples" / "synthetic_erosion.csv"
#: The last commit whose fitting package built and modelled a scene per row.
BEFORE = "4077613"
FILES = ("__init__.py", "data.py", "fit.py", "model.py", "report.py")


def load_before(commit: str, folder: Path):
    """The fitting package at ``commit``, as ``mcerosion.studies._fitting_before`` (its
    relative imports reach the current package's other modules)."""
    pkg = folder / "_fitting_before"
    pkg.mkdir()
    for name in FILES:
        text = subprocess.run(["git", "show", f"{commit}:mcerosion/studies/fitting/{name}"],
                              cwd=ROOT, capture_output=True, text=True, check=True).stdout
        (pkg / name).write_text(text)
    name = "mcerosion.studies._fitting_before"
    spec = importlib.util.spec_from_file_location(name, pkg / "__init__.py",
                                                  submodule_search_locations=[str(pkg)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def repeated(path: Path, n: int) -> Path:
    lines = EXAMPLE.read_text().splitlines()
    body = lines[1:]
    path.write_text("\n".join([lines[0]] + [body[i % len(body)] for i in range(n)]) + "\n")
    return path


def timed_fit(package, data: Path, out: Path) -> tuple[float, dict]:
    """Wall time [s] of ``main_fit`` and the fit.json it wrote."""
    t = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        package.main_fit(str(data), str(out))
    elapsed = time.perf_counter() - t
    return elapsed, json.loads((out / "fit.json").read_text())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=float, default=[1e3, 1e4, 1e5])
    parser.add_argument("--before-max", type=float, default=1e4,
                        help="largest size run with the package before (default 1e4)")
    parser.add_argument("--before", default=BEFORE, help="git commit of the package before")
    parser.add_argument("--out", default=str(HERE / "results"))
    args = parser.parse_args(argv)

    from mcerosion.studies import fitting

    records = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        before = load_before(args.before, tmp)
        # warm both (imports, matplotlib, the first figure) on the example itself
        timed_fit(fitting, EXAMPLE, tmp / "warm-now")
        timed_fit(before, EXAMPLE, tmp / "warm-before")
        for size in args.sizes:
            n = int(size)
            data = repeated(tmp / f"rows{n}.csv", n)
            now, doc = timed_fit(fitting, data, tmp / f"now{n}")
            rec = {"rows": n, "scenes": doc["distinct_scenes"], "now_s": now,
                   "now_rows_per_s": n / now, "before_s": None, "before_rows_per_s": None,
                   "speed_up": None, "mean_force_N": doc["reference_mean_force_N"]}
            if n <= args.before_max:
                old, doc_old = timed_fit(before, data, tmp / f"before{n}")
                for key in ("reference_mean_force_N", "reference_mean_force_error_N", "chi2"):
                    assert doc[key] == doc_old[key], (n, key, doc[key], doc_old[key])
                rec.update(before_s=old, before_rows_per_s=n / old, speed_up=old / now)
            records.append(rec)
            print(f"{n} rows: {now:.2f} s now" + (f", {rec['before_s']:.2f} s before"
                                                   if rec["before_s"] else ""), flush=True)

    load = os.getloadavg()[0]
    meta = {"machine": f"{platform.platform()}, {os.cpu_count()} cores",
            "load_average_end": load, "before_commit": args.before,
            "python": platform.python_version()}
    lines = ["# `mcerosion fit`: rows per second, now and before (one model per row)", "",
             f"Files repeating the 12 rows (12 scenes) of `examples/synthetic_erosion.csv`; "
             f"`main_fit` in one process (read, fit with a 200-resample bootstrap, `fit.png`, "
             f"`fit.json`), both packages alternately in the same run, after a warm-up. The "
             f"package before is commit {args.before} (run up to {int(args.before_max)} rows); "
             f"fitted F, its error and chi2 equal in both (asserted). {meta['machine']}, load "
             f"average {load:.1f} at the end (the machine was shared).", "",
             "| rows | scenes | now [s] | now rows/s | before [s] | before rows/s | speed-up |",
             "|---|---|---|---|---|---|---|"]
    for r in records:
        b = (f"{r['before_s']:.2f}", f"{r['before_rows_per_s']:.0f}",
             f"{r['speed_up']:.1f}x") if r["before_s"] else ("-", "-", "-")
        lines.append(f"| {r['rows']} | {r['scenes']} | {r['now_s']:.2f} | "
                     f"{r['now_rows_per_s']:.0f} | {b[0]} | {b[1]} | {b[2]} |")
    text = "\n".join(lines) + "\n"
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "fit.md").write_text(text)
    (out / "fit.json").write_text(json.dumps({**meta, "records": records}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
