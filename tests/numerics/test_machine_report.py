"""The machine block and operation counts of ``benchmarks/machine.py`` (what bench_kernel
prints): the vector width is vecmath's, the peak its product, and the flops of the kernel's
exponential the hand count of its body."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from mcerosion.grain import bridge_kernel
from mcerosion.numerics import rodas, vecmath
from mcerosion.numerics.rodas_source import kernel_source


@pytest.fixture(scope="module")
def machine():
    folder = str(Path(__file__).resolve().parents[2] / "benchmarks")
    sys.path.insert(0, folder)
    try:
        import machine
    finally:
        sys.path.remove(folder)
    return machine


def test_machine_block(machine):
    report = machine.report(workers=2)
    assert report["vector_width_float64"] == vecmath.vector_width()
    assert report["cpu_model"]
    if report["clock_mhz_nominal"]:
        assert report["peak_flops_per_core"] == pytest.approx(
            report["vector_width_float64"] * 2 * machine.FMA_UNITS
            * report["clock_mhz_nominal"] * 1e6)
    text = "\n".join(machine.lines(report))
    assert f"{vecmath.vector_width()} float64 lanes" in text


def test_operation_counts(machine):
    """``exp``: 2 (the scaled shift) + 1 (k) + 4 (r) + 2 (r^2, r^4) + 1 + 12 (the pairs of
    terms) + 13 (Estrin's tree) + 1 (the scale by 2^k) = 36 flops; the literals' quotients are
    folded. Both schedules count the same step; the constant law fewer than Willett's."""
    tab = rodas.tableau("rodas5p")
    counts = {}
    for law in ("willett-full", "constant"):
        lane = bridge_kernel.lane_system(law, "reynolds")
        ops = {refill: machine.kernel_ops(kernel_source(tab, lane, refill=refill))
               for refill in (False, True)}
        assert ops[False] == ops[True]
        counts[law] = ops[True]
    assert counts["constant"]["flops_per_exp"] == 36
    assert counts["constant"]["flops_per_step_factor"] > 36
    assert counts["constant"]["flops_per_lane_step"] < counts["willett-full"]["flops_per_lane_step"]
    assert counts["willett-full"]["exps_per_lane_step"] > counts["constant"]["exps_per_lane_step"]
