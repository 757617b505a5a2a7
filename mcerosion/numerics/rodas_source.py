"""The source of a compiled CPU kernel (numba) that integrates many 2-state systems with a
Rosenbrock method of :mod:`mcerosion.numerics.rodas`, one lane per system.

Why generated source: a loop over lanes vectorises (as many float64 lanes per instruction as
the CPU's vectors hold, :func:`mcerosion.numerics.vecmath.vector_width`: 4 with AVX2, 8 with
AVX-512) only if its body is straight-line code, with no inner loop and no call. So the method's
stages are written out with the tableau's numbers in them, and the system's right-hand side
and Jacobian are pasted in as lines of code (:class:`LaneSystem`). :func:`kernel_source`
returns the text of a Python module; :func:`load_kernel` writes it to a file named by its hash
and imports it, so that numba caches the compiled kernel on disk beside it (one compilation
per configuration and machine).

The algorithm is that of :func:`mcerosion.numerics.rodas.integrate` (same stages, error
control, step-size factor, statuses and event location by Newton's method on the step
length), for runs from ``t = 0`` with no end time and one event, ``u[0] >= upper``: what a
rupture solve needs. Each pass over a working set of lanes steps every lane in it; a lane
whose system has stopped takes the call's next system (``refill``, the default), or, in the
older schedule, keeps its state until all lanes of the call have stopped. A lane's result
depends on neither the others nor the schedule.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .rodas import Status, Tableau

__all__ = ["LaneSystem", "WORKING_SET", "kernel_source", "live_passes", "load_kernel", "step_lines",
           "attempt_lines", "renamed"]


@dataclass(frozen=True)
class LaneSystem:
    """A 2-state autonomous system ``u' = f(u)``, ``u = (u0, u1)``, as lines of code.

    Each field but ``name`` and ``coefficients`` is a function returning a list of Python
    statements (strings, no indentation) that read the lane's coefficients by their names,
    the arguments' names, and may define temporaries starting with ``_``:

    - ``rhs(u0, u1)`` assigns ``du0, du1``: ``f(u)``;
    - ``linearisation(u0, u1)`` assigns ``du0, du1`` and the Jacobian ``j00, j01, j10, j11``;
    - ``start(u0, u1)`` assigns ``h0`` (the first trial step) and each name of ``carried``:
      per-lane constants of the run, computed once from the initial state;
    - ``norm(u0, u1, v0, v1, e0, e1)`` assigns ``en``, the error norm of a step from ``u`` to
      ``v`` with error estimate ``e`` (may read the ``carried`` names and ``rtol``): the step
      is accepted when ``en <= 1``.

    ``coefficients``: names of the per-lane inputs (rows of the kernel's ``coef`` array);
    ``upper`` and ``active``: expressions of them, the event threshold on ``u0`` and whether
    the lane is integrated at all.
    """

    name: str
    coefficients: tuple[str, ...]
    upper: str
    active: str
    rhs: object
    linearisation: object
    start: object
    norm: object
    carried: tuple[str, ...] = field(default=())


def step_lines(tab: Tableau, system: LaneSystem, u0: str, u1: str, h: str) -> list[str]:
    """Lines of one step of ``tab`` from ``(u0, u1)`` of length ``h``, after the
    linearisation at ``u`` (``du0, du1, j..``): assign ``v0, v1`` (the new state) and ``e0,
    e1`` (the error estimate). The arithmetic is :func:`mcerosion.numerics.rodas.step`'s, with
    the 2x2 systems solved by Cramer's rule, ``1/det`` and ``1/h`` computed once."""
    lines = [
        f"_diag = 1.0 / ({h} * {tab.gamma!r})",
        "_m00 = _diag - j00", "_m01 = 0.0 - j01", "_m10 = 0.0 - j10", "_m11 = _diag - j11",
        "_idet = 1.0 / (_m00 * _m11 - _m01 * _m10)",
        f"_ih = 1.0 / {h}",
    ]
    for i in range(tab.stages):
        if 1 <= i < len(tab.A):
            for c, u in ((0, u0), (1, u1)):
                terms = " + ".join(f"{a!r} * _k{c}_{j}" for j, a in enumerate(tab.A[i]))
                lines.append(f"_s{c} = {u} + ({terms})")
        elif i >= len(tab.A):  # the stiffly accurate stages sit at u_{i-1} + k_{i-1}
            lines += [f"_s0 = _s0 + _k0_{i - 1}", f"_s1 = _s1 + _k1_{i - 1}"]
        if i == 0:
            lines += ["_b0 = du0", "_b1 = du1"]
        else:
            lines += renamed(system.rhs("_s0", "_s1"), "_b0", "_b1")
            for c in (0, 1):
                terms = " + ".join(f"{a!r} * _k{c}_{j}" for j, a in enumerate(tab.C[i]))
                lines.append(f"_b{c} = _b{c} + ({terms}) * _ih")
        lines += [f"_k0_{i} = (_m11 * _b0 - _m01 * _b1) * _idet",
                  f"_k1_{i} = (_m00 * _b1 - _m10 * _b0) * _idet"]
    last = tab.stages - 1
    lines += [f"v0 = _s0 + _k0_{last}", f"v1 = _s1 + _k1_{last}",
              f"e0 = _k0_{last}", f"e1 = _k1_{last}"]
    return lines


def attempt_lines(tab: Tableau, system: LaneSystem) -> list[str]:
    """Lines of a pass's attempted step from ``(z, w)`` of length ``hh``: the linearisation,
    the step (``v0, v1``, error estimate ``e0, e1``), its error norm ``en`` and ``_slope``, the
    new state's ``dz/dt`` (for the event's Newton iterates)."""
    return (system.linearisation("z", "w") + step_lines(tab, system, "z", "w", "hh")
            + system.norm("z", "w", "v0", "v1", "e0", "e1")
            + renamed(system.rhs("v0", "v1"), "_slope", "_unused"))


def renamed(lines: list[str], out0: str, out1: str) -> list[str]:
    """``rhs`` lines with their outputs ``du0, du1`` renamed (whole words only)."""
    return [re.sub(r"\bdu1\b", out1, re.sub(r"\bdu0\b", out0, line)) for line in lines]


#: Internal codes of a lane locating its event: the Newton iterates 1-3, then the last step.
_LOCATING = (-1, -2, -3, -4)


#: Slots of the refill schedule's working set (:func:`kernel_source`): a multiple of the
#: vector width times the two vectors in flight (8 or 16 lanes). A pass has a fixed cost (the
#: vector loop's run-time checks, the scan for stopped lanes): measured on the bridge kernel
#: (AVX2, constant law, 1024 equal forces, where no lane waits in either schedule), 32 slots
#: ran at 0.94x the older schedule's speed and 128 at 1.04x. The passes after the last system
#: has started cover the live slots only, so a larger set costs little at the end.
WORKING_SET = 128


def kernel_source(tab: Tableau, system: LaneSystem, refill: bool = True,
                  working_set: int = WORKING_SET) -> str:
    """The Python source of a module defining ``kernel(coef, t, u0, u1, h, status, steps,
    rejected, rtol, max_steps)``, the integration of ``system`` by ``tab`` over the lanes.

    ``coef`` is a float64 array ``(len(system.coefficients), B)``; ``t, u0, u1, h`` float64
    and ``status, steps, rejected`` int64 arrays of ``B``, written on return: the time and state
    at the event (or where the lane stopped), the last step length, a :class:`Status` code and
    the accepted and rejected steps. The module's ``SIGNATURE`` is the kernel's numba type.

    One pass over the lanes takes one step in each: a lane that is running attempts its next
    step; a lane whose accepted step crossed the event then takes four more passes to locate
    it, as :func:`mcerosion.numerics.rodas.integrate` does after its loop (every iterate a full
    step from the start of the crossing step: the secant guess from the crossing step itself,
    three Newton iterates on the step length with the derivative ``f(v)[0]``, and the step to
    the event). So the kernel holds one copy of the step's code, which halves its compilation.

    The schedule: with ``refill=False`` every one of the ``B`` lanes steps in every pass until
    all have stopped, so a call costs its slowest lane's passes times ``B``. With ``refill=True``
    (the default) the passes step a working set of ``working_set`` slots (capped at ``B``),
    each holding one system (its coefficients, state and step copied in); after each pass a
    scalar loop writes the systems that have stopped to the outputs and puts the next unstarted
    system of the call in their slot (those that are not ``active`` take none: their outputs
    are written at the start), so that a call costs about its mean passes times ``B``. A slot
    left empty keeps its last system's (finite) state and a stopped status, so it changes
    nothing. Each system's arithmetic is the same in both (the same lines; the first step and
    carried constants computed by the same loop over all ``B`` first), so the numbers are the
    same, bit for bit. Once no system is left to start, the live slots are moved to the front
    whenever half are empty, and the passes cover them only. The refill kernel returns its
    lane-passes, the slots its passes covered (``int64``; the other returns nothing).
    """
    coefs = system.coefficients
    carried = system.carried
    running, first_locating, last_locating = Status.RUNNING, _LOCATING[0], _LOCATING[-1]

    def block(lines, depth):
        pad = " " * depth
        return [pad + line for line in lines]

    kind = "int64" if refill else "void"
    src = [
        f'"""Generated by mcerosion.numerics.rodas_source: {tab.name} on {system.name}'
        + (f" (refilled working set of {working_set} lanes)" if refill else "") + '."""',
        "import math",
        "import numba",
    ] + (["import numpy as np"] if refill else []) + [
        "from mcerosion.numerics.vecmath import exp, step_factor",
        "",
        f"SIGNATURE = ('{kind}(float64[:, ::1], float64[::1], float64[::1], float64[::1], "
        "float64[::1], int64[::1], int64[::1], int64[::1], float64, int64)')",
        "",
        "",
        "@numba.njit(SIGNATURE, cache=True, nogil=True, error_model='numpy', boundscheck=False,",
        "            fastmath={'contract'})",
        "def kernel(coef, t_a, z_a, w_a, h_a, st_a, n_a, rj_a, rtol, max_steps):",
        "    B = t_a.size",
        f"    tiny_step = {64 * 2.220446049250313e-16!r}",
        "    h0_a = h_a.copy()",
        "    s_a = h_a.copy()  # the step length a locating lane tries",
    ]
    src += [f"    {c}_a = h_a.copy()" for c in carried]
    # start: first trial step and the per-lane constants
    src += ["    for i in range(B):"]
    src += block([f"{name} = coef[{k}, i]" for k, name in enumerate(coefs)], 8)
    src += block(["z = 0.0", "w = 0.0"] + system.start("z", "w"), 8)
    src += block(["h_a[i] = h0", "h0_a[i] = h0", "s_a[i] = h0", "t_a[i] = 0.0", "z_a[i] = 0.0",
                  "w_a[i] = 0.0", "n_a[i] = 0", "rj_a[i] = 0",
                  f"st_a[i] = {running} if ({system.active}) else {Status.END}"]
                 + [f"{c}_a[i] = {c}" for c in carried], 8)
    if not refill:
        src += ["    busy = B", "    while busy > 0:", "        busy = 0",
                "        for i in range(B):"]
        src += block(_pass(tab, system, "coef", "_a", "i", count=True), 12)
        return "\n".join(src) + "\n"
    # the working set: slot j holds system g_w[j] (-1: none); every slot starts empty, stopped,
    # with finite numbers (system 0's coefficients); no more slots than systems
    state = ("t", "z", "w", "h", "s", "h0") + tuple(carried)
    src += [
        f"    W = min({working_set}, B)",
        f"    coef_w = np.empty(({len(coefs)}, W))",
        "    for j in range(W):",
        f"        for k in range({len(coefs)}):",
        "            coef_w[k, j] = coef[k, 0]",
    ]
    src += [f"    {c}_w = np.ones(W)" for c in ("h", "s", "h0") + tuple(carried)]
    src += [f"    {c}_w = np.zeros(W)" for c in ("t", "z", "w")]
    src += [f"    st_w = np.full(W, {Status.END}, dtype=np.int64)",
            "    n_w = np.zeros(W, dtype=np.int64)", "    rj_w = np.zeros(W, dtype=np.int64)",
            "    g_w = np.full(W, -1, dtype=np.int64)",
            "    nxt = 0", "    lane_passes = 0", "    while True:", "        live = 0",
            "        for j in range(W):",
            "            st = st_w[j]",
            f"            if (st == {running}) | ((st <= {first_locating}) & "
            f"(st >= {last_locating})):",
            "                live += 1", "                continue",
            "            g = g_w[j]",
            "            if g >= 0:  # done: its results to the outputs",
            "                g_w[j] = -1"]
    src += block([f"{a}_a[g] = {a}_w[j]" for a in ("t", "z", "w", "h", "st", "n", "rj")], 16)
    src += ["            while nxt < B and st_a[nxt] != " f"{running}:  # inactive: written",
            "                nxt += 1",
            "            if nxt < B:  # the next system into the slot",
            "                g = nxt", "                nxt += 1", "                g_w[j] = g",
            f"                for k in range({len(coefs)}):",
            "                    coef_w[k, j] = coef[k, g]"]
    src += block([f"{a}_w[j] = {a}_a[g]" for a in state + ("st", "n", "rj")], 16)
    # no system left to start and half the slots or more empty: the live slots move to the
    # front and the passes cover them only (rounded up to 8 lanes, AVX2's two vectors)
    moved = [f"{c}_w[c] = {c}_w[j]" for c in state + ("st", "n", "rj", "g")]
    src += ["                live += 1",
            "        if live == 0:", "            break",
            "        if nxt >= B and 2 * live <= W and W > 8:",
            "            c = 0",
            "            for j in range(W):",
            "                st = st_w[j]",
            f"                if (st == {running}) | ((st <= {first_locating}) & "
            f"(st >= {last_locating})):",
            "                    if c != j:",
            f"                        for k in range({len(coefs)}):",
            "                            coef_w[k, c] = coef_w[k, j]"]
    src += block(moved, 24)
    src += ["                    c += 1",
            "            W = max(8, (c + 7) // 8 * 8)",
            "            for j in range(c, W):  # stale copies: stopped, no system",
            f"                st_w[j] = {Status.END}",
            "                g_w[j] = -1",
            "        lane_passes += W",
            "        for i in range(W):"]
    src += block(_pass(tab, system, "coef_w", "_w", "i", count=False), 12)
    src += ["    return lane_passes"]
    return "\n".join(src) + "\n"


def _pass(tab: Tableau, system: LaneSystem, coef: str, suffix: str, i: str,
          count: bool) -> list[str]:
    """The lines of one pass's step of lane ``i``, on the per-lane arrays ``coef`` and
    ``<name><suffix>`` (``count``: add the lanes still running or locating to ``busy``)."""
    running, first_locating, last_locating = Status.RUNNING, _LOCATING[0], _LOCATING[-1]
    x = suffix
    body = [f"{name} = {coef}[{k}, {i}]" for k, name in enumerate(system.coefficients)]
    body += [f"{c} = {c}{x}[{i}]" for c in system.carried] + [
        f"t = t{x}[{i}]", f"z = z{x}[{i}]", f"w = w{x}[{i}]", f"h = h{x}[{i}]",
        f"st = st{x}[{i}]", f"steps = n{x}[{i}]", f"rej = rj{x}[{i}]", f"s = s{x}[{i}]",
        f"h0 = h0{x}[{i}]",
        "upper = " + system.upper,
        # every load unconditional: a load under a condition keeps the loop from vectorising
        f"run = st == {running}",
        f"locating = (st <= {first_locating}) & (st >= {last_locating})",
        "hh = h if run else s",
    ]
    body += attempt_lines(tab, system)
    body += [
        # a running lane: judge its step
        "finite = (v0 - v0 == 0.0) & (v1 - v1 == 0.0) & (en - en == 0.0)",
        "accept = finite & (en <= 1.0)",
        "hit = accept & (v0 >= upper)",
        f"fac = step_factor(en, {tab.error_exponent!r}) if finite else 0.25",
        "fac = min(max(fac, 0.2), 6.0)",
        "fac = fac if accept else min(fac, 0.9)",
        "hn = h if hit else h * fac",
        "n_new = steps + (1 if accept else 0)",
        "rj_new = rej + (0 if accept else 1)",
        f"st_run = ({first_locating} if hit else ({Status.MAX_STEPS} if n_new + rj_new >= "
        f"max_steps else ({Status.STEP_TOO_SMALL} if hn <= tiny_step * max(t, h0)"
        f" else {running})))",
        f"st_run = {Status.NONFINITE} if ((not finite) & (rj_new > 64)) else st_run",
        "move = run & accept & (not hit)",
        # the secant guess of the event from the crossing step (a running lane that hit), or
        # the Newton iterate (a locating lane)
        "frac = (upper - z) / (v0 - z)",
        "secant = h * min(max(frac, 1e-3), 1.0)",
        "newton = hh - (v0 - upper) / (_slope if _slope != 0.0 else 1.0)",
        "newton = min(max(newton, 1e-6 * h), h)",
        f"last = locating & (st == {last_locating})",
        f"st_loc = {Status.UPPER} if last else st - 1",
        f"t{x}[{i}] = t + hh if (move | last) else t",
        f"z{x}[{i}] = v0 if move else (upper if last else z)",
        f"w{x}[{i}] = v1 if (move | last) else w",
        f"h{x}[{i}] = hn if run else h",
        f"s{x}[{i}] = secant if run else (newton if locating else hh)",
        "st_new = st_run if run else (st_loc if locating else st)",
        f"st{x}[{i}] = st_new",
        f"n{x}[{i}] = n_new if run else steps",
        f"rj{x}[{i}] = rj_new if run else rej",
    ]
    if count:
        body += [f"busy += 1 if ((st_new == {running}) | ((st_new <= {first_locating}) & "
                 f"(st_new >= {last_locating}))) else 0"]
    return body


def live_passes(status, steps, rejected):
    """The passes a kernel of :func:`kernel_source` spends on each lane while it is live: its
    accepted and rejected steps and, for a lane that reached its event, the four that locate
    it (0 for a lane that was not ``active``)."""
    import numpy as np

    status = np.asarray(status)
    return (np.asarray(steps, dtype=np.int64) + np.asarray(rejected, dtype=np.int64)
            + 4 * (status == Status.UPPER))


def load_kernel(source: str, folder: str | os.PathLike | None):
    """Import the module of ``source`` (:func:`kernel_source`) and return its ``kernel``.

    With ``folder``, the source is written there as ``kernel_<hash>.py`` (its hash, and that of
    :mod:`mcerosion.numerics.vecmath`, which it inlines, so that any change makes a new file)
    and numba caches the compiled kernel beside it; an existing file is reused, never
    rewritten (its date keys numba's cache). ``None``, or a folder that cannot be written:
    compiled in memory, every process again.
    """
    vecmath = Path(__file__).with_name("vecmath.py").read_bytes()
    digest = hashlib.sha256(source.encode() + vecmath).hexdigest()[:20]
    name = f"mcerosion_kernel_{digest}"
    if name in sys.modules:
        return sys.modules[name].kernel
    path = None
    if folder is not None:
        try:
            os.makedirs(folder, exist_ok=True)
            path = Path(folder) / f"{name}.py"
            if not path.exists():
                tmp = path.with_suffix(f".{os.getpid()}.tmp")
                tmp.write_text(source)
                os.replace(tmp, path)
        except OSError:
            path = None
    try:
        if path is None:
            module = type(sys)(name)
            sys.modules[name] = module
            # numba's disk cache needs a file: compile in memory here
            code = compile(source.replace("cache=True", "cache=False"), f"<{name}>", "exec")
            exec(code, module.__dict__)
        else:
            spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(spec)
            # registered first: numba's cache imports the module by name when it loads it
            sys.modules[name] = module
            spec.loader.exec_module(module)
    except BaseException:
        # a kernel that failed to compile is not left half-imported for the next call
        sys.modules.pop(name, None)
        raise
    return module.kernel

