"""Shared fixtures: the leg, the four-bar fixture, a seeded generator, the shared gait data."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from exo_pin.mechanism.leg import Leg, load_leg
from exo_pin.mechanism.model import Mechanism, load_mechanism

FIXTURES = Path(__file__).resolve().parent / "fixtures"
SHARED_ENV = "EXO_PIN_SHARED"


def shared_root(option: str | None = None) -> Path:
    """The shared data folder: ``--shared DIR``, else ``$EXO_PIN_SHARED``, else ``../shared``."""
    if option:
        return Path(option)
    if os.environ.get(SHARED_ENV):
        return Path(os.environ[SHARED_ENV])
    return Path(__file__).resolve().parents[1].parent / "shared"


SHARED = shared_root()
SHARED_GAIT = SHARED / "data" / "gait"


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--shared",
        default=None,
        metavar="DIR",
        help=f"the shared data folder (default: ${SHARED_ENV}, else ../shared beside the project)",
    )


def pytest_configure(config: pytest.Config) -> None:
    global SHARED, SHARED_GAIT
    SHARED = shared_root(config.getoption("--shared"))
    SHARED_GAIT = SHARED / "data" / "gait"


@pytest.fixture(scope="session")
def leg() -> Leg:
    return load_leg()


@pytest.fixture(scope="session")
def fourbar() -> Mechanism:
    return load_mechanism(FIXTURES / "fourbar.urdf")


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def shared_gait_file(*parts: str) -> Path:
    """A file of ../shared/data/gait, or skip the test saying what is missing."""
    path = SHARED_GAIT.joinpath(*parts)
    if not path.exists():
        pytest.skip(
            f"shared gait data not found at {path} (../shared beside the project, "
            f"${SHARED_ENV} or --shared DIR)"
        )
    return path


def central_difference(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Jacobian of ``f`` at ``x`` by central differences, shape ``f(x).shape + x.shape``."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e.flat[i] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.stack(cols, axis=-1)
