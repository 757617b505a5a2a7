"""How the recorded golden values are compared with the code's values on another machine.

``values.json`` was recorded on one machine. On another, the code runs the same operations, but
the compiled code is not the same: XLA and LLVM compile for the CPU they run on, so the
transcendental functions (``exp``, ``log``, ``pow``) are vectorised at that CPU's vector width
(4 float64 lanes with AVX2, 8 with AVX-512), with its own polynomial and range reduction, and
the choice of fused multiply-adds and the order of a reduction may follow the target. The same
algorithm then gives numbers that differ by rounding (measured: 36 of the 224 reduced-model
rupture times differ between an AVX-512 machine and an AVX2 one, by at most 5.2e-12 relative,
at a force 1e-6 above the threshold; every other section agreed bit for bit). Bit for bit is a
promise the project makes on one machine only (the same result for any batch size, chunking,
executor and thread count), and the tests of those promises compare bit for bit.

Across machines each quantity is compared with a tolerance at the level of rounding, stated
here with its reason:

- **integers** (solver statuses, accepted steps, eroded layers, segment counts): exactly. The
  same algorithm takes the same decisions; an error norm within rounding of 1 that flips one
  step's acceptance would change the time by the tolerance, not by rounding, and is a change
  to look at.
- **random forces**: ``FORCE_RTOL`` = 1e-14 relative (about 45 float64 ulp): the random streams
  are the same integers; the floats come through a few logarithms and exponentials.
- **rupture times** (full model, reduced models, the Monte Carlo's per-grain times):
  :func:`rupture_rtol`: 1e-12 plus 8 ulp amplified by ``F_th / (f - F_th)``. Near the threshold
  the rupture time depends on the small difference ``f - F_th`` (and on the capillary force at
  contact, which is within rounding of ``F_th``), so the rounding of each force is amplified by
  the inverse of its distance from the threshold: at ``f = (1 + 1e-6) F_th`` the tolerance is
  1.8e-9 (measured: 5.2e-12), at ``1 + 1e-3`` it is 2.8e-12, from ``1.01`` up 1.2e-12.
  In float32 the same rule with float32's ulp: 1e-5 plus 8 ulp amplified (at ``1 + 1e-6`` the
  float32 force cannot resolve the distance, so the tolerance exceeds 1: only where the time is
  finite is compared there).
- **integrated trajectories** (separation and velocity of ``mcerosion.trajectory``):
  ``TRAJECTORY_RTOL`` = 1e-12, rounding carried through a few hundred steps.
- **sums and means over grains and sites** (Monte Carlo rates, standard errors, confidence
  intervals, convergence series, the time-domain diameters): ``SUM_RTOL`` = 1e-12: each term
  within the tolerances above, summed.
"""

from __future__ import annotations

import numpy as np

EPS64 = float(np.finfo(np.float64).eps)
EPS32 = float(np.finfo(np.float32).eps)
FORCE_RTOL = 1e-14
TRAJECTORY_RTOL = 1e-12
SUM_RTOL = 1e-12


def rupture_rtol(force_ratio, *, float32: bool = False) -> np.ndarray:
    """Relative tolerance of a rupture time at ``force_ratio = f / F_th`` (> 1), across machines
    (see the module docstring)."""
    r = np.asarray(force_ratio, dtype=float)
    floor, eps = (1e-5, EPS32) if float32 else (1e-12, EPS64)
    with np.errstate(divide="ignore"):
        return floor + 8.0 * eps / np.abs(r - 1.0)


def assert_exact(now, recorded, where: str) -> None:
    """Integers (and strings) equal, lists of them element by element."""
    assert now == recorded, where


