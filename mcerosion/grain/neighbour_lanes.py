"""The bridge equation of a grain with several bridges of their own sizes, as lines of code for
the compiled time-domain kernel (:mod:`mcerosion.surface.segment_source`): the lanes of
:mod:`mcerosion.surface.neighbour_sites` (``aggregate.neighbours = "random"``).

A grain with ``S`` bridge slots (the first ``n = ceil(N_c)`` its bridges, sorted by rupture
level, the rest padding) follows, all gaps equal and every lever arm the grain's radius::

    z' = w,   w' = (phi - F(z) - V(z) w) / (mu x) - w^2,   x = x0 e^z,
    F(z) = sum_k on_k cap_k F_k(z),   V(z) = sum_k on_k vis_k g_k(z),

``on_k`` 1 for an intact bridge and 0 for a broken one, ``F_k`` the scene's capillary law at
the bridge's own gap ratio and volume, ``g_k`` its viscous factor: the right-hand side of
:func:`mcerosion.grain.pivot_kernel.integrate_segment` with ``lam = 1``, summed term by term in
slot order as there, with its step control (the first step and scales from the intact bridges'
viscous coefficient and static force, the event at ``upper``, the next rupture level). The
Jacobian is written out by hand. A padding slot has ``cap = vis = 0``, so it adds nothing.

With ``levers`` (the rolling grain's lanes, :mod:`mcerosion.surface.pivot_sites`), each bridge
has its lever arm over the reference bridge's, ``lam_k`` in ``(0, 1]``: its gap is
``x_k = x0 (1 + lam_k (e^z - 1))``, its static force ``lam_k cap_k F_k(x_k)`` and its viscous
coefficient ``lam_k^2 vis_k g_k(x_k) x / x_k``, as in
:func:`~mcerosion.grain.pivot_kernel.bridge_terms`; the laws take ``ln x_k`` (a
:func:`~mcerosion.numerics.vecmath.log` per bridge) and the chain rule ``d ln x_k / dz =
lam_k e^z / (1 + lam_k (e^z - 1))``. The rows carry ``lam_k cap_k`` and ``lam_k^2 vis_k``.
Without ``levers`` every ``lam_k`` is 1 and the lines are those above, term for term.

:func:`coefficients` turns the pivot-lane fields of a
:class:`~mcerosion.surface.neighbour_sites.NeighbourBlock` into the kernel's per-grain rows
(:func:`grain_rows`); the slots' ``on_k`` and ``upper`` are set by the kernel from the grain's
broken count at the start of each integration.
"""

from __future__ import annotations

import math

import numpy as np

from ..physics.capillary import willett_full_coefficients
from .bridge_kernel import CAPILLARY_LAWS, VISCOUS_LAWS

__all__ = ["CAPILLARY_LAWS", "VISCOUS_LAWS", "bridge_names", "grain_rows", "lane_system",
           "coefficients"]

_TINY = math.sqrt(np.finfo(np.float64).tiny)


def bridge_names(capillary_law: str, viscous_law: str, k: int, levers: bool = False) -> list[str]:
    """The coefficients of bridge slot ``k`` (``levers``: its lever arm ``lam`` first)."""
    names = ["lam"] if levers else []
    names += {"constant": ["cap"], "willett-simple": ["cap", "sp"],
              "willett-full": ["cap", "off", "fa", "fb", "fc", "fd"]}[capillary_law] + ["vis"]
    if viscous_law == "pitois":
        names += ["sg", "pa"]
    return [f"{name}{k}" for name in names]


def _per_grain(capillary_law: str, viscous_law: str, slots: int, levers: bool) -> list[str]:
    names = ["mu", "x0", "inv_mu_x0"]
    for k in range(slots):
        names += bridge_names(capillary_law, viscous_law, k, levers)
    return names


