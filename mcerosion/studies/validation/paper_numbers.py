"""Part 5 of the report: the numbers the paper (and ``docs/physics.md``) states, recomputed,
each with its tolerance.

Every number gets one status, ``reproduced`` or ``not reproduced`` (the recomputed value is, or
is not, within the tolerance of the stated one), and a number that is not reproduced gets an
explanation, ``"explained: ..."`` or ``"unexplained"``. Each number names its ``source``: the
section, equation or table of Lefebvre & Jop, *Erosion dynamics of a wet granular medium*
(sections numbered as in the article: I Introduction, II Experimental set-up, III Experimental
results, IV Modeling, V Analysis and discussion), or, for a number the project states itself,
the section of ``docs/physics.md`` that derives it. ``docs/physics.md``, section "The paper's
stated numbers", lists them all with what recomputing them found.
"""

from __future__ import annotations

import math

from ...grain.rupture import rupture_time
from ...physics.constants import GRAVITY
from ...physics.presets import LIQUIDS
from ...physics.scene import Scene, default_scene
from ...surface.analytic import analytic_erosion_rate, integral_I
from .formats import fmt_number, fmt_range, liquid_label
from .sizes import RTOL

__all__ = ["paper_checks", "REPRODUCED", "NOT_REPRODUCED", "UNEXPLAINED"]


#: The two statuses of a stated number.
REPRODUCED, NOT_REPRODUCED = "reproduced", "not reproduced"
#: The explanation of a number that is not reproduced and has none.
UNEXPLAINED = "unexplained"


def _paper(where: str) -> str:
    return f"paper, {where}"


def _docs(section: str) -> str:
    return f"docs/physics.md, section '{section}'"


def _check(name, paper, model, tolerance, passed, *, source, unit="-", note="",
           explanation=None):
    """One stated number. ``explanation`` (why it is not reproduced) is used only when
    ``passed`` is false; without one the number is ``unexplained``."""
    if passed:
        status, why = REPRODUCED, None
    else:
        status = NOT_REPRODUCED
        why = f"explained: {explanation}" if explanation else UNEXPLAINED
    return {"check": name, "paper": paper, "model": model, "unit": unit,
            "tolerance": tolerance, "passed": bool(passed), "status": status,
            "explanation": why, "note": note, "source": source}


def _within_factor(value: float, target: float, factor: float) -> bool:
    return target / factor <= value <= target * factor


def _experiment_scenes(base: Scene) -> list[Scene]:
    """The paper's experiment sets: its liquids on the standard flow; V100 with 500 um beads of
    every material (density set); glass beads of every size with V10, V100, V1000."""
    scenes = [base.replace({"liquid.name": name}) for name in LIQUIDS]
    for mat in ("glass-500", "polystyrene-500", "zirconium-silicate-500",
                "zirconium-oxide-500", "stainless-steel-500"):
        scenes.append(base.replace({"flow.material": mat}))
    for mat in ("glass-200-400", "glass-500", "glass-800-1000", "glass-1000-1300"):
        for liq in ("silicone-v10", "silicone-v100", "silicone-v1000"):
            scenes.append(base.replace({"flow.material": mat, "liquid.name": liq}))
    return scenes


