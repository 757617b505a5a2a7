"""Tests of batching into lanes and threads (mcerosion.numerics.lanes)."""

from __future__ import annotations

import os
import threading
import time

import pytest

from mcerosion.numerics import lanes
from mcerosion.numerics.lanes import (
    BATCH_SIZES,
    bucket,
    run_threaded,
    shutdown,
    spans,
    threads,
)


def test_batch_sizes_are_increasing():
    assert BATCH_SIZES == tuple(sorted(set(BATCH_SIZES))) and BATCH_SIZES[0] >= 1


@pytest.mark.parametrize("n, size", [(1, 8), (7, 8), (8, 8), (9, 64), (64, 64), (65, 256),
                                     (256, 256), (257, 256), (10_000, 256)])
def test_bucket_is_the_smallest_size_that_fits(n, size):
    assert bucket(n) == size
    assert bucket(n) in BATCH_SIZES


def test_bucket_with_other_sizes():
    assert bucket(3, (4, 16)) == 4 and bucket(5, (4, 16)) == 16 and bucket(17, (4, 16)) == 16


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 63, 64, 65, 255, 256, 257, 300, 513, 1000, 4097])
def test_spans_cover_n_exactly(n):
    parts = spans(n)
    covered = [i for start, stop, _ in parts for i in range(start, stop)]
    assert covered == list(range(n))  # in order, no gap, no overlap
    for start, stop, size in parts:
        assert size in BATCH_SIZES
        assert 0 < stop - start <= size
        assert bucket(stop - start) == size  # padded to the smallest size that fits
    # every batch but the last is full, of the largest size
    assert all(size == BATCH_SIZES[-1] == stop - start for start, stop, size in parts[:-1])
    # padding wastes less than one largest batch
    padded = sum(size for *_, size in parts)
    assert n <= padded < n + BATCH_SIZES[-1]


def test_spans_of_an_example():
    assert spans(600) == [(0, 256, 256), (256, 512, 256), (512, 600, 256)]
    assert spans(300) == [(0, 256, 256), (256, 300, 64)]
    assert spans(5, (2, 4)) == [(0, 4, 4), (4, 5, 2)]


def test_threads_honours_the_environment(monkeypatch):
    monkeypatch.setenv("MCEROSION_THREADS", "3")
    assert threads() == 3
    monkeypatch.setenv("MCEROSION_THREADS", " 1 ")
    assert threads() == 1
    monkeypatch.delenv("MCEROSION_THREADS")
    assert threads() == len(os.sched_getaffinity(0))
    monkeypatch.setenv("MCEROSION_THREADS", "")  # empty: as if unset
    assert threads() == len(os.sched_getaffinity(0))


@pytest.mark.parametrize("bad", ["0", "-2", "two", "1.5", "4x"])
def test_threads_rejects_bad_values(monkeypatch, bad):
    monkeypatch.setenv("MCEROSION_THREADS", bad)
    with pytest.raises(ValueError, match="MCEROSION_THREADS") as info:
        threads()
    assert repr(bad) in str(info.value)


def test_run_threaded_keeps_order(monkeypatch):
    monkeypatch.setenv("MCEROSION_THREADS", "4")

    def slow_square(i):
        time.sleep(0.002 * (10 - i))  # the first items finish last
        return i * i, threading.get_ident()

    out = run_threaded(slow_square, list(range(10)))
    assert [r for r, _ in out] == [i * i for i in range(10)]
    assert len({t for _, t in out}) > 1  # really ran on several threads


def test_run_threaded_one_worker_runs_on_the_calling_thread(monkeypatch):
    here = threading.get_ident()
    assert run_threaded(lambda i: (i, threading.get_ident()), [1, 2], workers=1) == [
        (1, here), (2, here)]
    monkeypatch.setenv("MCEROSION_THREADS", "8")
    assert run_threaded(lambda i: threading.get_ident(), [0]) == [here]  # one item
    assert run_threaded(lambda i: i, []) == []


def test_run_threaded_passes_errors_on(monkeypatch):
    monkeypatch.setattr(lanes, "threads", lambda: 2)

    def fail_on_three(i):
        if i == 3:
            raise RuntimeError("item 3")
        return i

    with pytest.raises(RuntimeError, match="item 3"):
        run_threaded(fail_on_three, list(range(6)))


def test_shutdown_waits_through_a_second_interrupt():
    """A Ctrl-C while the worker threads stop (the wind-down after a first Ctrl-C) does not
    escape: the pool is waited for again, and the caller keeps its partial result."""

    class Pool:
        calls = 0

        def shutdown(self, wait, cancel_futures):
            assert wait and cancel_futures
            Pool.calls += 1
            if Pool.calls < 3:
                raise KeyboardInterrupt

    shutdown(Pool())
    assert Pool.calls == 3
