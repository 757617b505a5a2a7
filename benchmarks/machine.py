"""What a benchmark of the compiled kernel says about the machine it ran on: the CPU, the vector
width the kernels compile for, the cores used, its nominal peak flop rate per core, and the
generated kernel's operations per lane-step (so that a measured rate becomes flops per core).

Imported by the scripts of this folder (``python benchmarks/bench_<name>.py`` puts the folder on
``sys.path``).

Operations are counted as ``bench_layout.py`` counts them in the JAX kernel's loop body
(``layout-ops.md``: multiplies, adds and subtracts, divides, negations, square roots, minima and
maxima; selects, comparisons, absolute values and integer work are not flops), here in the
generated source of one pass's step (:mod:`mcerosion.numerics.rodas_source`): both branches of
a conditional expression count, since the vectorised loop computes both and selects; an
``exp`` or ``step_factor`` counts the flops of its body in :mod:`mcerosion.numerics.vecmath`
(a polynomial: XLA's count has one ``exp`` op instead). Operations on literals alone are
folded by the compiler and not counted. A fused multiply-add counts as two.
"""

from __future__ import annotations

import ast
import inspect
import os
import platform
import textwrap

#: Fused multiply-add units per core assumed for the peak: 2 on AMD Zen and most x86 cores with
#: AVX2 or AVX-512 (some Intel parts with AVX-512 have 1 512-bit unit).
FMA_UNITS = 2

_FLOP_OPS = (ast.Add, ast.Sub, ast.Mult, ast.Div)


def _cpuinfo() -> dict:
    out = {}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                key = key.strip()
                if key in ("model name", "cpu MHz", "flags") and key not in out:
                    out[key] = value.strip()
    except OSError:
        pass
    return out


def report(workers: int) -> dict:
    """The machine block: CPU model (``/proc/cpuinfo``, else ``platform.processor()``), LLVM's
    name of the host CPU, its vector extensions, the float64 lanes per vector the kernels
    compile for (:func:`mcerosion.numerics.vecmath.vector_width`, from numba's target
    features), the cores and worker threads, the nominal clock (``cpu MHz`` of
    ``/proc/cpuinfo``: what the kernel reports, not a measured or turbo clock) and the peak
    float64 rate per core it gives: lanes x 2 (an FMA) x :data:`FMA_UNITS` x clock."""
    import llvmlite.binding as llvm
    import numba

    from mcerosion.numerics import vecmath

    info = _cpuinfo()
    features = (numba.core.config.CPU_FEATURES or llvm.get_host_cpu_features().flatten())
    flags = set(features.split(","))
    isa = [name for name in ("avx512f", "avx2", "fma", "avx") if f"+{name}" in flags]
    lanes = vecmath.vector_width()
    mhz = float(info["cpu MHz"]) if "cpu MHz" in info else None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        usable = os.cpu_count()
    peak = lanes * 2 * FMA_UNITS * mhz * 1e6 if mhz else None
    return {
        "cpu_model": info.get("model name") or platform.processor() or platform.machine(),
        "llvm_cpu": llvm.get_host_cpu_name(),
        "vector_extensions": isa,
        "vector_width_float64": lanes,
        "vector_bits": 64 * lanes,
        "cpus": os.cpu_count(), "cpus_usable": usable, "workers": workers,
        "clock_mhz_nominal": mhz,
        "fma_units_assumed": FMA_UNITS,
        "peak_flops_per_core": peak,
        "numba": numba.__version__, "llvmlite": llvm.llvm_version_info,
    }


def lines(machine: dict) -> list[str]:
    """The machine block as Markdown lines."""
    peak = machine["peak_flops_per_core"]
    clock = machine["clock_mhz_nominal"]
    return [
        "Machine:",
        "",
        f"- CPU: {machine['cpu_model']} (LLVM target `{machine['llvm_cpu']}`; "
        f"{', '.join(machine['vector_extensions']) or 'no AVX'})",
        f"- vector width the kernels compile for: {machine['vector_width_float64']} float64 "
        f"lanes ({machine['vector_bits']}-bit vectors; numba {machine['numba']})",
        f"- cores: {machine['workers']} worker threads on {machine['cpus_usable']} usable of "
        f"{machine['cpus']} CPUs",
        "- peak per core: " + (
            f"{peak / 1e9:.1f} GFlop/s = {machine['vector_width_float64']} lanes x 2 (FMA) x "
            f"{machine['fma_units_assumed']} FMA units (assumed) x {clock:.0f} MHz (nominal, "
            "/proc/cpuinfo)" if peak else "unknown (no clock in /proc/cpuinfo)"),
    ]


# --- operation counts ------------------------------------------------------------------------

