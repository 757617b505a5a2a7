"""Writing result files: one set of atomic writers for every command.

Every file is written to a temporary name in its own folder and renamed into place, so an
interrupted or failed run never leaves a half-written file (a file is either the old one or the
whole new one).

JSON has no infinities or NaN. :func:`clean_json` turns them into ``null`` (the default: for
tables of measurements, where a missing number is missing) or into the strings ``"inf"``,
``"-inf"``, ``"nan"`` (``nonfinite="string"``: for results where an infinite value means
something, such as the rupture time of a grain whose force is below threshold).
"""

from __future__ import annotations

import contextlib
import csv
import fnmatch
import io
import json
import math
import os
import re
import signal
import tempfile
import threading
from pathlib import Path

import numpy as np

__all__ = ["SCHEMA_VERSION", "OutputDirError", "prepare_output_dir", "atomic_write",
           "write_text_atomic", "write_json_atomic", "write_csv_atomic", "clean_json",
           "provenance", "set_command_line", "COMMAND_FILES", "OutputPlan",
           "plan_output_dir", "OutputLock", "LOCK_FILE", "clean_temporaries",
           "signals_deferred"]

#: Version of the layout of every result file (JSON keys, CSV columns). It goes up by one
#: whenever a key or column is renamed, removed or changes meaning, so that files written
#: before and after such a change can be told apart.
SCHEMA_VERSION = 2

_COMMAND_LINE: list[str] | None = None


def set_command_line(argv: list[str] | None) -> None:
    """Record the command line that :func:`provenance` reports (set by the CLI)."""
    global _COMMAND_LINE
    _COMMAND_LINE = None if argv is None else [str(a) for a in argv]


def provenance(command: str) -> dict:
    """What every result file records about how it was made: ``schema_version``,
    ``mcerosion_version``, ``command`` (the subcommand or API function) and ``command_line``
    (the arguments of ``mcerosion`` when run from the command line, else ``None``)."""
    from .._version import __version__

    return {"schema_version": SCHEMA_VERSION, "mcerosion_version": __version__,
            "command": command, "command_line": _COMMAND_LINE}

#: Files whose presence marks a folder as holding results of ``mcerosion run``.
RESULT_FILES = ("summary.json",)


class OutputDirError(ValueError):
    """The output folder cannot be used."""


def prepare_output_dir(path: str | Path, *, force: bool = False,
                       result_files: tuple[str, ...] = RESULT_FILES, create: bool = True,
                       name: str = "--out") -> Path:
    """Refuse ``path`` if it is a file or holds ``result_files`` (unless ``force``); create it
    if needed and ``create``. ``name`` is the parameter the error messages name."""
    path = Path(path)
    _refuse_file_or_results(path, f"{name} = {str(path)!r}", result_files, force)
    if create:
        path.mkdir(parents=True, exist_ok=True)
    return path


#: The files each command writes into its ``--out`` folder (names or glob patterns); the first
#: is the one whose presence marks a folder as holding that command's results. ``--force``
#: removes these, and only these, when the new run does not write them again.
COMMAND_FILES = {
    "run": ("summary.json", "grains.csv", "grains_first_*.csv", "layers.csv",
            "erosion_rate_convergence.png", "rupture_times.png", "diameter.png", "layers.png"),
    "validate": ("validation.json", "report.md", "rupture_error_map.png",
                 "erosion_ratio_ranges.png", "mc_decomposition.png", "timedomain_ratio.png"),
    "figures": ("figures.json", "fig_*.png"),
    "fit": ("fit.json", "fit.png"),
    "bench solvers": ("solvers.json", "solvers.csv", "summary.md", "wp_*.png"),
    "sweep": ("sweep.json", "sweep.nc", "sweep.csv", "sweep.png", "points/*.json"),
}


