"""Shared fixtures. Kept minimal: float64 is on (as the package itself sets it) and nothing else
changes how other tests run."""

from __future__ import annotations

import jax
import pytest

import mcerosion

jax.config.update("jax_enable_x64", True)


@pytest.fixture
def default_scene() -> mcerosion.Scene:
    """The paper's standard set-up: 200-400 um glass beads, silicone oil V100, W = 0.3 %."""
    return mcerosion.default_scene()
