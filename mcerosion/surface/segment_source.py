"""The source of the compiled CPU kernel (numba) of the time-domain Monte Carlo: whole drum
revolutions of many surface sites, each a sequence of constant-force segments whose pieces
are integrated by a Rosenbrock method of :mod:`mcerosion.numerics.rodas`.

It is the loop of :func:`mcerosion.surface.time_domain_kernel.compiled_revolution` (one-size
kernel) written for a CPU: the same iterations (one integration until rupture, contact or the
end of the segment, then the bookkeeping: layers, the per-pulse cap, the healing rule, the
next segment, the time out of the flow), the same statuses, the same arithmetic to rounding.
How it runs:

- **Slots.** A working set of ``working_set`` slots each holds one integration: the passes
  step every slot at once, in one loop that LLVM vectorises (the method's stages written out
  as straight-line code, as in :mod:`mcerosion.numerics.rodas_source`, with an end time and
  two events, ``z >= L`` and ``z <= 0`` coming down). After each pass a scalar loop takes the
  slots whose integration has stopped, finishes that iteration of their site (the
  bookkeeping) and runs the site on to its next integration, which goes into the same slot;
  a site that is done or waiting leaves the slot to the call's next site. So no slot waits
  for a slow one, and a call costs about its sites' mean work.
- **Forces.** The forces (reduced) and, with exponential renewal, the full durations of each
  site's segments come in blocks: columns ``0 .. K - 1`` of ``phi_b`` and ``full_b`` are the
  site's segments ``base .. base + K - 1`` of the revolution, drawn by the caller from the
  time-domain mode's random streams. A site whose next iteration could need the segment after
  its block stops before that iteration (waiting); the caller draws its next block and calls
  again. A site's iterations, and so its numbers, do not depend on how they are cut into
  calls, on its slot or on the other sites.

The per-site state is two arrays, ``fs`` (float64) and ``state`` (int64), one row per field
(:data:`FLOATS`, :data:`INTS`), one column per site; the kernel reads and updates them.
"""

from __future__ import annotations

from ..grain.pulse import MAX_RUPTURES_PER_SEGMENT
from ..grain.status import FAILURE_CODES
from ..numerics.rodas import Status, Tableau
from ..numerics.rodas_source import LaneSystem, attempt_lines

__all__ = ["FLOATS", "INTS", "WORKING_SET", "segment_kernel_source"]

#: Rows of the float64 per-site state: gap ``z``, log-rate ``w``, time left in the segment,
#: force (reduced), start of the segment within the exposure, its duration, and the volume
#: eroded in the revolution (grains of their own size, in median grains).
FLOATS = ("z", "w", "t_left", "phi", "start", "dur", "volume")
#: Rows of the int64 per-site state: segment ``j``, its last-of-exposure flag, phase (0 under
#: the flow, 1 out of it, 2 done), layers, ruptures in the segment, segments, the failures by
#: code (:data:`mcerosion.grain.status.FAILURE_CODES`), segments capped, the number of the
#: grain the site holds (grains of their own size) and its bridges broken so far (neighbours of
#: other sizes: the slots below it).
INTS = ("j", "last", "phase", "layers", "n_rupt", "segs", "fail0", "fail1", "fail2", "capped",
        "grain", "broken")

#: Slots of the working set: as the rupture kernel's
#: (:data:`mcerosion.numerics.rodas_source.WORKING_SET`).
WORKING_SET = 128

_LOCATING = (-1, -2, -3, -4)


def _rows(names, array):
    return {name: f"{array}[{k}, g]" for k, name in enumerate(names)}


