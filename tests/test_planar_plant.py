"""The planar plant: Drake's linearisation against SPEC's hand-derived matrices and mode
formula, energy conservation, and the 3-D plant moving in a plane."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import accurate_simulator, point_mass_parameters
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from diagrams.linearization import (
    linearize_planar,
    linearize_sam,
    oscillation_frequencies_hz,
    spec_planar_matrices,
)
from drake_systems.parameters import SamParameters, mode_frequencies_hz
from drake_systems.planar_plant import PlanarSamPlant, planar_parameter_vector
from drake_systems.sam_plant import make_sam_plant, set_joint_angles


@pytest.mark.parametrize("l1", [4.0, 6.0, 10.0])
def test_linearised_planar_matrices_equal_spec(l1):
    params = SamParameters(l1=l1, joint1_damping=0.0, joint2_damping=0.0)
    model = linearize_planar(params, cutoff_hz=0.47)
    A, B, C = spec_planar_matrices(params.m1, params.m2, params.l1, params.l2, params.g,
                                   model.tau)
    np.testing.assert_allclose(model.A, A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(model.B, B, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(model.C, C, rtol=0, atol=0)


@pytest.mark.parametrize("m1, m2, l1, l2", [(18.5, 55.0, 6.0, 2.2), (18.5, 55.0, 4.0, 2.2),
                                            (10.0, 80.0, 10.0, 1.5)])
def test_planar_mode_frequencies_equal_formula(m1, m2, l1, l2):
    params = SamParameters(m1=m1, m2=m2, l1=l1, l2=l2, joint1_damping=0.0, joint2_damping=0.0)
    frequencies = oscillation_frequencies_hz(linearize_planar(params).A)
    formula = mode_frequencies_hz(m1, m2, l1, l2)
    # The filter adds a real pole only: the two oscillations are the pendulum's.
    assert len(frequencies) == 2
    np.testing.assert_allclose(frequencies, formula, rtol=1e-9)


def test_joint_damping_makes_the_linearised_modes_decay():
    frequencies = linearize_planar(SamParameters(joint1_damping=2.0, joint2_damping=2.0)).A
    eigenvalues = np.linalg.eigvals(frequencies[:4, :4])
    assert np.all(eigenvalues.real < 0)


def _planar_energy_run(duration: float, x0):
    params = point_mass_parameters()
    plant = PlanarSamPlant(planar_parameter_vector(params, platform_inertia=3.0))
    context = plant.CreateDefaultContext()
    plant.get_input_port(0).FixValue(context, [0.0, 0.0])
    plant.get_input_port(1).FixValue(context, [0.0, 0.0])
    context.SetContinuousState(x0)
    energies = [plant.energy(context)]
    simulator = accurate_simulator(plant, context, accuracy=1e-11)
    for t in np.linspace(0.0, duration, 121)[1:]:
        simulator.AdvanceTo(t)
        energies.append(plant.energy(context))
    rest = plant.CreateDefaultContext()
    return np.array(energies), plant.energy(rest)


def test_planar_energy_is_constant_without_damping_and_input():
    energies, rest = _planar_energy_run(60.0, [0.4, -0.3, 0.2, -0.5])
    drift = np.max(np.abs(energies - energies[0])) / (energies[0] - rest)
    assert drift < 1e-6


def test_sam_plant_energy_is_constant_without_damping_and_input():
    params = SamParameters(joint1_damping=0.0, joint2_damping=0.0, hook_spin_damping=0.0)
    sam = make_sam_plant(params)
    diagram = sam.diagram
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("propeller_wrench_B").FixValue(context, np.zeros(6))
    diagram.GetInputPort("disturbance_wrench_B").FixValue(context, np.zeros(6))
    rest = sam.plant.CalcPotentialEnergy(sam.plant.GetMyContextFromRoot(context))
    set_joint_angles(sam, context, joint1_xy=np.radians([10, -5]),
                     joint2_rpy=np.radians([8, 12, 5]), joint1_rates=[0.1, 0.05],
                     joint2_rates=[0.1, -0.2, 0.3], hook_spin_rate=0.2)
    plant_context = sam.plant.GetMyContextFromRoot(context)

    def energy():
        return (sam.plant.CalcKineticEnergy(plant_context)
                + sam.plant.CalcPotentialEnergy(plant_context))

    e0 = energy()
    simulator = accurate_simulator(diagram, context)
    drift = 0.0
    for t in np.linspace(0.0, 60.0, 61)[1:]:
        simulator.AdvanceTo(t)
        drift = max(drift, abs(energy() - e0))
    assert drift / (e0 - rest) < 1e-6


def test_sam_point_mass_modes_equal_formula():
    params = point_mass_parameters()
    frequencies = oscillation_frequencies_hz(linearize_sam(params).A)
    formula = mode_frequencies_hz(params.m1, params.m2, params.l1, params.l2, params.g)
    # Two horizontal directions, each with the slow and the fast mode (equal pairs merge).
    np.testing.assert_allclose(frequencies, formula, rtol=1e-6)


def test_sam_with_platform_inertia_has_the_planar_models_frequencies():
    params = SamParameters(joint1_damping=0.0, joint2_damping=0.0, hook_spin_damping=0.0,
                           hook_axial_inertia=1e-7)
    three_d = oscillation_frequencies_hz(linearize_sam(params).A)
    planar = oscillation_frequencies_hz(
        linearize_planar(params, platform_inertia=params.platform_inertia_yy).A)
    np.testing.assert_allclose(three_d, planar, rtol=1e-6)
    # ... and the box's inertia lowers the fast mode below the point-mass formula.
    assert three_d[1] < mode_frequencies_hz(params.m1, params.m2, params.l1, params.l2)[1]


def test_sam_moving_in_a_plane_agrees_with_the_planar_plant():
    """Deflections about W's y axis keep the 3-D plant in the x-z plane. Planar q1 = -joint1_y,
    q2 = -joint2_pitch (a positive planar angle is a rotation about -y); the planar force F is
    the force along Bx and the planar torque T is -T_y."""
    # The planar model has a point-mass hook: give the 3-D hook (almost) no inertia.
    params = SamParameters(joint1_damping=0.7, joint2_damping=0.4, hook_spin_damping=0.0,
                           hook_axial_inertia=1e-4)
    force, torque_y = 3.0, -2.0
    duration = 10.0

    builder = DiagramBuilder()
    sam = make_sam_plant(params)
    plant3d = builder.AddSystem(sam.diagram)
    wrench = builder.AddSystem(ConstantVectorSource([force, 0, 0, 0, torque_y, 0]))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    builder.Connect(wrench.get_output_port(), plant3d.GetInputPort("propeller_wrench_B"))
    builder.Connect(zero.get_output_port(), plant3d.GetInputPort("disturbance_wrench_B"))
    log3d = LogVectorOutput(plant3d.GetOutputPort("state"), builder, 0.05)
    planar = builder.AddSystem(PlanarSamPlant(
        planar_parameter_vector(params, platform_inertia=params.platform_inertia_yy)))
    planar_wrench = builder.AddSystem(ConstantVectorSource([force, -torque_y]))
    builder.Connect(planar_wrench.get_output_port(), planar.GetInputPort("propeller_wrench"))
    log2d = LogVectorOutput(planar.GetOutputPort("state"), builder, 0.05)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    q1, q2 = np.radians(12.0), np.radians(-20.0)
    set_joint_angles(sam, context, joint1_xy=(0.0, -q1), joint2_rpy=(0.0, -q2, 0.0))
    planar.GetMyMutableContextFromRoot(context).SetContinuousState([q1, q2, 0.0, 0.0])
    accurate_simulator(diagram, context, accuracy=1e-10).AdvanceTo(duration)
    x3 = log3d.FindLog(context).data()
    x2 = log2d.FindLog(context).data()
    # Two independent integrations of two independent models: over 10 s they agree to
    # 2e-5 rad and 1e-4 rad/s (rates up to 1.4 rad/s), the integrators' error at this
    # accuracy; the models' derivatives agree to 1e-6 (see the next test).
    np.testing.assert_allclose(-x3[1], x2[0], atol=2e-5)  # q1
    np.testing.assert_allclose(-x3[4], x2[1], atol=2e-5)  # q2
    np.testing.assert_allclose(-x3[7], x2[2], atol=1e-4)  # dq1
    np.testing.assert_allclose(-x3[10], x2[3], atol=1e-4)  # dq2
    # Out-of-plane states stay at zero.
    for i in (0, 2, 3, 5, 6, 8, 9, 11):
        assert np.max(np.abs(x3[i])) < 1e-9
    # The motion was not trivial.
    assert np.ptp(x2[0]) > 0.1


def test_sam_in_plane_derivatives_equal_the_planar_plant(rng):
    """At random in-plane states and inputs, the 3-D plant's accelerations are the planar
    plant's (hook inertia 1e-4 kg m^2 against the planar point mass: ~1e-8 relative)."""
    params = SamParameters(joint1_damping=0.7, joint2_damping=0.4, hook_spin_damping=0.0,
                           hook_axial_inertia=1e-4)
    sam = make_sam_plant(params)
    context = sam.diagram.CreateDefaultContext()
    planar = PlanarSamPlant(planar_parameter_vector(params,
                                                    platform_inertia=params.platform_inertia_yy))
    planar_context = planar.CreateDefaultContext()
    for _ in range(20):
        q1, q2 = rng.uniform(-0.8, 0.8, 2)
        dq1, dq2 = rng.uniform(-1.0, 1.0, 2)
        force, torque = rng.uniform(-50.0, 50.0, 2)
        set_joint_angles(sam, context, joint1_xy=(0.0, -q1), joint2_rpy=(0.0, -q2, 0.0),
                         joint1_rates=(0.0, -dq1), joint2_rates=(0.0, -dq2, 0.0))
        sam.diagram.GetInputPort("propeller_wrench_B").FixValue(
            context, [force, 0, 0, 0, -torque, 0])
        sam.diagram.GetInputPort("disturbance_wrench_B").FixValue(context, np.zeros(6))
        planar_context.SetContinuousState([q1, q2, dq1, dq2])
        planar.get_input_port(0).FixValue(planar_context, [force, torque])
        three_d = sam.diagram.EvalTimeDerivatives(context).CopyToVector()
        two_d = planar.EvalTimeDerivatives(planar_context).CopyToVector()
        np.testing.assert_allclose([-three_d[7], -three_d[10]], two_d[2:], rtol=1e-6,
                                   atol=1e-9)
        assert abs(three_d[6]) < 1e-9 and abs(three_d[9]) < 1e-9


