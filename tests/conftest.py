"""Shared fixtures: seeded RNGs and the shipped scenes as problems."""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore import Problem, resolve_scene


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def seed_problem() -> Problem:
    return Problem.from_scene(resolve_scene("seed_2d"))