def segment_kernel_source(tab: Tableau, system: LaneSystem, *, sized: bool = False,
                          grain_rows: tuple[str, ...] | None = None, slots: int = 0,
                          working_set: int = WORKING_SET) -> str:
    """The Python source of a module defining ``kernel(coef, phi_b, full_b, base, fs, state,
    consts, ints) -> int64`` (lane-passes: the slots its passes covered).

    ``system``: the bridge equation (:func:`mcerosion.grain.bridge_kernel.lane_system` without
    the rupture step limit, as the time-domain integrations run), its coefficients but ``phi``
    the scene's, in ``coef`` (float64 ``(rows,)``); ``phi`` is the site's force. ``phi_b``,
    ``full_b``: float64 ``(B, K)``, the blocks of forces and full durations; ``base``: int64
    ``(B,)``, the segment of column 0. ``consts``: float64 ``[exposure, off_time, tau_c, last,
    rtol]`` (reduced times), ``ints``: int64 ``[n_seg, per_pulse, max_steps, ratchet,
    exponential, budget]``: ``ratchet`` and ``exponential`` 0 or 1, the healing rule
    (``"ratchet"`` or ``"retract"``) and the renewal (``"exponential"`` or ``"fixed"``), read
    by the scalar bookkeeping only (the passes do not depend on them, so one compilation
    serves all four); ``budget``, the most iterations the call starts (the sites then stop at
    their next iteration, as waiting ones do, so that the caller sees progress and
    interrupts).

    ``sized``: each site holds a grain of its own size, as in the JAX kernel's ``sized``
    variant: ``kernel(coef, ratio, tscale, volume, grain_base, phi_b, full_b, base, fs, state,
    consts, ints)``, with ``coef`` float64 ``(rows, B, G)`` the coefficients of each site's
    grains ``grain_base .. grain_base + G - 1`` and ``ratio``, ``tscale``, ``volume``
    ``(B, G)`` their force ratio, time scale (the scene's time unit over the grain's) and
    volume. An integration runs in the grain's units (its force ``phi * ratio``, its time
    ``t_left * tscale``); a rupture adds the grain's volume and moves the site to its next
    grain. A site whose next grain is beyond its block waits, as for forces.

    ``slots`` (with ``sized``): each grain has neighbours of other sizes, ``slots`` bridges
    of its own (:mod:`mcerosion.grain.neighbour_lanes`; ``system`` its lane system, ``coef``'s
    rows ``grain_rows``): as the JAX kernel's ``neighbours`` variant, the site's broken count
    (``state``'s row ``broken``) sets the slots' ``on0 ..`` and ``upper`` (the next rupture
    level) at the start of each integration; a rupture with bridges left (``parted``) goes on
    from there, the last one frees the grain (a layer), contact re-forms them, and the hold
    rules compare the force with the intact bridges' static force.
    """
    coefs = [c for c in system.coefficients if c != "phi"]
    if slots and not (sized and grain_rows is not None and grain_rows[-slots] == "zr0"):
        raise ValueError("slots > 0 needs sized = True and grain_rows ending with the levels "
                         "zr0 ..")
    f, i = _rows(FLOATS, "fs"), _rows(INTS, "state")
    running, first_loc, last_loc = Status.RUNNING, _LOCATING[0], _LOCATING[-1]
    end = Status.END
    live_test = f"(st == {running}) | ((st <= {first_loc}) & (st >= {last_loc}))"

    def pad(lines, depth):
        return [" " * depth + line for line in lines]

    slot_float = ("phi", "tm", "floor", "t", "z", "w", "h", "s", "h0", "te", "tg")
    slot_int = ("st", "n", "rj", "ev", "g")
    src = [
        f'"""Generated by mcerosion.surface.segment_source: {tab.name} on {system.name}'
        f'{", grains of their own size" if sized else ""}'
        f'{f", {slots} bridge slots" if slots else ""} (working set of {working_set} '
        'slots)."""',
        "import math",
        "import numba",
        "import numpy as np",
        "from mcerosion.numerics.vecmath import exp, step_factor",
        "",
        "SIGNATURE = ('int64(" + ("float64[:, :, ::1], float64[:, ::1], float64[:, ::1], "
                               "float64[:, ::1], int64[::1], " if sized else "float64[::1], ")
        + "float64[:, ::1], float64[:, ::1], int64[::1], float64[:, ::1], int64[:, ::1], "
        "float64[::1], int64[::1])')",
        "",
        "",
        "@numba.njit(SIGNATURE, cache=True, nogil=True, error_model='numpy', boundscheck=False,",
        "            fastmath={'contract'})",
        "def kernel(" + ("coef, ratio_b, tscale_b, vol_b, gbase, " if sized else "coef, ")
        + "phi_b, full_b, base, fs, state, consts, ints):",
        "    B = fs.shape[1]",
        "    K = phi_b.shape[1]",
        "    exposure = consts[0]",
        "    off_time = consts[1]",
        "    tau_c = consts[2]",
        "    last_dur = consts[3]",
        "    rtol = consts[4]",
        "    n_seg = ints[0]",
        "    per_pulse = ints[1]",
        "    max_steps = ints[2]",
        "    ratchet = ints[3] == 1",
        "    exponential = ints[4] == 1",
        "    budget = ints[5]",
        "    iters = 0",
        f"    tiny_step = {64 * 2.220446049250313e-16!r}",
    ]
    if sized:
        src += ["    G = ratio_b.shape[1]", f"    W = min({working_set}, B)",
                f"    coef_w = np.ones(({len(coefs)}, W))"]
    else:
        src += [f"    {name} = coef[{k}]" for k, name in enumerate(coefs)]
        src += [f"    upper = {system.upper}", f"    W = min({working_set}, B)"]
    src += [f"    {c}_w = np.ones(W)" for c in slot_float]
    src += [f"    {c}_w = np.zeros(W, dtype=np.int64)" for c in slot_int]
    src += [f"    st_w[:] = {end}", "    g_w[:] = -1", "    nxt = 0", "    lane_passes = 0",
            "    while True:",
            "        live = 0",
            "        for jj in range(W):",
            "            st = st_w[jj]",
            f"            if {live_test}:",
            "                live += 1",
            "                continue",
            "            g = g_w[jj]",
            "            g_w[jj] = -1",
            "            res = g >= 0  # the slot's integration ended: finish its iteration",
            "            run = True",
            "            sol_t = t_w[jj]",
            "            sol_z = z_w[jj]",
            "            sol_w = w_w[jj]",
            "            status = st",
            "            while True:",
            "                if res:"]
    src += pad(_finish(f, i, sized, coefs, grain_rows, slots), 20)
    src += [
        "                    res = False",
        "                if g >= 0:",
        f"                    waiting = ({i['phase']} == 0) & ({i['last']} == 0) & "
        f"({i['j']} + 1 - base[g] >= K)",
    ] + ([f"                    waiting = waiting | ({i['grain']} - gbase[g] >= G)"]
         if sized else []) + [
        f"                    if ({i['phase']} < 2) & (not waiting) & (iters < budget):",
        "                        iters += 1",
    ]
    src += pad(_begin(f, i, system, sized, coefs, grain_rows, slots), 24)
    src += [
        "                        if active:  # the integration into the slot",
        "                            g_w[jj] = g",
        "                            ph_ = phi",
    ]
    if sized:
        src += pad([f"coef_w[{k}, jj] = {name}" for k, name in enumerate(coefs)], 28)
    loads = {"phi": "ph_", "tm": "tm", "floor": "floor", "t": "0.0", "z": "z", "w": "w",
             "h": "h0", "s": "h0", "h0": "h0", "te": "te_", "tg": system.upper}
    src += pad([f"{c}_w[jj] = {v}" for c, v in loads.items()]
               + [f"st_w[jj] = {running}", "n_w[jj] = 0", "rj_w[jj] = 0", "ev_w[jj] = 0",
                  "live += 1", "break"], 28)
    src += [
        "                        # nothing to integrate: the iteration ends at once",
        "                        res = True",
        f"                        status = {end}",
        "                        sol_t = 0.0",
        "                        sol_z = z",
        "                        sol_w = w",
        "                        continue",
        "                # done or waiting (or no site yet): the call's next site",
        "                if nxt >= B:",
        "                    break",
        "                g = nxt",
        "                nxt += 1",
        "        if live == 0:",
        "            break",
    ]
    # no site left to start and half the slots or more empty: the live slots to the front
    src += [
        "        if nxt >= B and 2 * live <= W and W > 8:",
        "            c = 0",
        "            for jj in range(W):",
        "                st = st_w[jj]",
        f"                if {live_test}:",
        "                    if c != jj:",
    ]
    src += pad([f"{c}_w[c] = {c}_w[jj]" for c in slot_float + slot_int], 24)
    if sized:
        src += pad([f"coef_w[{k}, c] = coef_w[{k}, jj]" for k in range(len(coefs))], 24)
    src += [
        "                    c += 1",
        "            W = max(8, (c + 7) // 8 * 8)",
        "            for jj in range(c, W):  # stale copies: stopped, no site",
        f"                st_w[jj] = {end}",
        "                g_w[jj] = -1",
        "        lane_passes += W",
        "        for k in range(W):",
    ]
    src += pad(_pass(tab, system, coefs if sized else None), 12)
    src += ["    return lane_passes"]
    return "\n".join(src) + "\n"