def assert_close(now, recorded, rtol, where: str) -> None:
    """Floats (nested lists, or one float) within ``rtol`` relative (an array of the same shape,
    or one number); ``nan`` and infinities at the same places, zeros exactly."""
    a = np.asarray(now, dtype=float)
    b = np.asarray(recorded, dtype=float)
    assert a.shape == b.shape, where
    tol = np.broadcast_to(np.asarray(rtol, dtype=float), b.shape)
    assert np.array_equal(np.isnan(a), np.isnan(b)), f"{where}: nan at other places"
    infinite = np.isinf(b)
    assert np.array_equal(a[infinite], b[infinite]), f"{where}: infinities at other places"
    finite = np.isfinite(b)
    assert np.all(np.isfinite(a[finite])), f"{where}: not finite where the record is"
    zero = finite & (b == 0)
    assert np.all(a[zero] == 0), f"{where}: not zero where the record is"
    scale = finite & (b != 0)
    rel = np.abs(a[scale] / b[scale] - 1.0)
    worst = int(np.argmax(rel - tol[scale])) if rel.size else 0
    assert np.all(rel <= tol[scale]), (
        f"{where}: relative difference {rel[worst]:.3g} > tolerance {tol[scale][worst]:.3g}")


def compare_rupture(now: dict, recorded: dict, ratios) -> None:
    """The ``rupture`` section: times at ``ratios`` of each case's threshold, statuses and
    accepted steps exactly."""
    assert now.keys() == recorded.keys()
    for case, rec in recorded.items():
        assert now[case].keys() == rec.keys(), case
        tol = rupture_rtol(ratios, float32=(case == "float32"))
        assert_close(now[case]["time"], rec["time"], tol, f"rupture.{case}.time")
        for field in ("status", "steps"):
            if field in rec:
                assert_exact(now[case][field], rec[field], f"rupture.{case}.{field}")


def compare_reduced(now: dict, recorded: dict, ratios) -> None:
    """The ``reduced`` section: each reduced model's times at ``ratios`` of the threshold."""
    assert now.keys() == recorded.keys()
    tol = rupture_rtol(ratios)
    for case, models in recorded.items():
        assert now[case].keys() == models.keys(), case
        for model, times in models.items():
            assert_close(now[case][model], times, tol, f"reduced.{case}.{model}")


def compare_trajectory(now: dict, recorded: dict) -> None:
    assert now.keys() == recorded.keys()
    assert_close(now["t"], recorded["t"], SUM_RTOL, "trajectory.t")
    for field in ("separation", "velocity"):
        assert_close(now[field], recorded[field], TRAJECTORY_RTOL, f"trajectory.{field}")
    assert_close(now["rupture_time"], recorded["rupture_time"], TRAJECTORY_RTOL,
                 "trajectory.rupture_time")


def compare_quasi_static(now: dict, recorded: dict, threshold_force: float) -> None:
    """The ``quasi_static`` section: forces within ``FORCE_RTOL``, each grain's rupture time
    within :func:`rupture_rtol` of its own force ratio, rates and their statistics within
    ``SUM_RTOL``."""
    assert now.keys() == recorded.keys()
    for sampling, rec in recorded.items():
        new = now[sampling]
        assert new.keys() == rec.keys(), sampling
        for name, value in rec.items():
            where = f"quasi_static.{sampling}.{name}"
            if name == "forces":
                assert_close(new[name], value, FORCE_RTOL, where)
            elif name == "rupture_times":
                ratios = np.asarray(rec["forces"][:len(value)]) / threshold_force
                assert_close(new[name], value, rupture_rtol(ratios), where)
            else:
                assert_close(new[name], value, SUM_RTOL, where)


def compare_time_domain(now: dict, recorded: dict) -> None:
    """The ``time_domain`` section: eroded layers and segment counts exactly, the rate, its CI
    and the diameters within ``SUM_RTOL``."""
    assert now.keys() == recorded.keys()
    for case, rec in recorded.items():
        new = now[case]
        assert new.keys() == rec.keys(), case
        for name, value in rec.items():
            where = f"time_domain.{case}.{name}"
            if name in ("layers", "segments"):
                assert_exact(new[name], value, where)
            else:
                assert_close(new[name], value, SUM_RTOL, where)
