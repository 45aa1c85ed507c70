"""Shared fixtures and helpers of the test suite."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

from drake_systems.parameters import PlatformGeometry, SamParameters


def point_mass_parameters(**overrides) -> SamParameters:
    """The nominal SAM with (numerically) point masses and no joint damping.

    Drake needs a little inertia on each rotating body, so the platform is a 1 mm cube and the
    hook's axial inertia is 1e-7 kg m^2: their effect on the swing frequencies is ~1e-8
    relative, far below the tolerances that use them.
    """
    values = dict(joint1_damping=0.0, joint2_damping=0.0, hook_spin_damping=0.0,
                  hook_axial_inertia=1e-7, platform=PlatformGeometry(1e-3, 1e-3, 1e-3))
    values.update(overrides)
    return SamParameters(**values)


def accurate_simulator(system, context, accuracy: float = 1e-10, max_step: float = 0.01):
    """A Simulator with Drake's error-controlled RK5 at a tight accuracy."""
    simulator = Simulator(system, context)
    integrator = ResetIntegratorFromFlags(simulator, "runge_kutta5", max_step)
    integrator.set_target_accuracy(accuracy)
    simulator.Initialize()
    return simulator


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