def test_planar_closed_loop_linearises_to_a_minus_bkc():
    """Planar plant + continuous filter + planar IMU-only law, linearised by Drake as one
    closed loop, equals A - B K C of the open-loop model: the law is SPEC's U = -K Y."""
    from pydrake.systems.primitives import Linearize

    from drake_systems.controllers import DampingGains, PlanarDampingController
    from drake_systems.low_pass_filter import ContinuousLowPassFilter

    params = SamParameters()
    model = linearize_planar(params, platform_inertia=0.0)
    gains = DampingGains(Kv=54.0, Kw=73.0, l1=params.l1, l2=params.l2)
    builder = DiagramBuilder()
    plant = builder.AddSystem(PlanarSamPlant(planar_parameter_vector(params, 0.0)))
    lpf = builder.AddSystem(ContinuousLowPassFilter(1, model.tau))
    law = builder.AddSystem(PlanarDampingController(gains))
    builder.Connect(plant.GetOutputPort("w_WB"), lpf.get_input_port())
    builder.Connect(plant.GetOutputPort("w_WB"), law.GetInputPort("w_WB"))
    builder.Connect(lpf.get_output_port(), law.GetInputPort("w_lp"))
    builder.Connect(law.GetOutputPort("propeller_wrench"), plant.GetInputPort("propeller_wrench"))
    diagram = builder.Build()
    linear = Linearize(diagram, diagram.CreateDefaultContext())
    S = np.array([[1, 0, 0, 0, 0], [0, 0, 1, 0, 0], [1, 1, 0, 0, 0], [0, 0, 1, 1, 0],
                  [0, 0, 0, 0, 1]], dtype=float)
    closed = S @ linear.A() @ np.linalg.inv(S)
    K = np.diag([gains.Kv, gains.Kw])
    np.testing.assert_allclose(closed, model.A - model.B @ K @ model.C, rtol=1e-10, atol=1e-10)
    assert np.all(np.linalg.eigvals(closed).real < 0)
