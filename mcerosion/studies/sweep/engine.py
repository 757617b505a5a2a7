"""The sweep engine: every point of a design run on an executor, recorded as it finishes.

:func:`run_points` is the engine itself (``validate`` and ``figures`` run their scenes
through it); :func:`sweep` adds the output folder: each finished point is written at once
(``points/<index>.json``), a rerun resumes, and the results are written as ``sweep.nc``,
``sweep.csv``, ``sweep.png`` and ``sweep.json``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from ...output.files import OutputPlan, plan_output_dir, provenance, write_json_atomic
from .dataset import to_dataset, write_netcdf, write_table
from .design import SweepDesign, load_sweep
from .executors import ClusterLost, check_executor, execute
from .figure import plot_sweep
from .point import make_task
from .store import PointStore

__all__ = ["sweep", "run_points", "run_all_points", "SweepInterrupted", "SweepLost"]


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during a sweep; ``records`` holds the points finished before it."""

    def __init__(self, records: dict[int, dict]):
        super().__init__()
        self.records = records


class SweepLost(RuntimeError):
    """The cluster was lost during a sweep (its Dask scheduler died): ``records`` holds the
    points finished before; the others are missing, not failed."""

    def __init__(self, records: dict[int, dict], message: str):
        super().__init__(message)
        self.records = records


def run_points(design: SweepDesign, *, executor: str = "local", scheduler=None,
               workers: int | None = None, done: dict[int, dict] | None = None,
               on_record: Callable[[dict], None] | None = None,
               progress: Callable[[int, int], None] | None = None) -> dict[int, dict]:
    """Run every point of ``design`` not in ``done`` (or failed there); the records by index.

    Parameters
    ----------
    design : SweepDesign
    executor, scheduler, workers
        Where the points run (:mod:`mcerosion.studies.sweep.executors`).
    done : dict, optional
        Records already computed (by index): those with ``status = "ok"`` are kept, the
        others run again.
    on_record : callable, optional
        ``on_record(record)`` as each point finishes (the sweep writes it to disk there).
    progress : callable, optional
        ``progress(finished, total)`` in points.

    Raises
    ------
    SweepInterrupted
        On Ctrl-C: its ``records`` holds every point finished before it.
    SweepLost
        When the cluster is lost (its scheduler died): the same.
    """
    check_executor(executor, scheduler, workers)
    records = {i: r for i, r in (done or {}).items() if r.get("status") == "ok"}
    tasks = [make_task(p, design) for p in design.points if p.index not in records]
    total = design.size
    if progress is not None:
        progress(len(records), total)
    stream = execute(tasks, executor=executor, scheduler=scheduler, workers=workers)
    try:
        for record in stream:
            records[record["index"]] = record
            if on_record is not None:
                on_record(record)
            if progress is not None:
                progress(len(records), total)
    except KeyboardInterrupt:
        raise SweepInterrupted(records) from None
    except ClusterLost as exc:
        raise SweepLost(records, str(exc)) from None
    finally:
        close = getattr(stream, "close", None)
        if close is not None:
            close()
    return records


def run_all_points(design: SweepDesign, *, executor: str = "local", scheduler=None,
                   workers: int | None = None) -> dict[int, dict]:
    """:func:`run_points` for a study that needs every point: the records by index, or a
    ``RuntimeError`` naming the first point that failed (``design.source``, its index, its
    overrides and its error)."""
    records = run_points(design, executor=executor, scheduler=scheduler, workers=workers)
    for point in design.points:
        record = records.get(point.index)
        if record is None or record["status"] != "ok":
            error = "not run" if record is None else record["error"]
            raise RuntimeError(f"{design.source}: point {point.index} ({point.overrides}) "
                               f"failed: {error}")
    return records


def sweep(design: SweepDesign | str | Path | dict, *, executor: str = "local", scheduler=None,
          workers: int | None = None, out: str | Path | None = None, force: bool = False,
          progress: Callable[[int, int], None] | None = None):
    """Run a sweep; its results as an ``xarray.Dataset`` (``mcerosion sweep``).

    Parameters
    ----------
    design : SweepDesign, path or dict
        The sweep (a sweep file, its parsed dict, or :func:`load_sweep`'s result). Every point
        is built and checked before anything runs.
    executor : {"local", "dask"}
        ``local``: the points one after another in this process, each using the cores;
        ``dask``: one task per point on a Dask distributed cluster.
    scheduler : str or distributed.Client, optional
        With ``dask``: the cluster's scheduler (default: a ``LocalCluster`` started here).
    workers : int, optional
        ``local``: solver threads (default: the cores); ``dask`` without a scheduler: the
        ``LocalCluster``'s worker processes (default: one per core).
    out : str or Path, optional
        Output folder: each finished point is written to ``out/points/<index>.json`` as it
        arrives, then ``sweep.nc``, ``sweep.csv``, ``sweep.png`` (1-D and 2-D grids) and
        ``sweep.json``. A folder holding points of the same design resumes them (only
        missing or failed points run); one of another design is refused unless ``force``,
        which discards the earlier points.
    force : bool
    progress : callable, optional
        ``progress(finished, total)`` in points.

    Returns
    -------
    xarray.Dataset
        One dimension per grid key (or one ``point`` dimension), the variables of
        :data:`mcerosion.studies.sweep.dataset.TABLE_VARIABLES`; ``attrs["partial"]`` is 1
        when interrupted by Ctrl-C (then the finished points are in it).
    """
    outcome = run_sweep(design, executor=executor, scheduler=scheduler, workers=workers,
                        out=out, force=force, progress=progress)
    return outcome["dataset"]


