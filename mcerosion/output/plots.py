"""Plotting helpers: matplotlib without a display, figures saved atomically."""

from __future__ import annotations

from pathlib import Path

from .files import atomic_write

__all__ = ["pyplot", "save_figure", "close_figure"]


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:
    """Save ``fig`` as a PNG atomically."""
    atomic_write(Path(path), lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches="tight"), ".png")


def close_figure(fig, out: str | Path, name: str) -> str:
    """Lay ``fig`` out, save it as ``out/name`` (atomically), close it, and return ``name``."""
    fig.tight_layout()
    save_figure(fig, Path(out) / name)
    pyplot().close(fig)
    return name
