"""Shared fixtures: seeded RNGs and the shipped scenes as problems."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rrtcore import Problem, resolve_scene


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def seed_problem() -> Problem:
    return Problem.from_scene(resolve_scene("seed_2d"))


_WARM: list[subprocess.Popen] = []


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile rrtcore's kernels into numba's cache on the other core while the tests run (a machine's first run
    otherwise compiles each in the first test or service process that calls it, one after the other: about a
    minute of a fresh clone's fast suite). Each kernel is compiled at most twice (here and in a test that
    gets there first); numba writes its cache files atomically. Nothing is asserted here."""
    _WARM.append(subprocess.Popen([sys.executable, "-m", "rrtcore.kernels.warm", "--quiet"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    for proc in _WARM:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
