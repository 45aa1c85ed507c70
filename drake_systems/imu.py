"""The platform's IMU/AHRS: angular velocity in the platform frame and orientation.

Noise convention: the gyro noise is white with a one-sided power spectral density equal to
density^2 [(rad/s)^2/Hz] on each axis, density given in rad/s/sqrt(Hz) (the sensor's
calibration certificate gives 0.009 deg/s/sqrt(Hz)). Sampled at rate f_s, a white sequence of
standard deviation sigma has one-sided PSD 2 sigma^2 / f_s up to f_s / 2, so each sample gets

    sigma = density * sqrt(f_s / 2).

The noise of sample k (t_k = k / f_s) is a pure function of (seed, k): it is drawn in blocks
from numpy's PCG64 generator seeded with (seed, block index), so the same seed gives the same
log bit for bit, a cloned context or a second simulation reproduces it, and another seed gives
another noise.

Orientation: the AHRS reports R_WB as a unit quaternion [qw, qx, qy, qz] in the inertial frame
W (z up, gravity-levelled; initialised to the platform frame of the hanging rest position);
it is passed through without noise.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform, RigidTransform_, atan2
from pydrake.multibody.math import SpatialVelocity, SpatialVelocity_
from pydrake.systems.framework import LeafSystem, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_systems.validation import check_finite, check_nonnegative, check_positive

DEFAULT_GYRO_NOISE_DENSITY = math.radians(0.009)  # [rad/s/sqrt(Hz)]
_NOISE_BLOCK = 4096  # samples per generated block of noise


def gyro_noise_sigma(noise_density: float, rate_hz: float) -> float:
    """Standard deviation [rad/s] of one gyro sample (see the module docstring)."""
    check_nonnegative("noise_density", noise_density)
    check_positive("rate_hz", rate_hz)
    return noise_density * math.sqrt(0.5 * rate_hz)


def yaw_from_quaternion(qw, qx, qy, qz):
    """Yaw [rad] of R_WB (z-y-x Euler angles): the heading of B's x axis about W's z axis."""
    return atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


class GyroNoise:
    """Deterministic white noise n[k] (3 axes) of a given sigma as a function of (seed, k)."""

    def __init__(self, sigma: float, seed: int):
        self.sigma = float(sigma)
        self.seed = int(seed)
        self._blocks: dict[int, np.ndarray] = {}

    def sample(self, k: int) -> np.ndarray:
        block, index = divmod(int(k), _NOISE_BLOCK)
        values = self._blocks.get(block)
        if values is None:
            if len(self._blocks) > 8:
                self._blocks.clear()
            generator = np.random.Generator(np.random.PCG64([self.seed, block]))
            values = self.sigma * generator.standard_normal((_NOISE_BLOCK, 3))
            self._blocks[block] = values
        return values[index]


class SampledImu(LeafSystem):
    """A sampled IMU/AHRS on one body, at a fixed rate, with gyro white noise and a bias.

    At each sample t_k = k / rate_hz it stores

        w_meas[k] = w_WB_B(t_k) + bias + n[k]        q_meas[k] = q_WB(t_k)

    and holds them until the next sample (w_WB_B = R_WB^T w_WB_W, the body's angular velocity
    in its own frame B, which is what a gyro fixed to B measures).

    Input ports (as Drake's Gyroscope, connected to a MultibodyPlant's outputs):
      - ``body_poses`` (abstract, list of RigidTransform X_WB)
      - ``body_spatial_velocities`` (abstract, list of SpatialVelocity V_WB_W)
    Output ports:
      - ``w_WB_B`` measured angular velocity in B [rad/s] (3)
      - ``q_WB`` measured orientation, unit quaternion [qw, qx, qy, qz] (4)

    Constructor: body_index (the body carrying the IMU), rate_hz [Hz], noise_density
    [rad/s/sqrt(Hz)] (see the module docstring), bias [rad/s] (3), seed (int).
    """

    def __init__(self, body_index: int, rate_hz: float = 400.0,
                 noise_density: float = DEFAULT_GYRO_NOISE_DENSITY, bias=(0.0, 0.0, 0.0),
                 seed: int = 0):
        super().__init__()
        check_positive("rate_hz", rate_hz)
        check_nonnegative("noise_density", noise_density)
        bias = np.asarray(bias, dtype=float)
        if bias.shape != (3,):
            raise ValueError(f"bias = {bias.tolist()!r} must have 3 components [rad/s]")
        for axis, value in zip("xyz", bias, strict=True):
            check_finite(f"bias.{axis}", float(value))
        self._body_index = int(body_index)
        self.rate_hz = float(rate_hz)
        self.period = 1.0 / self.rate_hz
        self.bias = bias
        self.noise = GyroNoise(gyro_noise_sigma(noise_density, rate_hz), seed)
        self.poses_input = self.DeclareAbstractInputPort(
            "body_poses", Value[list[RigidTransform]]())
        self.velocities_input = self.DeclareAbstractInputPort(
            "body_spatial_velocities", Value[list[SpatialVelocity]]())
        w_index = self.DeclareDiscreteState(3)
        q_index = self.DeclareDiscreteState(np.array([1.0, 0.0, 0.0, 0.0]))
        self.w_output = self.DeclareStateOutputPort("w_WB_B", w_index)
        self.q_output = self.DeclareStateOutputPort("q_WB", q_index)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._sample)

    def _sample(self, context, discrete_state):
        # On the hot path (every sample): plain calls, no temporaries beyond what is needed.
        k = round(context.get_time() * self.rate_hz)
        i = self._body_index
        R_WB = self.poses_input.Eval(context)[i].rotation()
        w_WB_W = self.velocities_input.Eval(context)[i].rotational()
        w = R_WB.matrix().T.dot(w_WB_W) + self.bias + self.noise.sample(k)
        discrete_state.set_value(0, w)
        discrete_state.set_value(1, R_WB.ToQuaternion().wxyz())


@TemplateSystem.define("ContinuousImu_")
def ContinuousImu_(T):

    class Impl(LeafSystem_[T]):
        """Noise-free continuous IMU for linearisation: w_WB_B and q_WB of one body.

        Same ports as SampledImu: inputs ``body_poses``, ``body_spatial_velocities``;
        outputs ``w_WB_B`` [rad/s] (3) and ``q_WB`` [qw, qx, qy, qz] (4).
        """

        def _construct(self, body_index: int = 0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._body_index = int(body_index)
            self.poses_input = self.DeclareAbstractInputPort(
                "body_poses", Value[list[RigidTransform_[T]]]())
            self.velocities_input = self.DeclareAbstractInputPort(
                "body_spatial_velocities", Value[list[SpatialVelocity_[T]]]())
            inputs = {self.all_input_ports_ticket()}
            self.w_output = self.DeclareVectorOutputPort(
                "w_WB_B", 3, self._calc_w, prerequisites_of_calc=inputs)
            self.q_output = self.DeclareVectorOutputPort(
                "q_WB", 4, self._calc_q, prerequisites_of_calc=inputs)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._body_index, converter=converter)

        def _calc_w(self, context, output):
            R_WB = self.poses_input.Eval(context)[self._body_index].rotation()
            w_WB_W = self.velocities_input.Eval(context)[self._body_index].rotational()
            output.SetFromVector(R_WB.inverse().multiply(w_WB_W))

        def _calc_q(self, context, output):
            q = self.poses_input.Eval(context)[self._body_index].rotation().ToQuaternion()
            output.SetFromVector(q.wxyz())

    return Impl


ContinuousImu = ContinuousImu_[None]
