"""Record the golden values that the layout may not change (run with the code to be frozen).

    python tests/golden/record.py            # writes tests/golden/values.json

The values are plain JSON floats (``repr`` round-trips exactly). The test that reads them back
(``tests/simulation/test_golden.py``) compares them within the cross-machine tolerances of
``compare.py``: bit for bit holds on the machine that recorded them, rounding-level differences
on others. Re-record only when a change of numbers is intended, and say so in CHANGELOG.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import mcerosion

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent.parent / "examples"

#: The hard cases of the rupture benchmark (scene overrides), and the float32 default scene.
HARD_CASES = {
    "v100-willett": {},
    "v100-constant": {"model.capillary": "constant"},
    "v10000": {"liquid.name": "silicone-v10000"},
    "water": {"liquid.name": "water"},
    "delta-1nm": {"aggregate.roughness": 1e-9},
    "pitois": {"model.viscous": "pitois"},
    "rabinovich-water": {"liquid.name": "water", "model.capillary": "rabinovich"},
}
#: Forces in units of each scene's threshold.
RATIOS = [1.0 + 1e-6, 1.0 + 1e-3, 1.01, 1.1, 1.5, 2.0, 3.0, 10.0]


def floats(a) -> list:
    return [float(x) for x in np.asarray(a, dtype=np.float64).ravel()]


def _scene(overrides=None):
    return mcerosion.default_scene().replace(overrides or {})


def _forces(scene):
    return np.asarray(RATIOS) * scene.derived.threshold_force


def _cases(cases, table):
    """The entries of ``table`` named in ``cases`` (all where ``None``), in its order."""
    return {k: v for k, v in table.items() if cases is None or k in cases}


def record_rupture(cases=None) -> dict:
    """The rupture section (``cases``: the hard cases to record, all by default; the float32
    entry comes with the default scene ``v100-willett``)."""
    import jax.numpy as jnp

    out = {}
    for name, ov in _cases(cases, HARD_CASES).items():
        scene = _scene(ov)
        f = _forces(scene)
        res = mcerosion.rupture_time(scene, f, model="full", rtol=1e-8, return_info=True)
        out[name] = {"time": floats(res.time), "status": [int(s) for s in res.status],
                     "steps": [int(s) for s in res.steps]}
        out[name + "-rtol1e-6"] = {
            "time": floats(mcerosion.rupture_time(scene, f, model="full", rtol=1e-6))}
    if cases is not None and "v100-willett" not in cases:
        return out
    out["float32"] = {"time": floats(mcerosion.rupture_time(
        _scene(), _forces(_scene()), model="full", rtol=1e-5, dtype=jnp.float32))}
    return out


def record_reduced(cases=None) -> dict:
    out = {}
    for name, ov in _cases(cases, HARD_CASES).items():
        scene = _scene(ov)
        f = _forces(scene)
        out[name] = {m: floats(mcerosion.rupture_time(scene, f, model=m))
                     for m in ("overdamped", "inertial", "summed")}
        out[name]["auto-1e-3"] = floats(mcerosion.rupture_time(scene, f, model="auto",
                                                               rtol=1e-3))
    return out


def record_analytic(cases=None) -> dict:
    out = {}
    for name, ov in _cases(cases, HARD_CASES).items():
        scene = _scene(ov)
        out[name] = {
            "summed": mcerosion.analytic_erosion_rate(scene, rupture="summed"),
            "exact": mcerosion.analytic_erosion_rate(scene, rupture="exact"),
            "closed-form": mcerosion.analytic_erosion_rate(scene, method="closed-form"),
            "high-shields": mcerosion.analytic_erosion_rate(scene, method="high-shields"),
        }
    return out


def record_trajectory() -> dict:
    base = _scene()
    thr = base.derived.threshold_force
    traj = mcerosion.trajectory(base, [2.0 * thr, 0.5e-5, 1.2 * thr], 0.01,
                                times=[0.0, 2e-4, 6e-4], n_out=41)
    return {"t": floats(traj.t), "separation": floats(traj.separation),
            "velocity": floats(traj.velocity), "rupture_time": traj.rupture_time}


def record_quasi_static() -> dict:
    base = _scene()
    qs = {}
    for sampling in ("tail", "plain"):
        r = mcerosion.erosion_rate_quasi_static(base, grains=6000, seed=3, batch_size=2500,
                                                sampling=sampling)
        qs[sampling] = {"erosion_rate": r.erosion_rate, "std_error": r.std_error,
                        "ci": list(r.erosion_rate_ci), "forces": floats(r.forces[:200]),
                        "rupture_times": floats(r.rupture_times[:200]),
                        "convergence": [list(map(float, c)) for c in r.convergence]}
    r = mcerosion.erosion_rate_quasi_static(base.replace({"flow.force_source": "lattice"}),
                                            grains=300, seed=1, batch_size=128)
    qs["lattice"] = {"erosion_rate": r.erosion_rate, "forces": floats(r.forces)}
    return qs


#: The time-domain runs (scene overrides).
TIME_DOMAIN_CASES = {"default": {}, "v1000-constant": {"liquid.name": "silicone-v1000",
                                                       "model.capillary": "constant"},
                     "exponential": {"flow.renewal": "exponential",
                                     "flow.correlation_time": 0.05}}


def record_time_domain(cases=None) -> dict:
    td = {}
    for name, ov in _cases(cases, TIME_DOMAIN_CASES).items():
        r = mcerosion.simulate_time_domain(_scene(ov), sites=5, revolutions=2, seed=2,
                                           batch_size=4)
        td[name] = {"layers": r.layers.tolist(), "erosion_rate": r.erosion_rate,
                    "ci": list(r.erosion_rate_ci), "diameter": floats(r.diameter),
                    "segments": r.segments}
    return td


def record_fit() -> dict:
    try:  # the layered package
        from mcerosion.studies import fitting
    except ImportError:  # the flat package the values were first recorded with
        from mcerosion import fitting

    data = fitting.read_erosion_csv(EXAMPLES / "synthetic_erosion.csv")
    fits = {}
    for model in ("summed", "exact"):
        fit = fitting.fit_mean_force(data, model=model, bootstrap=20)
        fits[model] = {"mean_force": fit.mean_force, "mean_force_error": fit.mean_force_error,
                       "chi2": fit.chi2}
    return fits


#: One recorder per section of ``values.json``.
RECORDERS = {"rupture": record_rupture, "reduced": record_reduced,
             "analytic": record_analytic, "trajectory": record_trajectory,
             "quasi_static": record_quasi_static, "time_domain": record_time_domain,
             "fit": record_fit}


def record() -> dict:
    return {name: fn() for name, fn in RECORDERS.items()}


if __name__ == "__main__":
    values = record()
    path = HERE / "values.json"
    path.write_text(json.dumps(values, indent=1) + "\n")
    print(f"wrote {path}", file=sys.stderr)