def _refuse_file_or_results(path: Path, shown: str, result_files, force: bool) -> None:
    """Refuse a ``path`` that is a file, or a folder holding ``result_files`` unless ``force``."""
    if path.exists() and not path.is_dir():
        raise OutputDirError(f"{shown} is not allowed: it is a file, not a folder")
    held = [file for file in result_files if (path / file).exists()]
    if held and not force:
        flag = "--force" if shown.startswith("-") else "force=True"
        raise OutputDirError(f"{shown} is not allowed: it already holds results "
                             f"({', '.join(held)}); pass {flag} to overwrite them")


class OutputPlan:
    """An output folder checked before any work (:func:`plan_output_dir`).

    :meth:`create` makes the folder when the first result is to be written; :meth:`finish`
    then removes the command's own files of an earlier run that this run did not write again
    (``--force``); :meth:`discard` removes the folder again if this command created it and
    wrote nothing into it (an interrupt before the first result leaves no empty folder).
    """

    def __init__(self, path: Path, command: str, stale: dict[Path, tuple[int, int]],
                 lock: OutputLock | None = None, missing: list[Path] | None = None):
        self.path = path
        self.command = command
        self._stale = stale
        self.lock = lock
        self._missing = (missing if missing is not None
                         else [] if path.exists() else _missing_parents(path))
        #: The names of this command's temporaries of a killed earlier run that were removed.
        self.removed_temporaries: list[str] = []

    def create(self) -> Path:
        self.path.mkdir(parents=True, exist_ok=True)
        return self.path

    def finish(self) -> list[str]:
        """Remove the earlier run's files not rewritten by this one; returns their names."""
        removed = []
        for file, stamp in self._stale.items():
            try:
                st = file.stat()
            except FileNotFoundError:
                continue
            if (st.st_ino, st.st_mtime_ns) == stamp:  # not replaced by this run
                file.unlink()
                removed.append(file.name)
        return removed

    def discard(self) -> None:
        """Remove the folders this command created, if they are empty."""
        for folder in self._missing:  # deepest first
            try:
                folder.rmdir()
            except OSError:
                return

    def release(self) -> None:
        """Release the folder's lock (if taken), then :meth:`discard` (the folder goes again
        if this command created it and nothing was written into it)."""
        if self.lock is not None:
            self.lock.release()
            self.lock = None
        self.discard()

    def __enter__(self) -> OutputPlan:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _missing_parents(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist, deepest first."""
    missing = []
    while not path.exists() and path != path.parent:
        missing.append(path)
        path = path.parent
    return missing


def _own_files(path: Path, command: str) -> list[Path]:
    found = []
    for pattern in COMMAND_FILES[command]:
        found += sorted(p for p in path.glob(pattern) if p.is_file())
    return found


def plan_output_dir(path: str | Path, *, command: str, force: bool = False,
                    name: str = "--out", resume: bool = False,
                    lock: bool = False) -> OutputPlan:
    """Check, before any work, that ``command`` can write its results into ``path``.

    Refused, with one line naming ``name``: a path that is a file; a folder holding another
    command's results (see :data:`COMMAND_FILES`; never touched, even with ``force``); a folder
    holding this command's results, unless ``force`` or ``resume`` (a command that carries on
    from its earlier results, such as ``sweep``); a folder that cannot be created or written
    (tested by creating it and a temporary file in it, both removed again).

    With ``lock``, the folder is created and locked (:class:`OutputLock`) until
    :meth:`OutputPlan.release`: a second process planning the same folder is refused while
    this one runs. Holding the lock, the temporaries of an earlier run of ``command`` that was
    killed while writing (:func:`clean_temporaries`) are removed.
    """
    if command not in COMMAND_FILES:
        raise ValueError(f"command = {command!r} is not allowed: one of "
                         f"{', '.join(COMMAND_FILES)}")
    path = Path(path)
    shown = f"{name} = {str(path)!r}"
    if path.is_dir():
        for other, files in COMMAND_FILES.items():
            if other != command and (path / files[0]).exists():
                raise OutputDirError(
                    f"{shown} is not allowed: it holds the results of 'mcerosion {other}' "
                    f"({files[0]}); choose another folder")
    _refuse_file_or_results(path, shown, COMMAND_FILES[command][:1], force or resume)
    missing = _missing_parents(path)
    held = None
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".mcerosion-probe.")
        os.close(fd)
        os.unlink(probe)
        if lock:
            held = OutputLock(path, name=name)
    except OSError as exc:
        raise OutputDirError(f"{shown} is not allowed: it cannot be written "
                             f"({exc.strerror or exc})") from None
    finally:
        if held is None:
            for folder in missing:
                try:
                    folder.rmdir()
                except OSError:
                    break
    plan = None
    try:
        removed = clean_temporaries(path, command) if held is not None else []
        own = _own_files(path, command) if path.is_dir() else []
        stale = {}
        if force:
            for file in own:
                st = file.stat()
                stale[file] = (st.st_ino, st.st_mtime_ns)
        plan = OutputPlan(path, command, stale, lock=held,
                          missing=missing if held is not None else None)
        plan.removed_temporaries = removed
        return plan
    finally:
        if plan is None and held is not None:
            held.release()


#: The lock file of an output folder (:class:`OutputLock`).
LOCK_FILE = ".mcerosion.lock"

#: The locks this process holds, by the folder's real path: ``[OutputLock, count]``.
_HELD: dict[str, list] = {}
_HELD_GUARD = threading.Lock()


class OutputLock:
    """An exclusive lock on an output folder: ``fcntl.flock`` on ``DIR/.mcerosion.lock``,
    which holds the owner's pid.

    A second process is refused at once with :class:`OutputDirError` naming the folder and the
    pid that holds it. The kernel releases a ``flock`` when its process dies, however it dies,
    so a lock file left by a killed run is stale and simply taken over. Within one process the
    lock is re-entrant (the command line and the API function it calls both take it).
    """

    def __init__(self, folder: str | Path, *, name: str = "--out"):
        import fcntl

        self.folder = Path(folder)
        self.path = self.folder / LOCK_FILE
        self._key = os.path.realpath(self.folder)
        with _HELD_GUARD:
            held = _HELD.get(self._key)
            if held is not None:
                held[1] += 1
                self._fd = None
                return
            while True:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    pid = _read_pid(fd)
                    os.close(fd)
                    owner = f"pid {pid}" if pid else "another process"
                    raise OutputDirError(
                        f"{name} = {str(self.folder)!r} is not allowed: another mcerosion run "
                        f"({owner}) is writing into it; wait for it to end or choose another "
                        "folder") from None
                try:  # the file may have been removed by its last owner meanwhile: retry
                    same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
                except FileNotFoundError:
                    same = False
                if same:
                    break
                os.close(fd)
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self._fd = fd
            _HELD[self._key] = [self, 1]

    def release(self) -> None:
        """Release the lock (the file goes with the last holder in this process)."""
        with _HELD_GUARD:
            held = _HELD.get(self._key)
            if held is None:
                return
            held[1] -= 1
            if held[1] > 0:
                return
            del _HELD[self._key]
            owner = held[0]
            with contextlib.suppress(OSError):
                os.unlink(owner.path)
            os.close(owner._fd)


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None


#: The name :func:`atomic_write` gives a temporary: ``.<name>.<8 characters of mkstemp>``
#: and a suffix (``.tmp``, ``.nc``, ``.png``); the probe of :func:`plan_output_dir` too.
_TEMPORARY = re.compile(r"^\.(?P<name>.+)\.[a-z0-9_]{8}(?P<suffix>\.tmp|\.nc|\.png)$")
_PROBE = re.compile(r"^\.mcerosion-probe\.[a-z0-9_]{8}$")


def clean_temporaries(folder: str | Path, command: str) -> list[str]:
    """Remove the temporaries that a killed run of ``command`` left in ``folder``: files named
    as :func:`atomic_write` names them, for one of the command's files
    (:data:`COMMAND_FILES`, ``points/*.json`` included), and nothing else. Call it only with
    the folder's lock held (another run's temporaries are its files being written). Returns
    the names removed, relative to ``folder``."""
    folder = Path(folder)
    removed = []
    patterns: dict[str, list[str]] = {}
    for pattern in COMMAND_FILES[command]:
        sub, _, base = pattern.rpartition("/")
        patterns.setdefault(sub, []).append(base)
    for sub, bases in patterns.items():
        where = folder / sub if sub else folder
        if not where.is_dir():
            continue
        for entry in where.iterdir():
            match = _TEMPORARY.match(entry.name)
            own = match is not None and any(fnmatch.fnmatchcase(match["name"], base)
                                            for base in bases)
            if (own or (not sub and _PROBE.match(entry.name))) and entry.is_file():
                with contextlib.suppress(FileNotFoundError):
                    entry.unlink()
                    removed.append(str(entry.relative_to(folder)))
    return sorted(removed)


@contextlib.contextmanager
def signals_deferred():
    """Hold back SIGINT and SIGTERM while the block runs (a file that must be finished, such as
    a summary), then act on the first one that came: its handler runs as the block ends (Ctrl-C
    raises ``KeyboardInterrupt`` there). Outside the main thread it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[tuple[int, object]] = []
    previous = {}

    def hold(signum, frame):
        pending.append((signum, frame))

    for signum in (signal.SIGINT, signal.SIGTERM):
        previous[signum] = signal.signal(signum, hold)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if pending:
            signum, frame = pending[0]
            handler = previous[signum]
            if callable(handler):
                handler(signum, frame)
            elif handler == signal.SIG_DFL:
                if signum == signal.SIGINT:
                    raise KeyboardInterrupt
                signal.raise_signal(signum)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write, suffix: str) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it into place."""
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    except OSError as exc:
        raise _naming(exc, path) from None
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except OSError as exc:
        raise _naming(exc, path) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _naming(exc: OSError, path: Path) -> OSError:
    """``exc`` naming the file that was being written, not its temporary (or nothing): "[Errno
    28] No space left on device: 'out/grains.csv'"."""
    if exc.errno is None:
        return exc
    return OSError(exc.errno, exc.strerror, str(path))  # the subclass of the errno


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""

    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)

    atomic_write(Path(path), write, ".tmp")


def clean_json(obj, nonfinite: str = "null"):
    """Plain JSON values: numpy scalars and arrays to Python; non-finite floats to ``None``
    (``nonfinite="null"``) or to ``"inf"``, ``"-inf"``, ``"nan"`` (``nonfinite="string"``)."""
    if nonfinite not in ("null", "string"):
        raise ValueError(f"nonfinite = {nonfinite!r} is not allowed: use 'null' or 'string'")
    if isinstance(obj, dict):
        return {str(k): clean_json(v, nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean_json(v, nonfinite) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean_json(obj.tolist(), nonfinite)
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if nonfinite == "null" else str(obj)
    return obj


def write_json_atomic(path: str | Path, obj, nonfinite: str = "null", indent: int = 2) -> None:
    """Write ``obj`` as JSON atomically (non-finite floats as :func:`clean_json` says)."""
    text = json.dumps(clean_json(obj, nonfinite), indent=indent, allow_nan=False)
    write_text_atomic(path, text + "\n")


def write_csv_atomic(path: str | Path, header: list[str], columns: list) -> None:
    """Write equal-length ``columns`` under ``header`` as CSV atomically (floats to 10 digits)."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    for row in zip(*columns):
        writer.writerow([f"{v:.10g}" if isinstance(v, (float, np.floating)) else v for v in row])
    write_text_atomic(path, buf.getvalue())
