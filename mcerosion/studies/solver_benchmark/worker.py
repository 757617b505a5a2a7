"""The worker process of the solver benchmark: serial (scipy, CVODE) tasks beside the JAX work.

Started as ``python -m mcerosion.studies.solver_benchmark.worker FD`` by
:class:`WorkerProcess`. It reads pickled ``(task name, args)`` from its stdin, runs
``TASKS[name](*args)`` and writes the pickled ``(ok, value)`` to the file descriptor ``FD``
(``(False, traceback)`` when the task raised); ``None`` or the end of stdin stops it. Its own
stdout is the parent's, so the tasks' progress lines show as they happen.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
import traceback

from .references import reference_rupture_task, reference_trajectory_task
from .serial import sweep_task

__all__ = ["TASKS", "run_task", "WorkerProcess", "main"]

#: The tasks a worker runs, by name.
TASKS = {
    "reference_rupture": reference_rupture_task,
    "reference_trajectory": reference_trajectory_task,
    "serial_sweep": sweep_task,
}

#: ``python -m`` target of the worker.
MODULE = "mcerosion.studies.solver_benchmark.worker"


def run_task(name: str, args: tuple):
    """``TASKS[name](*args)``.

    Raises
    ------
    KeyError
        For a name not in :data:`TASKS`.
    """
    try:
        fn = TASKS[name]
    except KeyError:
        raise KeyError(f"task = {name!r} is not allowed: one of {', '.join(TASKS)}") from None
    return fn(*args)


class WorkerProcess:
    """A worker process, fed by a thread from a shared job list.

    Jobs are ``(index, kind, problem, task name, args)``; the thread sends the worker the next
    job whenever it is free and stores ``(ok, value)`` in ``results[index]``; the main process
    takes whatever is left (:meth:`take`) once its own work is done. If the worker dies, its job
    goes back on the list and the main process runs it.

    Parameters
    ----------
    jobs : list
        Shared with the caller, popped from the front.
    results : dict
        Filled by the thread.
    """

    def __init__(self, jobs: list, results: dict):
        self.jobs, self.results = jobs, results
        self.lock = threading.Lock()
        read_fd, write_fd = os.pipe()
        self.proc = subprocess.Popen([sys.executable, "-m", MODULE, str(write_fd)],
                                     stdin=subprocess.PIPE, pass_fds=(write_fd,))
        os.close(write_fd)
        self.reader = os.fdopen(read_fd, "rb")
        self.thread = threading.Thread(target=self._feed, daemon=True)
        self.thread.start()

    def take(self):
        """The next job not yet sent to the worker, or None."""
        with self.lock:
            return self.jobs.pop(0) if self.jobs else None

    def _feed(self):
        try:
            while True:
                job = self.take()
                if job is None:
                    break
                i, _, _, task, args = job
                try:
                    pickle.dump((task, args), self.proc.stdin)
                    self.proc.stdin.flush()
                    ok, value = pickle.load(self.reader)
                except (EOFError, OSError, pickle.UnpicklingError):
                    with self.lock:
                        self.jobs.insert(0, job)  # the worker died: run it here
                    return
                self.results[i] = (ok, value)
            pickle.dump(None, self.proc.stdin)
            self.proc.stdin.flush()
        except (OSError, ValueError):
            pass

    def close(self, timeout=None):
        """Wait for the feeding thread, then for the worker to exit (killed after 5 s)."""
        self.thread.join(timeout)
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.reader.close()


def main(argv=None) -> int:
    """The worker's loop: ``argv = [FD]``; returns 0 at the end of its input."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or not argv[0].isdigit():
        print(f"usage: python -m {MODULE} FD", file=sys.stderr)
        return 2
    out = os.fdopen(int(argv[0]), "wb")
    stdin = sys.stdin.buffer
    while True:
        try:
            msg = pickle.load(stdin)
        except EOFError:
            break
        if msg is None:
            break
        name, args = msg
        try:
            value = (True, run_task(name, args))
        except BaseException:  # report, let the main process decide
            value = (False, traceback.format_exc())
        pickle.dump(value, out)
        out.flush()
    out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
