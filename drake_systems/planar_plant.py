"""Planar double pendulum of the SAM, hand-written as a scalar-convertible LeafSystem.

The design model of SPEC section 3 and the cross-check of the 3-D MultibodyPlant model.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import cos, sin
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_systems.parameters import SamParameters

# Order of the numeric parameter vector of PlanarSamPlant.
PLANAR_PARAMETER_NAMES = ("m1", "m2", "l1", "l2", "g", "d1", "d2", "I2")


def planar_parameter_vector(params: SamParameters, platform_inertia: float | None = None):
    """[m1, m2, l1, l2, g, d1, d2, I2] for PlanarSamPlant from the SAM parameters.

    I2 defaults to the platform's inertia about its y axis (the axis normal to the x-z plane
    in which the planar model moves).
    """
    params.validate()
    inertia = params.platform_inertia_yy if platform_inertia is None else platform_inertia
    return np.array([params.m1, params.m2, params.l1, params.l2, params.g,
                     params.joint1_damping, params.joint2_damping, inertia])


@TemplateSystem.define("PlanarSamPlant_")
def PlanarSamPlant_(T):

    class Impl(LeafSystem_[T]):
        r"""Planar double pendulum: hook point mass m1 on link 1, platform on link 2.

        Coordinates (SPEC section 3): q1 = angle of link 1 from the downward vertical,
        q2 = angle of link 2 relative to link 1, theta = q1 + q2 (what the IMU measures).
        With p_hook = l1 [sin q1, -cos q1] and p_platform = p_hook + l2 [sin theta, -cos theta]
        in the x-z plane (z up), Lagrange's equations in (q1, theta) are, with c = cos q2,
        s = sin q2, m12 = m1 + m2:

            m12 l1^2 q1'' + m2 l1 l2 c theta'' - m2 l1 l2 s theta'^2 + g m12 l1 sin q1 = Q1
            m2 l1 l2 c q1'' + (m2 l2^2 + I2) theta'' + m2 l1 l2 s q1'^2 + g m2 l2 sin theta = Qt

        The force F acts at the platform perpendicular to link 2 (along [cos theta, sin theta]),
        the torque T on the platform, so by virtual work Q1 = F l1 c and Qt = F l2 + T, which is
        J^T [F; T] of SPEC's body twist v_b = l1 c q1' + l2 theta', w_b = theta'. The joints have
        viscous damping d1 (on q1') and d2 (on q2' = theta' - q1').

        State x = [q1, q2, q1', q2'] [rad, rad, rad/s, rad/s].

        Input ports:
          - ``propeller_wrench`` [F (N), T (N m)]
          - ``disturbance_wrench`` [F (N), T (N m)], same point and sense; may be left
            unconnected (then zero)
        Output ports:
          - ``state`` x (4)
          - ``w_WB`` platform angular rate theta' [rad/s] (1)
          - ``theta`` platform angle theta [rad] (1)
          - ``v_b`` platform velocity perpendicular to link 2, l1 cos(q2) q1' + l2 theta' [m/s]

        Numeric parameter (one group): [m1 kg, m2 kg, l1 m, l2 m, g m/s^2, d1 N m s/rad,
        d2 N m s/rad, I2 kg m^2] (see PLANAR_PARAMETER_NAMES).
        """

        def _construct(self, parameter_vector=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if parameter_vector is None:
                parameter_vector = planar_parameter_vector(SamParameters())
            self._parameter_vector = np.asarray(parameter_vector, dtype=float).copy()
            if self._parameter_vector.shape != (len(PLANAR_PARAMETER_NAMES),):
                raise ValueError(
                    f"parameter_vector has shape {self._parameter_vector.shape}, expected "
                    f"({len(PLANAR_PARAMETER_NAMES)},) = {PLANAR_PARAMETER_NAMES}")
            self.DeclareNumericParameter(BasicVector_[T](self._parameter_vector))
            state_index = self.DeclareContinuousState(2, 2, 0)
            self.propeller_wrench_port = self.DeclareVectorInputPort("propeller_wrench", 2)
            self.disturbance_wrench_port = self.DeclareVectorInputPort("disturbance_wrench", 2)
            self.state_port = self.DeclareStateOutputPort("state", state_index)
            self.w_port = self.DeclareVectorOutputPort(
                "w_WB", 1, self._calc_w, prerequisites_of_calc={self.all_state_ticket()})
            self.theta_port = self.DeclareVectorOutputPort(
                "theta", 1, self._calc_theta, prerequisites_of_calc={self.all_state_ticket()})
            self.v_b_port = self.DeclareVectorOutputPort(
                "v_b", 1, self._calc_v_b,
                prerequisites_of_calc={self.all_state_ticket(), self.all_parameters_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._parameter_vector, converter=converter)

        def _x(self, context):
            return context.get_continuous_state_vector().CopyToVector()

        def _calc_w(self, context, output):
            x = self._x(context)
            output.SetAtIndex(0, x[2] + x[3])

        def _calc_theta(self, context, output):
            x = self._x(context)
            output.SetAtIndex(0, x[0] + x[1])

        def _calc_v_b(self, context, output):
            p = context.get_numeric_parameter(0).CopyToVector()
            x = self._x(context)
            l1, l2 = p[2], p[3]
            output.SetAtIndex(0, l1 * cos(x[1]) * x[2] + l2 * (x[2] + x[3]))

        def DoCalcTimeDerivatives(self, context, derivatives):
            p = context.get_numeric_parameter(0).CopyToVector()
            m1, m2, l1, l2, g, d1, d2, I2 = (p[i] for i in range(8))
            q1, q2, dq1, dq2 = self._x(context)
            u = self.propeller_wrench_port.Eval(context)
            if self.disturbance_wrench_port.HasValue(context):
                u = u + self.disturbance_wrench_port.Eval(context)
            force, torque = u[0], u[1]
            theta = q1 + q2
            dtheta = dq1 + dq2
            c = cos(q2)
            s = sin(q2)
            m12 = m1 + m2
            coupling = m2 * l1 * l2
            # Mass matrix in (q1, theta).
            M11 = m12 * l1 * l1
            M12 = coupling * c
            M22 = m2 * l2 * l2 + I2
            Q1 = (force * l1 * c - d1 * dq1 + d2 * dq2
                  + coupling * s * dtheta * dtheta - g * m12 * l1 * sin(q1))
            Q2 = (force * l2 + torque - d2 * dq2
                  - coupling * s * dq1 * dq1 - g * m2 * l2 * sin(theta))
            det = M11 * M22 - M12 * M12
            ddq1 = (M22 * Q1 - M12 * Q2) / det
            ddtheta = (M11 * Q2 - M12 * Q1) / det
            derivatives.get_mutable_vector().SetFromVector(
                np.array([dq1, dq2, ddq1, ddtheta - ddq1]))

        def energy(self, context):
            """Kinetic plus potential energy [J] (zero of potential at the suspension point)."""
            p = context.get_numeric_parameter(0).CopyToVector()
            m1, m2, l1, l2, g, _, _, I2 = (p[i] for i in range(8))
            q1, q2, dq1, dq2 = self._x(context)
            theta = q1 + q2
            dtheta = dq1 + dq2
            kinetic = (0.5 * (m1 + m2) * l1**2 * dq1**2 + 0.5 * (m2 * l2**2 + I2) * dtheta**2
                       + m2 * l1 * l2 * cos(q2) * dq1 * dtheta)
            potential = -g * ((m1 + m2) * l1 * cos(q1) + m2 * l2 * cos(theta))
            return kinetic + potential

    return Impl


PlanarSamPlant = PlanarSamPlant_[None]