def _slots_lines(i, grain_rows, slots) -> list[str]:
    """The intact bridges ``on0 ..`` (those from the site's broken count on) and ``upper``, the
    next rupture level (neighbours of other sizes)."""
    zr = grain_rows.index("zr0")
    lines = [f"brk = {i['broken']}"]
    lines += [f"on{k} = 1.0 if brk <= {k} else 0.0" for k in range(slots)]
    return lines + [f"upper = coef[{zr} + min(brk, {slots - 1}), g, col]"]


def _begin(f, i, system: LaneSystem, sized: bool, coefs, grain_rows=None,
           slots: int = 0) -> list[str]:
    """Lines that start an iteration of site ``g``: ``run`` (a segment time left and, with the
    ratchet, a force above the capillary force at the gap), ``active`` (``run`` and something
    to integrate) and, when active, the first step and carried constants of its integration
    (``te_``: its end time). ``sized``: the site's grain's coefficients, its force ``phi``
    (the scene's times its ratio) and its time scale first; ``slots``: its intact bridges and
    next rupture level.
    """
    lines = [f"z = {f['z']}", f"w = {f['w']}", f"phi = {f['phi']}", f"tl = {f['t_left']}"]
    if sized:
        lines += [f"col = {i['grain']} - gbase[g]"]
        rows = coefs if grain_rows is None else [r for r in grain_rows if not r.startswith("zr")]
        lines += [f"{name} = coef[{k}, g, col]" for k, name in enumerate(rows)]
        lines += ["phi = phi * ratio_b[g, col]", "te_ = tl * tscale_b[g, col]"]
    else:
        lines += ["te_ = tl"]
    if slots:
        lines += _slots_lines(i, grain_rows, slots)
    lines += ["run = tl > 0.0"]
    cap = [ln for ln in system.rhs("_zc" if slots else "z", "w")
           if not ln.startswith(("du0", "du1", "_dr"))]
    if slots:
        # the ratchet: the intact bridges' static force at the gap (clamped at contact)
        lines += ["if ratchet & run:", "    _zc = max(z, 0.0)"] + ["    " + ln for ln in cap] + [
            "    run = phi > _F"]
    else:
        # the ratchet: the threshold at contact, the capillary force at the gap elsewhere
        lines += ["if ratchet & run & (z > 0.0):"] + ["    " + ln for ln in cap] + [
            "    run = phi > _F",
            "elif ratchet & run:",
            "    run = phi > threshold",
        ]
    lines += ["active = run & ((phi > threshold) | (z > 0.0))",
              "h0 = 1.0", "tm = 1.0", "floor = 1.0",
              "if active:"]
    lines += ["    " + ln for ln in system.start("z", "w")]
    return lines


