"""Shared fixtures: the seed plants, written once (seed 000 eq. 26, seed 001 eq. 22)."""

from __future__ import annotations

import matplotlib
import pytest

from synth.lti import DiscreteTF, pi_controller

matplotlib.use("Agg")

FS_HZ = 50e3  # seed 000's N column and seed 001 both mean fs = 50 kHz (DESIGN.md)


def seed000_plant() -> DiscreteTF:
    """Seed 000 eq. (26)."""
    return DiscreteTF.from_factors(
        -1.3906e-4,
        [[1, 2.1708, 2.196], [1, 3.0375, 31.9162], [1, -11.4914]],
        [[1, -0.2944, 0.2061], [1, 0.3720, 0.8702], [1, -0.4428]],
        FS_HZ, delay=1)


def seed001_plant() -> DiscreteTF:
    """Seed 001 eq. (22)."""
    return DiscreteTF.from_factors(
        0.0094, [[1, 0.5351, 2.561], [1, -4.552, 8.908]],
        [[1, -0.8756, 0.2821], [1, 0.208, 0.8655]], FS_HZ, delay=1)


@pytest.fixture
def plant000():
    return seed000_plant()


@pytest.fixture
def plant001():
    return seed001_plant()


@pytest.fixture
def pi_seed():
    """Kp = 0.1, Ki = 6000 (seed 000 Table I; seed 001 Sec. III-C)."""
    return pi_controller(0.1, 6000.0, FS_HZ)
