"""The README's code runs as written: it is read when the tests are collected (never copied here),
so that it cannot drift from the code.

What runs, by rule:

- every fenced ```` ```python ```` block of the README, in a fresh temporary folder (with
  ``examples/`` beside it, as in a clone), in this process;
- every line of the ```` ```bash ```` blocks of the sections named in :data:`SHELL_SECTIONS`,
  each ``&&``-joined command on its own: ``mcerosion ...`` commands run as a subprocess in a
  fresh temporary folder and must exit with status 0; the others are skipped by the rules of
  :data:`SKIPPED` (installing the package, running the test suite, starting the services of a
  cluster of the user's own, commands that need that cluster), and a command no rule names
  fails the test, so that a new kind of line is classified rather than ignored;
- each ```` ```toml ```` block of the Sweeps section is a sweep file :func:`load_sweep` accepts.

Heavy blocks are marked ``slow`` (deselected by default; ``pytest -m slow tests/test_readme.py``
runs them): a block or command naming one of the files of :data:`HEAVY`, whose runs take
minutes. Everything else runs at the README's own sizes, about 40 s on 2 idle cores.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

#: The sections (``## `` headings) whose shell lines run.
SHELL_SECTIONS = ("Quickstart", "Sweeps")

#: Commands not run, by the start of the command, and why.
SKIPPED = {
    ("pip", "install"): "installs the package (the tests run in the installed one)",
    ("python", "-m", "pytest"): "the test suite itself",
    ("pytest",): "the test suite itself",
    ("dask", "scheduler"): "a service of the user's own cluster (runs until stopped)",
    ("dask", "worker"): "a service of the user's own cluster (runs until stopped)",
}

#: Commands that need the user's own cluster: a placeholder address in them.
PLACEHOLDER = re.compile(r"tcp://HOST\b")

#: Files whose blocks are marked ``slow``, and why.
HEAVY = {"examples/sweep_viscosity.toml": "21 time-domain points, about 90 s on 2 cores"}

_FENCE = re.compile(r"^```(\w*)\s*$")


def readme_blocks() -> list[tuple[str, str, str]]:
    """``(section, language, text)`` of each fenced block of the README, in order."""
    blocks, section, language, lines = [], "", None, []
    for line in README.read_text().splitlines():
        fence = _FENCE.match(line)
        if language is None:
            if line.startswith("## "):
                section = line[3:].strip()
            elif fence:
                language, lines = fence.group(1), []
        elif line.startswith("```"):
            blocks.append((section, language, "\n".join(lines) + "\n"))
            language = None
        else:
            lines.append(line)
    return blocks


def _heavy(text: str):
    return [pytest.mark.slow for name in HEAVY if name in text][:1]


def _cases(language: str, sections=None):
    cases = []
    for n, (section, lang, text) in enumerate(readme_blocks()):
        if lang == language and (sections is None or section in sections):
            cases.append(pytest.param(text, id=f"{section}-block{n}", marks=_heavy(text)))
    return cases


def shell_commands() -> list:
    """Each command of the shell lines of :data:`SHELL_SECTIONS`, as a ``pytest.param``."""
    cases = []
    for section, lang, text in readme_blocks():
        if lang not in ("bash", "sh", "shell", "console") or section not in SHELL_SECTIONS:
            continue
        for line in text.splitlines():
            words = shlex.split(line, comments=True)
            command: list[str] = []
            for word in [*words, "&&"]:
                if word != "&&":
                    command.append(word)
                    continue
                if command:
                    shown = " ".join(command)
                    cases.append(pytest.param(command, id=f"{section}: {shown}",
                                              marks=_heavy(shown)))
                command = []
    return cases


def _fresh_folder(tmp_path: Path) -> Path:
    """A temporary folder with the clone's ``examples/`` beside it."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    return tmp_path


def test_the_readme_has_blocks_of_each_kind():
    kinds = {(section, lang) for section, lang, _ in readme_blocks()}
    assert ("From Python", "python") in kinds and ("Quickstart", "bash") in kinds
    assert ("Sweeps", "bash") in kinds and ("Sweeps", "toml") in kinds


@pytest.mark.parametrize("code", _cases("python"))
def test_python_block(code, tmp_path, monkeypatch):
    monkeypatch.chdir(_fresh_folder(tmp_path))
    exec(compile(code, str(README), "exec"), {"__name__": "__readme__"})


_ASSIGNMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=")


@pytest.mark.parametrize("command", shell_commands())
def test_shell_command(command, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    while command and _ASSIGNMENT.match(command[0]):  # VAR=value before the command
        name, _, value = command[0].partition("=")
        env[name], command = value, command[1:]
    for start, why in SKIPPED.items():
        if tuple(command[:len(start)]) == start:
            pytest.skip(f"{' '.join(start)}: {why}")
    if any(PLACEHOLDER.search(word) for word in command):
        pytest.skip("needs the user's own Dask cluster (a placeholder address)")
    assert command[0] == "mcerosion", (
        f"README shell line {' '.join(command)!r}: no rule of tests/test_readme.py says "
        "whether it runs; add one")
    proc = subprocess.run([sys.executable, "-m", "mcerosion", *command[1:]],
                          cwd=_fresh_folder(tmp_path), env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("text", _cases("toml", sections=("Sweeps",)))
def test_sweep_file_block(text):
    from mcerosion.studies.sweep import load_sweep

    design = load_sweep(tomllib.loads(text))
    assert design.size > 0 and all(p.index == i for i, p in enumerate(design.points))