def paper_checks(base: Scene | None = None) -> list[dict]:
    """Recompute the paper's stated numbers, each with its tolerance and status.

    Among them: the inertial and viscous times at ``f = 2 F_cap`` (eqs. (8)-(9) of Lefebvre &
    Jop), the dimensionless numbers, the summed rupture time's overestimate, ``E_s`` of the
    standard set-up (eq. (5)), the closed form (eq. (11)) against the quadrature, and the
    limit ``I -> 1`` of eq. (12).

    Parameters
    ----------
    base : Scene, optional
        The standard set-up (default: the default scene).

    Returns
    -------
    list of dict
        ``check``, ``paper`` (the stated value: a number, a ``[low, high]`` range, or a bound
        such as ``"> 50"``), ``model`` (recomputed, a number or a range), ``unit`` (``"-"``
        for a pure number), ``tolerance``, ``passed`` (within the tolerance), ``status``
        (``"reproduced"`` or ``"not reproduced"``), ``explanation`` (``None`` when
        reproduced, else ``"explained: ..."`` or ``"unexplained"``), ``note`` (how the value
        is recomputed), ``source`` (``"paper, sec. ..."`` or ``"docs/physics.md, section
        '...'"``).
    """
    base = default_scene() if base is None else base
    checks = []
    d = base.derived
    liq = {name: base.replace({"liquid.name": name}) for name in LIQUIDS}
    times = _paper("sec. IV.B.2 (Capillary bridge dynamics), after eqs. (8)-(9)")
    interactions = _paper("sec. IV.A (Assessment of the interactions involved)")
    materials = _paper("sec. II.A (Materials and device)")

    # rupture times at f = 2 F_cap (the paper's a/sqrt(f - F_cap), b/(f - F_cap)), in ms
    t_in = {n: s.derived.inertial_time for n, s in liq.items()}
    lo, hi = min(t_in.values()), max(t_in.values())
    checks.append(_check(
        "t_inert at f = 2 F_cap (the paper's liquids)", 0.1, [lo * 1e3, hi * 1e3],
        "factor 2 (around 0.1 ms)",
        _within_factor(lo, 1e-4, 2.0) and _within_factor(hi, 1e-4, 2.0), unit="ms",
        source=times,
        note=f"a/sqrt(F_cap) with N_c = {d.bridges_per_grain:.3f} bridges; "
             f"{t_in['silicone-v100'] * 1e3:.4g} ms for the standard set-up (one bridge: "
             f"{t_in['silicone-v100'] * math.sqrt(d.bridges_per_grain) * 1e3:.4g} ms)"))
    for name, target in (("silicone-v10", 3e-4), ("silicone-v10000", 0.3)):
        v = liq[name].derived.viscous_time
        checks.append(_check(
            f"t_visc at f = 2 F_cap, {liquid_label(name)}", target * 1e3, v * 1e3, "20 %",
            abs(v / target - 1.0) <= 0.2, unit="ms", source=times,
            note="b/F_cap = (3/2) pi eta r^2 ln(s_c/delta) / (2 pi gamma r cos theta); "
                 "delta = 0.1 um is chosen to reproduce these"))
    # Bond number, capillary length, drainage time
    bo = min(s.derived.bond_number for s in liq.values())
    bo20 = base.replace({"liquid.surface_tension": 0.020}).derived.bond_number
    checks.append(_check("granular Bond number Bo_g = 2 pi gamma r / (m g)", "> 50",
                         min(bo, bo20), "strict", min(bo, bo20) > 50, source=materials,
                         note=f"smallest over the paper's liquids ({bo:.4g}) and gamma = "
                              f"20 mN/m ({bo20:.4g}), 200-400 um glass aggregate"))
    lc = liq["water"].derived.capillary_length
    checks.append(_check("capillary length of water", 2.6, lc * 1e3, "5 %",
                         abs(lc / 2.6e-3 - 1.0) <= 0.05, unit="mm", source=materials,
                         note="sqrt(gamma / (rho g)), gamma = 72 mN/m, rho = 998 kg/m^3"))
    v10 = base.replace({"liquid.viscosity": 0.01, "liquid.density": LIQUIDS["silicone-v10"][
        "density"]})
    td = v10.derived.drainage_time
    need = math.sqrt(0.01 * base.aggregate.diameter
                     / (1e4 * LIQUIDS["silicone-v10"]["density"] * GRAVITY))
    checks.append(_check(
        "drainage time at eta = 10 mPa s", 1e4, td, "factor 3", _within_factor(td, 1e4, 3.0),
        unit="s", source=materials,
        note=f"eta D / (delta^2 rho g) with delta = 0.1 um is {fmt_number(td)} s",
        explanation=f"the paper's 1e4 s needs delta = {need * 1e6:.2g} um, while its viscous "
                    "times (sec. IV.B.2) need delta = 0.1 um; drainage is negligible either "
                    "way"))
    # dimensional force estimates and the Shields number
    r_flow = 0.5 * base.flow.grain_diameter
    f_bagnold = base.flow.grain_density * GRAVITY * base.flow.grain_diameter * math.pi * r_flow**2
    checks.append(_check(
        "Bagnold force estimate tau pi r^2, tau = rho g d", 5e-7, f_bagnold, "30 %",
        abs(f_bagnold / 5e-7 - 1.0) <= 0.3, unit="N",
        source=_paper("sec. IV.A, eq. (3) and F = tau pi r^2"),
        note="rho = 2500 kg/m^3 (solid), d = 300 um, r = 150 um, prefactor 1"))
    # tau_g = rho_flow g h mu: h and mu are not given; the estimate over h = 1-30 d
    rho_flow, mu = 0.6 * base.flow.grain_density, 0.5
    f_h = [rho_flow * GRAVITY * n * base.flow.grain_diameter * mu * math.pi * r_flow**2
           for n in (1.0, 30.0)]
    h = 2.5e-6 / (math.pi * r_flow**2) / (rho_flow * GRAVITY * mu)
    checks.append(_check(
        "gravity force estimate tau pi r^2, tau = rho g h mu", 2.5e-6, f_h,
        "stated value inside the range", f_h[0] <= 2.5e-6 <= f_h[1], unit="N",
        source=_paper("sec. IV.A, eq. (4) and F = tau pi r^2"),
        note=f"h and mu are not given: the range is h = 1-30 grain diameters with mu = 0.5 "
             f"and a flowing packing 0.6; 2.5e-6 N implies h = {h * 1e3:.2g} mm "
             f"({h / base.flow.grain_diameter:.0f} d)"))
    fb = [s.derived.capillary_force_per_bridge for s in liq.values()]
    th_lo, th_hi = f_bagnold / max(fb), 2.5e-6 / min(fb)
    checks.append(_check(
        "Shields number Theta = F / (2 pi gamma r cos theta), dimensional F", [0.005, 0.12],
        [th_lo, th_hi], "each end within a factor 2",
        _within_factor(th_lo, 0.005, 2.0) and _within_factor(th_hi, 0.12, 2.0),
        source=interactions,
        note="F from the Bagnold (low end) and gravity (high end) estimates, over the "
             "paper's liquids; per bridge, as the paper defines it"))
    # Stokes and capillary numbers over the experiment sets
    exp = _experiment_scenes(base)
    st = [s.derived.stokes for s in exp]
    ca = [s.derived.capillary_number for s in exp]
    checks.append(_check(
        "Stokes number St = m v / (eta d^2), v = sqrt(g d)", [1e-3, 10.0], [min(st), max(st)],
        "each end within a factor 3",
        _within_factor(min(st), 1e-3, 3.0) and _within_factor(max(st), 10.0, 3.0),
        source=interactions,
        note="over the paper's experiment sets (liquids; flow density and size sets)"))
    st_w = liq["water"].derived.stokes
    checks.append(_check("Stokes number of water", 20.0, st_w, "20 %",
                         abs(st_w / 20.0 - 1.0) <= 0.2, source=_docs("Dimensionless numbers"),
                         note="the project's number; the paper gives the range only"))
    ca_slow = [s.derived.capillary_number * 3e-3 / s.derived.flow_velocity for s in exp]
    checks.append(_check(
        "capillary number Ca = eta v / gamma, v = sqrt(g d)", [1e-4, 1.0], [min(ca), max(ca)],
        "each end within a factor 3",
        _within_factor(min(ca), 1e-4, 3.0) and _within_factor(max(ca), 1.0, 3.0),
        source=interactions,
        note=f"over the paper's experiment sets; with v = sqrt(g d) Ca reaches "
             f"{fmt_number(max(ca))} for V10000",
        explanation=f"the paper's range matches its measured extraction speed v = 3 mm/s "
                    f"({fmt_range(min(ca_slow), max(ca_slow))}), while its St range needs "
                    "v = sqrt(g d)"))
    sc_r = d.rupture_distance_ratio
    checks.append(_check("s_c/r at W = 0.3 %, theta = 0", 0.18, sc_r, "± 0.005",
                         abs(sc_r - 0.18) <= 0.005,
                         source=_docs("A surface grain and its bridges"),
                         note="self-consistent V/r^3 = 8 pi W/(3 phi N), N = 6 (1 + s_c/r) "
                              "(the paper's sec. III.B relations; the paper gives no value)"))
    # summed-time overestimates (constant law, f = 2 F_cap), in per cent
    cases = (("water (preset: 72 mN/m, 32 deg)", {"liquid.name": "water"}, 0.05),
             ("eta = 1 mPa s, 21 mN/m", {"liquid.viscosity": 1e-3}, 0.05),
             ("V100", {"liquid.name": "silicone-v100"}, 0.05),
             ("V10", {"liquid.name": "silicone-v10"}, 0.14),
             ("V10000", {"liquid.name": "silicone-v10000"}, 0.001))
    for label, ov, target in cases:
        sc = base.replace({**ov, "model.capillary": "constant"})
        f = 2.0 * sc.derived.capillary_force
        err = float(rupture_time(sc, f, model="summed")
                    / rupture_time(sc, f, model="full", rtol=RTOL) - 1.0)
        tol = max(0.3 * target, 0.001)
        explanation = None
        if label.startswith("water"):
            explanation = ("the 5 % holds at eta = 1 mPa s with 21 mN/m (next row): water's "
                           "larger capillary force shortens the viscous time (1/F_cap) more "
                           "than the inertial one (1/sqrt(F_cap)), inertia dominates more and "
                           "the sum is closer")
        checks.append(_check(f"summed rupture time overestimate at f = 2 F_cap, {label}",
                             100.0 * target, 100.0 * err, f"± {100.0 * tol:.2g} %",
                             abs(err - target) <= tol, unit="%",
                             source=_docs("Bridge dynamics under a traction force"),
                             note="full ODE, constant F_cap, delta = 0.1 um",
                             explanation=explanation))
    # the separation-dependent law near threshold
    ratios = []
    names = ("water", "silicone-v10", "silicone-v100", "silicone-v1000", "silicone-v10000")
    for name in names:
        sc = liq[name]
        f = 1.01 * sc.derived.capillary_force
        tc = rupture_time(sc.replace({"model.capillary": "constant"}), f, model="full",
                          rtol=RTOL)
        tw = rupture_time(sc.replace({"model.capillary": "willett-simple"}), f, model="full",
                          rtol=RTOL)
        ratios.append(float(tc / tw))
    checks.append(_check(
        "constant-law over Willett-simple rupture time at f = 1.01 F_cap", [8.0, 30.0],
        [min(ratios), max(ratios)], "each end within a factor 1.5",
        _within_factor(min(ratios), 8.0, 1.5) and _within_factor(max(ratios), 30.0, 1.5),
        source=_docs("Bridge dynamics under a traction force"),
        note="water, V10, V100, V1000, V10000: " + ", ".join(fmt_number(r) for r in ratios),
        explanation="the 8-30 was a figure of an earlier version of the project's physics "
                    "notes, not of the paper; the scipy Radau reference (mcerosion.reference) "
                    "gives the same times as this model, and an independent check also found "
                    "5.6-7.8 (the overdamped limit gives about 8 for water)"))
    # erosion rates
    e_s = analytic_erosion_rate(base, rupture="summed")
    checks.append(_check(
        "E_s of the standard set-up with the fitted F = 7.1e-5 N", [1e2, 1e3], e_s,
        "inside the interval", 1e2 <= e_s <= 1e3, unit="layers/rev",
        source=_docs("What checks of the paper's numbers found"),
        note="F = 7.1e-5 N is the paper's master-curve fit (sec. V.B); the experiments give E "
             "of order 1: the absolute rate is a calibration question"))
    e_cf = analytic_erosion_rate(base, rupture="summed", method="closed-form")
    checks.append(_check(
        "closed form eq. (11) against the direct quadrature", 0.0, e_cf / e_s - 1.0, "1e-8",
        abs(e_cf / e_s - 1.0) <= 1e-8, source=_docs("The erosion rate"),
        note="relative difference E_closed / E_quadrature - 1 on the standard set-up"))
    i_small = integral_I(1e-6, 1e-6)
    checks.append(_check("I(F0/F_cap -> 0, (a/b) sqrt(F0) -> 0)", 1.0, i_small, "1e-4",
                         abs(i_small - 1.0) <= 1e-4,
                         source=_paper("sec. IV.B.3 (Erosion rate), after eq. (12)"),
                         note=f"I(1e-6, 1e-6) - 1 = {fmt_number(i_small - 1.0)}"))
    return checks