def grain_rows(capillary_law: str, viscous_law: str, slots: int,
               levers: bool = False) -> tuple[str, ...]:
    """Rows of the kernel's per-grain ``coef``: the lane's coefficients, the threshold (the
    static force of every bridge at contact) and the rupture levels ``zr0 ..`` (``inf`` for
    padding)."""
    return tuple(_per_grain(capillary_law, viscous_law, slots, levers) + ["threshold"]
                 + [f"zr{k}" for k in range(slots)])


def lane_system(capillary_law: str, viscous_law: str, slots: int, levers: bool = False):
    """The :class:`~mcerosion.numerics.rodas_source.LaneSystem` of a grain with ``slots``
    bridge slots (module docstring; ``levers``: bridges with lever arms of their own): ``u =
    (z, w)``; coefficients ``phi``, the per-grain rows but the threshold and levels, ``on0 ..``
    and ``upper``."""
    from ..numerics.rodas_source import LaneSystem

    if capillary_law not in CAPILLARY_LAWS or viscous_law not in VISCOUS_LAWS:
        raise ValueError(f"laws ({capillary_law!r}, {viscous_law!r}) are not allowed: the "
                         f"kernel has {CAPILLARY_LAWS} and {VISCOUS_LAWS}")
    needs_ez = levers or capillary_law == "willett-simple" or viscous_law == "pitois"
    # with levers and the constant law, the viscous terms give the gap's lines
    gap_in_viscous = levers and capillary_law == "constant"
    ks = range(slots)

    def gap(k):
        """The bridge's gap over x0 (``_ez`` without levers) and, with levers, its chain
        factor ``_dl{k}``, d ln x_k / dz, and ``_xr{k}``, x / x_k."""
        if not levers:
            return "_ez", []
        return f"_xk{k}", [f"_xk{k} = 1.0 + lam{k} * (_ez - 1.0)", f"_xr{k} = _ez / _xk{k}",
                           f"_dl{k} = lam{k} * _xr{k}"]

    def chain(name, k):
        """``name`` (a derivative in ln x_k) as a derivative in z."""
        return [f"{name} = {name} * _dl{k}"] if levers else []

    def capillary(z, k):
        if capillary_law == "constant":
            return [f"_F{k} = cap{k}", f"_dF{k} = 0.0"]
        xk, lines = gap(k)
        if capillary_law == "willett-simple":
            return lines + [f"_sp{k} = sp{k} * {xk}",
                            f"_D{k} = 1.0 + _sp{k} * (2.1 + 10.0 * _sp{k})",
                            f"_F{k} = cap{k} / _D{k}",
                            f"_dF{k} = -_F{k} * _sp{k} * (2.1 + 20.0 * _sp{k}) / _D{k}",
                            *chain(f"_dF{k}", k)]
        log_gap = f"log(_xk{k})" if levers else z
        return lines + [f"_l{k} = {log_gap} + off{k}",
                        f"_e{k} = fb{k} * exp(fc{k} * _l{k} + fd{k} * _l{k} * _l{k})",
                        f"_F{k} = cap{k} * exp(fa{k} - _e{k})",
                        f"_dF{k} = -_F{k} * _e{k} * (fc{k} + 2.0 * fd{k} * _l{k})",
                        *chain(f"_dF{k}", k)]

    def viscous(k, with_gap=False):
        """``_g{k}``, ``_dg{k}``: the viscous factor times x / x_k and its derivative in z
        (``with_gap``: the gap's lines first, where the capillary law has not given them)."""
        if viscous_law == "reynolds":
            if not levers:
                return []
            # g = x / x_k: d/dz = g (1 - dl)
            return (gap(k)[1] if with_gap else []) + [
                f"_g{k} = _xr{k}", f"_dg{k} = _xr{k} * (1.0 - _dl{k})"]
        xk, lines = gap(k)
        out = (lines if with_gap else []) + [
            f"_sg{k} = sg{k} * {xk}", f"_q{k} = math.sqrt(_sg{k} * _sg{k} + pa{k})",
            f"_r{k} = pa{k} / (_q{k} * (_q{k} + _sg{k}))", f"_g{k} = _r{k} * _r{k}",
            f"_dg{k} = -2.0 * _g{k} * _sg{k} * (_sg{k} + _q{k}) / (_q{k} * _q{k})"]
        if levers:
            # (g x / x_k)' = x / x_k (g' dl + g (1 - dl))
            out += [f"_dg{k} = _xr{k} * (_dg{k} * _dl{k} + _g{k} * (1.0 - _dl{k}))",
                    f"_g{k} = _g{k} * _xr{k}"]
        return out

    def total(name, term):
        """``name = sum_k on_k term(k)``, in slot order."""
        return [f"{name} = on0 * {term(0)}"] + [f"{name} = {name} + on{k} * {term(k)}"
                                              for k in ks if k > 0]

    def visc_total():
        if viscous_law == "reynolds" and not levers:
            return total("_V", lambda k: f"vis{k}") + ["_dV = 0.0"]
        return (total("_V", lambda k: f"vis{k} * _g{k}")
                + total("_dV", lambda k: f"vis{k} * _dg{k}"))

    def terms(z):
        lines = [f"_imx = inv_mu_x0 * exp(-{z})"]  # 1 / (mu x), x = x0 e^z
        if needs_ez:
            lines.append(f"_ez = exp({z})")
        for k in ks:
            lines += capillary(z, k) + viscous(k, with_gap=gap_in_viscous)
        return (lines + total("_F", lambda k: f"_F{k}") + total("_dF", lambda k: f"_dF{k}")
                + visc_total())

    def rhs(z, w):
        return terms(z) + [f"_dr = phi - _F - _V * {w}", f"du0 = {w}",
                           f"du1 = _dr * _imx - {w} * {w}"]

    def linearisation(z, w):
        return rhs(z, w) + ["j00 = 0.0", "j01 = 1.0",
                            f"j10 = (-_dF - _dV * {w}) * _imx - _dr * _imx",
                            f"j11 = -_V * _imx - 2.0 * {w}"]

    def start(z, w):
        tiny = repr(_TINY)
        return terms(z) + total("_nu", lambda k: f"vis{k}") + [
            f"_x = x0 * exp({z})",
            f"_net = max(abs(phi - _F), {tiny})",
            "tm = _nu * max(upper, 1.0) / _net + math.sqrt(2.0 * mu / _net)",
            f"_tr = mu * _x / max(_nu, {tiny})",
            "_ts = math.sqrt(2.0 * mu * _x / _net)",
            "h0 = 1e-2 * min(min(_tr, _ts), tm)",
            f"_zs = min(_net / max(abs(_dF), {tiny}), 1.0)",
            "floor = max(_zs, upper * 1e-12)",
        ]

    def norm(z, w, z1, w1, e0, e1):
        lines = [f"_zm = min({z}, {z1})", "_imx = inv_mu_x0 * exp(-_zm)"]
        if viscous_law == "pitois" or levers:
            lines.append("_ez = exp(_zm)")
            for k in ks:
                lines += viscous(k, with_gap=True)
            lines += total("_V", lambda k: f"vis{k} * _g{k}")
        else:
            lines += total("_V", lambda k: f"vis{k}")
        return lines + [
            "_persist = 1.0 / (1.0 / tm + _V * _imx)",
            f"_scale = rtol * (max(abs({z}), abs({z1})) + floor)",
            f"_n0 = {e0} / _scale", f"_n1 = {e1} * _persist / _scale",
            "en = math.sqrt(0.5 * (_n0 * _n0 + _n1 * _n1))",
        ]

    return LaneSystem(
        name=f"the bridge equation of {slots} bridge slots"
             + (" with lever arms" if levers else "") + f" ({capillary_law}, {viscous_law})",
        coefficients=("phi", *_per_grain(capillary_law, viscous_law, slots, levers),
                      *(f"on{k}" for k in ks), "upper"),
        upper="upper", active="phi > 0.0",
        rhs=rhs, linearisation=linearisation, start=start, norm=norm, carried=("tm", "floor"),
    )