def _finish(f, i, sized: bool, coefs, grain_rows=None, slots: int = 0) -> list[str]:
    """Lines that end an iteration of site ``g`` from its integration's result (``run``,
    ``status``, ``sol_t``, ``sol_z``, ``sol_w``): the bookkeeping of
    :func:`mcerosion.surface.time_domain_kernel.compiled_revolution`, in its order (``sized``:
    of its grains of their own size: times back in the scene's units, the grain's threshold
    against its force, a rupture's volume and the next grain)."""
    lines = [
        f"z = {f['z']}", f"w = {f['w']}", f"phi = {f['phi']}", f"tl = {f['t_left']}",
        f"phase = {i['phase']}", f"nr = {i['n_rupt']}",
        f"rupt = status == {Status.UPPER}", f"lower = status == {Status.LOWER}",
        f"failed = status >= {Status.MAX_STEPS}",
    ]
    if sized:
        rows = coefs if grain_rows is None else grain_rows
        lines += [f"col = {i['grain']} - gbase[g]",
                  f"threshold = coef[{rows.index('threshold')}, g, col]",
                  "phi_g = phi * ratio_b[g, col]",
                  "used = sol_t / tscale_b[g, col]"]
    else:
        lines += ["phi_g = phi", "used = sol_t"]
    if slots:
        # a rupture breaks every bridge at its level; one with bridges left (parted) goes on
        # from there, the last frees the grain; contact or a failure re-forms them
        zr = grain_rows.index("zr0")
        lines += [f"brk = {i['broken']}",
                  f"upper_ = coef[{zr} + min(brk, {slots - 1}), g, col]",
                  "now = 0",
                  f"for q in range({slots}):",
                  f"    if coef[{zr} + q, g, col] <= upper_:",
                  "        now += 1",
                  f"free = now >= {slots}",
                  "if not free:",
                  f"    free = not (coef[{zr} + now, g, col] < math.inf)",
                  "parted = rupt & (not free)",
                  "rupt = rupt & free",
                  f"{i['broken']} = now if parted else (0 if (rupt | lower | failed) else brk)"]
    else:
        lines += ["parted = False"]
    if sized:
        lines += ["if rupt:", f"    {f['volume']} += vol_b[g, col]", f"    {i['grain']} += 1"]
    lines += [
        "if rupt:", f"    {i['layers']} += 1", "    nr += 1",
        "tl = tl - used if (rupt | lower | parted) else 0.0",
    ]
    lines += [
        "if ratchet:",  # held lanes stop; a pulled lane cannot come back (clamped: rounding)
        "    ze = max(sol_z, z) if run else z", "    we = max(sol_w, 0.0) if run else 0.0",
        "else:",
        "    ze = sol_z if run else z", "    we = sol_w if run else w",
    ]
    lines += [
        "if rupt | lower | failed:", "    ze = 0.0", "    we = 0.0",
        # held at contact by the capillary force: the rest of the segment changes nothing
        "if lower & (phi_g <= threshold):", "    tl = 0.0",
        f"hit_cap = nr >= {MAX_RUPTURES_PER_SEGMENT}",
        "if hit_cap & (tl > 0.0):", f"    {i['capped']} += 1",
        "if hit_cap | (nr >= per_pulse):", "    tl = 0.0",
    ]
    for k, code in enumerate(FAILURE_CODES):
        lines += [f"if status == {code}:", f"    {i[f'fail{k}']} += 1"]
    # segment over: the next segment, the time out of the flow, or done
    draw = ["if exponential:",
            "    full = full_b[g, col]", "    left = exposure - start_n",
            "    dur_n = min(full, left)", "    last_n = 1 if full >= left else 0",
            "else:",
            "    last_n = 1 if j_n >= n_seg - 1 else 0",
            "    dur_n = last_dur if last_n == 1 else tau_c"]
    lines += [
        "if tl <= 0.0:",
        "    if (phase == 0) & (" + i["last"] + " == 0):",
        f"        j_n = {i['j']} + 1",
        f"        start_n = {f['start']} + {f['dur']}",
        "        col = j_n - base[g]",
    ] + ["        " + ln for ln in draw] + [
        "        phi = phi_b[g, col]",
        "        tl = dur_n",
        f"        {i['j']} = j_n",
        f"        {f['start']} = start_n",
        f"        {f['dur']} = dur_n",
        f"        {i['last']} = last_n",
        "        nr = 0",
        f"        {i['segs']} += 1",
        "    elif phase == 0:",
        "        phi = 0.0", "        tl = off_time", "        nr = 0", f"        {i['phase']} = 1",
        "    else:",
        f"        {i['phase']} = 2",
        f"{f['z']} = ze", f"{f['w']} = we", f"{f['phi']} = phi", f"{f['t_left']} = tl",
        f"{i['n_rupt']} = nr",
    ]
    return lines


