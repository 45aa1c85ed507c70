"""First-order low-pass filter 1/(tau s + 1), one per axis, continuous and discrete.

SPEC section 4 recovers the slow-mode rate dq1 from the gyro signal with this filter; its
cut-off nu_c = 1/(2 pi tau) lies half-way between the two pendulum modes (see
drake_systems.parameters.cutoff_from_modes_hz).

The discrete filter is the exact (zero-order-hold) discretisation at period h:

    x[k+1] = a x[k] + (1 - a) u[k],   a = exp(-h / tau),   y[k] = x[k]

so that x[k] equals the continuous filter's state at t_k when its input is held over each
period. The exported controller FMU uses the same formula (`discrete_filter_coefficient`).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_systems.validation import ConfigError, check_positive


def discrete_filter_coefficient(tau: float, period: float) -> float:
    """a = exp(-period / tau) of the exact discretisation (dimensionless)."""
    check_positive("tau", tau)
    check_positive("period", period)
    return math.exp(-period / tau)


def check_cutoff_below_nyquist(cutoff_hz: float, rate_hz: float, name: str = "cutoff_hz"):
    """Raise unless 0 < cutoff_hz < rate_hz / 2 (the Nyquist rate of the sampled filter)."""
    check_positive(name, cutoff_hz)
    check_positive("rate_hz", rate_hz)
    if cutoff_hz >= 0.5 * rate_hz:
        raise ConfigError(
            f"{name} = {cutoff_hz!r} is not allowed: it must be below the Nyquist rate "
            f"{0.5 * rate_hz!r} Hz of the {rate_hz!r} Hz controller")
    return float(cutoff_hz)


@TemplateSystem.define("ContinuousLowPassFilter_")
def ContinuousLowPassFilter_(T):

    class Impl(LeafSystem_[T]):
        """Continuous low-pass filter  tau x' = u - x,  y = x  (per axis).

        Input port ``u`` (size) and output port ``y`` (size), in the unit of the filtered
        signal (rad/s for the gyro). State x (size). Numeric parameter: [tau] [s].
        """

        def _construct(self, size: int = 1, tau: float = 1.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            check_positive("tau", tau)
            self._size = int(size)
            self._tau = float(tau)
            self.DeclareNumericParameter(BasicVector_[T]([self._tau]))
            state_index = self.DeclareContinuousState(self._size)
            self.input_port = self.DeclareVectorInputPort("u", self._size)
            self.output_port = self.DeclareStateOutputPort("y", state_index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._size, other._tau, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            tau = context.get_numeric_parameter(0).GetAtIndex(0)
            x = context.get_continuous_state_vector().CopyToVector()
            u = self.input_port.Eval(context)
            derivatives.get_mutable_vector().SetFromVector((u - x) / tau)

    return Impl


ContinuousLowPassFilter = ContinuousLowPassFilter_[None]


class DiscreteLowPassFilter(LeafSystem):
    """Exactly discretised low-pass filter at a fixed period (see the module docstring).

    Input port ``u`` (size), output port ``y`` (size) = the state x[k], held over the period.
    Numeric parameter: [tau] [s]; the period [s] is structure (a constructor argument).
    The update at t_k = k period (k = 0, 1, ...) reads the input u(t_k) and sets the state to
    x[k+1] = a x[k] + (1 - a) u(t_k), the continuous filter's value at t_{k+1} when its input
    is held at u(t_k) over the period. (Another sampled system updating at the same instant,
    such as the IMU, is seen with its value from before that instant, as always in Drake.)
    """

    def __init__(self, size: int = 1, tau: float = 1.0, period: float = 1.0 / 400.0):
        super().__init__()
        check_positive("tau", tau)
        check_positive("period", period)
        self._size = int(size)
        self.period = float(period)
        self.DeclareNumericParameter(BasicVector_[float]([float(tau)]))
        state_index = self.DeclareDiscreteState(self._size)
        self.input_port = self.DeclareVectorInputPort("u", self._size)
        self.output_port = self.DeclareStateOutputPort("y", state_index)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)

    def _update(self, context, discrete_state):
        tau = context.get_numeric_parameter(0).GetAtIndex(0)
        a = math.exp(-self.period / tau)
        x = context.get_discrete_state_vector().value()
        u = self.input_port.Eval(context)
        discrete_state.set_value(a * x + (1.0 - a) * np.asarray(u))