def coefficients(bridges: dict, mu, x0: float, contact_angle: float, capillary_law: str,
                 viscous_law: str, levers: bool = False) -> np.ndarray:
    """The kernel's per-grain rows (:func:`grain_rows`), a C-ordered ``(rows, ...)`` float64
    array, from the pivot-lane fields ``bridges`` (``lam``, ``cap``, ``vis``, ``gapr``,
    ``vol``, ``zr``: ``(..., S)``, every lever arm ``lam`` 1, or 0 for padding; with
    ``levers``, ``lam`` in ``(0, 1]``, 0 for padding) and the grains' inertia coefficients
    ``mu`` (``(...)``); ``x0`` and ``contact_angle`` the scene's."""
    b = {k: np.asarray(v, dtype=np.float64) for k, v in bridges.items()}
    lam = b["lam"]
    if levers:
        if not np.all((lam >= 0.0) & (lam <= 1.0)):
            raise ValueError("a lever-arm lane has a lever arm outside [0, 1] of the "
                             "reference bridge's")
        on = lam > 0.0
    else:
        if not np.all((lam == 1.0) | (lam == 0.0)):
            raise ValueError("a neighbours lane has a lever arm other than the grain's radius")
        on = lam == 1.0
    slots = lam.shape[-1]
    mu = np.asarray(mu, dtype=np.float64)
    cos_t = math.cos(contact_angle)
    gapr = np.where(on, b["gapr"], 1.0)
    vol = np.where(on, b["vol"], 1.0)
    # the static force's lever lam and the viscous one's lam^2 (1 without levers)
    arm = np.where(on, lam, 0.0) if levers else on.astype(np.float64)
    cap = np.where(on, b["cap"], 0.0) * (arm if levers else 1.0)
    rows = {"mu": mu, "x0": np.full(mu.shape, x0), "inv_mu_x0": 1.0 / (mu * x0)}
    static0 = []
    for k in range(slots):
        g, v = gapr[..., k], vol[..., k]
        if levers:
            rows[f"lam{k}"] = arm[..., k]
        if capillary_law == "willett-full":
            off = np.log(0.5 * x0 * g) - 0.5 * np.log(v)
            coef = willett_full_coefficients(contact_angle, np.log(v))
            rows[f"cap{k}"] = cap[..., k]
            rows[f"off{k}"] = off
            for name, c in zip(("fa", "fb", "fc", "fd"), coef):
                rows[f"{name}{k}"] = np.broadcast_to(c, off.shape)
            e = coef[1] * np.exp(coef[2] * off + coef[3] * off * off)
            static0.append(cap[..., k] * np.exp(coef[0] - e))
        else:
            rows[f"cap{k}"] = cap[..., k] * cos_t
            if capillary_law == "willett-simple":
                sp = 0.5 * x0 * g * np.sqrt(1.0 / v)
                rows[f"sp{k}"] = sp
                static0.append(rows[f"cap{k}"] / (1.0 + sp * (2.1 + 10.0 * sp)))
            else:
                static0.append(rows[f"cap{k}"])
        vis = np.where(on[..., k], b["vis"][..., k], 0.0)
        rows[f"vis{k}"] = vis * arm[..., k] * arm[..., k] if levers else vis
        if viscous_law == "pitois":
            rows[f"sg{k}"] = x0 * g
            rows[f"pa{k}"] = 2.0 * v / np.pi
    threshold = static0[0]
    for term in static0[1:]:
        threshold = threshold + term
    rows["threshold"] = threshold
    for k in range(slots):
        rows[f"zr{k}"] = np.where(on[..., k], b["zr"][..., k], np.inf)
    names = grain_rows(capillary_law, viscous_law, slots, levers)
    return np.ascontiguousarray(np.stack([np.broadcast_to(rows[n], mu.shape) for n in names]))