class _Counter:
    """Flops of straight-line Python code by its AST, with names of int type inferred from
    their assignments (their arithmetic is not counted)."""

    def __init__(self, calls: dict[str, int], ints: set[str], int_arrays: tuple[str, ...] = ()):
        self.calls = calls
        self.ints = set(ints)
        self.int_arrays = int_arrays
        self.flops = 0
        self.exps = 0

    def is_int(self, node) -> bool:
        if isinstance(node, ast.Constant):
            return isinstance(node.value, int)
        if isinstance(node, ast.Name):
            return node.id in self.ints
        if isinstance(node, ast.BinOp):
            return self.is_int(node.left) and self.is_int(node.right)
        if isinstance(node, ast.UnaryOp):
            return self.is_int(node.operand)
        if isinstance(node, ast.IfExp):
            return self.is_int(node.body) and self.is_int(node.orelse)
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
            return node.value.id.startswith(self.int_arrays)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            return node.func.id in ("float_to_bits", "int")
        return False

    def is_constant(self, node) -> bool:
        """An expression of literals only (folded when compiled: no flop)."""
        if isinstance(node, ast.Constant):
            return True
        if isinstance(node, ast.BinOp):
            return self.is_constant(node.left) and self.is_constant(node.right)
        if isinstance(node, ast.UnaryOp):
            return self.is_constant(node.operand)
        return False

    def expr(self, node) -> None:
        if isinstance(node, ast.BinOp) and isinstance(node.op, _FLOP_OPS) \
                and not self.is_int(node) and not self.is_constant(node):
            self.flops += 1
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) \
                and not self.is_int(node) and not self.is_constant(node):
            self.flops += 1
        elif isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(
                node.func, "id", "")
            if name in ("min", "max"):
                self.flops += len(node.args) - 1
            elif name == "sqrt":
                self.flops += 1
            elif name in self.calls:
                flops, exps = self.calls[name]
                self.flops += flops
                self.exps += exps
        for child in ast.iter_child_nodes(node):
            self.expr(child)

    def statements(self, body) -> None:
        for stmt in body:
            if isinstance(stmt, ast.Assign):
                self.expr(stmt.value)
                for target in stmt.targets:
                    if isinstance(target, ast.Name):
                        (self.ints.add if self.is_int(stmt.value) else self.ints.discard)(
                            target.id)
            elif isinstance(stmt, ast.AugAssign):
                self.expr(stmt.value)
            elif isinstance(stmt, ast.Return):
                self.expr(stmt.value)


def _live_statements(body) -> list:
    """The statements of straight-line code whose results are used: an assignment to a name
    that nothing after it reads is dropped (the compiler drops it too), scanning backwards,
    so that the counts are of the code that runs (the event's slope, for one, reads only the
    first component of a right-hand side whose second it computes)."""
    needed: set[str] = set()
    kept = []

    def reads(node) -> set[str]:
        return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)
                and isinstance(n.ctx, ast.Load)}

    for stmt in reversed(body):
        if isinstance(stmt, ast.Assign) and all(isinstance(t, ast.Name) for t in stmt.targets):
            names = {t.id for t in stmt.targets}
            if not names & needed:
                continue
            needed -= names
            needed |= reads(stmt.value)
        else:
            needed |= reads(stmt)
        kept.append(stmt)
    return kept[::-1]


def _function_flops(fn, calls) -> tuple[int, int]:
    """Flops and exponentials of a numba function's Python body."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    counter = _Counter(calls, set())
    counter.statements(tree.body[0].body)
    return counter.flops, counter.exps


def kernel_ops(source: str) -> dict:
    """Flops and exponentials per lane-step of a kernel of
    :func:`mcerosion.numerics.rodas_source.kernel_source`: those of its pass loop's body (the
    innermost ``for i in ...`` under a ``while``) whose results are used
    (:func:`_live_statements`), with :func:`vecmath.exp` and :func:`vecmath.step_factor`
    counted by their own bodies."""
    from mcerosion.numerics import vecmath

    exp = _function_flops(vecmath.exp.py_func, {})
    calls = {"exp": (exp[0], 1)}
    factor = _function_flops(vecmath.step_factor.py_func, calls)
    calls["step_factor"] = factor
    tree = ast.parse(source)
    loops = [node for w in ast.walk(tree) if isinstance(w, ast.While) for node in ast.walk(w)
             if isinstance(node, ast.For) and getattr(node.target, "id", "") == "i"]
    body = _live_statements(loops[-1].body)
    ints = {"max_steps", "busy"}
    counter = _Counter(calls, ints, int_arrays=("st_", "n_", "rj_", "g_"))
    counter.statements(body)
    return {"flops_per_lane_step": counter.flops, "exps_per_lane_step": counter.exps,
            "flops_per_exp": exp[0], "flops_per_step_factor": factor[0]}


def flop_line(ops: dict) -> str:
    """The operation counts as a sentence."""
    return (f"Operations per lane-step (counted in the generated source, as layout-ops.md counts "
            f"the JAX kernel's): {ops['flops_per_lane_step']} flops, of which "
            f"{ops['exps_per_lane_step']} exponentials at {ops['flops_per_exp']} flops each "
            "(vecmath's polynomial; an FMA counts 2).")