def _pass(tab: Tableau, system: LaneSystem, coefs=None) -> list[str]:
    """The lines of one pass's step of slot ``k``: :func:`mcerosion.numerics.rodas.integrate`'s
    step with an end time ``te`` (the step clipped to it) and the two events, and the event
    location of its ``_locate_event`` (the secant guess, three Newton iterates on the step
    length, the step to the event), one per pass as in the rupture kernel. ``coefs``: the
    names of the slot's own coefficients (grains of their own size), else the scene's."""
    running, first_loc, last_loc = Status.RUNNING, _LOCATING[0], _LOCATING[-1]
    body = []
    if coefs is not None:
        body += [f"{name} = coef_w[{k}, k]" for k, name in enumerate(coefs)]
        body += [f"upper = {system.upper}"]
    body += [
        "phi = phi_w[k]", "tm = tm_w[k]", "floor = floor_w[k]", "t = t_w[k]", "z = z_w[k]",
        "w = w_w[k]", "h = h_w[k]", "s = s_w[k]", "h0 = h0_w[k]", "te = te_w[k]",
        "tg = tg_w[k]", "st = st_w[k]", "steps = n_w[k]", "rej = rj_w[k]", "ev = ev_w[k]",
        # every load unconditional: a load under a condition keeps the loop from vectorising
        f"run = st == {running}",
        f"locating = (st <= {first_loc}) & (st >= {last_loc})",
        "hc = min(h, te - t)",
        "hh = hc if run else s",
    ]
    body += attempt_lines(tab, system)
    body += [
        "finite = (v0 - v0 == 0.0) & (v1 - v1 == 0.0) & (en - en == 0.0)",
        "accept = finite & (en <= 1.0)",
        "hit_up = accept & (v0 >= upper)",
        "hit_lo = accept & (v0 <= 0.0) & (v0 < z)",  # moving down onto contact
        "hit = hit_up | hit_lo",
        "reached = accept & (not hit) & (t + hc >= te)",
        f"fac = step_factor(en, {tab.error_exponent!r}) if finite else 0.25",
        "fac = min(max(fac, 0.2), 6.0)",
        "fac = fac if accept else min(fac, 0.9)",
        "hn = hc if hit else hc * fac",
        "n_new = steps + (1 if accept else 0)",
        "rj_new = rej + (0 if accept else 1)",
        f"st_run = ({first_loc} if hit else ({Status.END} if reached else ({Status.MAX_STEPS} "
        f"if n_new + rj_new >= max_steps else ({Status.STEP_TOO_SMALL} if hn <= tiny_step * "
        f"max(t, h0) else {running}))))",
        f"st_run = {Status.NONFINITE} if ((not finite) & (rj_new > 64)) else st_run",
        "move = run & accept & (not hit)",
        f"ev_run = {Status.UPPER} if hit_up else {Status.LOWER}",
        "target = (upper if hit_up else 0.0) if run else tg",
        "frac = (target - z) / (v0 - z)",
        "secant = hc * min(max(frac, 1e-3), 1.0)",
        "newton = hh - (v0 - target) / (_slope if _slope != 0.0 else 1.0)",
        "newton = min(max(newton, 1e-6 * h), h)",
        f"last = locating & (st == {last_loc})",
        "st_loc = ev if last else st - 1",
        "t_w[k] = t + hh if (move | last) else t",
        "z_w[k] = v0 if move else (target if last else z)",
        "w_w[k] = v1 if (move | last) else w",
        "h_w[k] = hn if run else h",
        "s_w[k] = secant if run else (newton if locating else hh)",
        "st_w[k] = st_run if run else (st_loc if locating else st)",
        "n_w[k] = n_new if run else steps",
        "rj_w[k] = rj_new if run else rej",
        "ev_w[k] = ev_run if run else ev",
        "tg_w[k] = target",
    ]
    return body