def run_sweep(design, *, executor="local", scheduler=None, workers=None, out=None,
              force=False, progress=None) -> dict:
    """:func:`sweep`, with the bookkeeping the command prints: ``dataset``, ``summary`` (the
    ``sweep.json`` document), ``interrupted`` and ``lost`` (the cluster's loss, or ``None``).

    The output folder is locked while the sweep runs (a second sweep or run into it is
    refused); holding the lock, the temporaries a killed earlier run left are removed, and a
    ``sweep.json`` that still says ``running: true`` is noted (``recovered_killed_run``).
    """
    t0 = time.perf_counter()
    check_executor(executor, scheduler, workers)
    if not isinstance(design, SweepDesign):
        design = load_sweep(design)
    design.points  # noqa: B018  (every point built and checked before any work)
    plan: OutputPlan | None = None
    try:
        if out is not None:
            plan = plan_output_dir(out, command="sweep", force=force, resume=True, lock=True)
        return _run_sweep(design, plan, t0, executor=executor, scheduler=scheduler,
                          workers=workers, force=force, progress=progress)
    finally:
        if plan is not None:
            plan.release()


def _run_sweep(design, plan, t0, *, executor, scheduler, workers, force, progress) -> dict:
    store = None
    done: dict[int, dict] = {}
    killed = False
    if plan is not None:
        store = PointStore(plan.path, design.hash)
        killed = _was_killed(plan.path)
        if force:
            store.discard()
        else:
            done = store.read(design.size, design.overrides_of)
        plan.create()
        _write_manifest(plan.path, design, done, running=True, killed=killed)
    resumed = sum(r.get("status") == "ok" for r in done.values())
    interrupted, lost = False, None
    try:
        records = run_points(design, executor=executor, scheduler=scheduler, workers=workers,
                             done=done, on_record=None if store is None else store.write,
                             progress=progress)
    except SweepInterrupted as exc:
        records, interrupted = exc.records, True
    except SweepLost as exc:
        records, lost = exc.records, str(exc)
    ds = to_dataset(design, records, partial=interrupted or lost is not None)
    summary = None
    if plan is not None:
        files = ["sweep.nc", "sweep.csv"]
        write_netcdf(ds, plan.path / "sweep.nc")
        write_table(ds, design, plan.path / "sweep.csv")
        figure = plot_sweep(ds, design, plan.path)
        if figure:
            files.append(figure)
        summary = _write_manifest(plan.path, design, records, running=False, files=files,
                                  resumed=resumed, interrupted=interrupted, lost=lost,
                                  killed=killed, elapsed=time.perf_counter() - t0)
        plan.finish()
    else:
        summary = _manifest(design, records, resumed=resumed, interrupted=interrupted,
                            lost=lost, elapsed=time.perf_counter() - t0)
    return {"dataset": ds, "summary": summary, "interrupted": interrupted, "lost": lost,
            "design": design}


def _was_killed(folder: Path) -> bool:
    """Whether ``folder``'s ``sweep.json`` says ``running: true`` (read with the lock held:
    the run that wrote it is gone)."""
    import json

    try:
        return json.loads((folder / "sweep.json").read_text()).get("running") is True
    except (OSError, ValueError, AttributeError):
        return False


def _manifest(design, records, *, running=False, files=(), resumed=0, interrupted=False,
              lost=None, killed=False, elapsed=None) -> dict:
    statuses = [records[i]["status"] if i in records else "missing" for i in range(design.size)]
    failed = [{"index": i, "overrides": records[i]["overrides"], "error": records[i]["error"]}
              for i in range(design.size) if statuses[i] == "failed"]
    return {
        **provenance("sweep"),
        "sweep_hash": design.hash,
        "design": design.to_dict(),
        "dims": design.dims,
        "shape": list(design.shape),
        "points": design.size,
        "points_ok": statuses.count("ok"),
        "points_failed": statuses.count("failed"),
        "points_missing": statuses.count("missing"),
        "points_resumed": resumed,
        "failed": failed,
        "running": running,
        "partial": bool(interrupted or lost or "missing" in statuses),
        "cluster_lost": lost,
        "recovered_killed_run": killed,
        "elapsed_s": elapsed,
        "files": list(files),
    }


def _write_manifest(folder: Path, design, records, **kw) -> dict:
    doc = _manifest(design, records, **kw)
    write_json_atomic(folder / "sweep.json", doc)
    return doc
