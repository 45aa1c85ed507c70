"""The 3-D SAM plant with crane inputs: a moving suspension point, a winch, the arm's wrench.

`make_sam_plant(params, crane_inputs=True)` builds it (the default plant of
drake_systems/sam_plant.py is unchanged). Differences from the default plant:

- Moving suspension point. The plant's world frame W' has its origin at the suspension
  point S and translates with it (axes parallel to the inertial W, no rotation). In W' each
  body i feels, besides gravity, the uniform inertial force -m_i a_WS_W at its centre of
  mass, with a_WS_W the suspension point's acceleration (input port ``a_WS_W``); this is
  exact for a translating frame, and leaves orientations and angular velocities (what the
  IMU measures) those of the inertial frame. Positions (``platform_pose``, ``body_poses``)
  are relative to S: add the crane's p_WS_W for world positions.
- Winch. Link 1 has a prismatic joint ``chain_length`` along the chain (coordinate s, the
  distance from S to the hook, s grows as the chain is paid out), below the universal joint
  and above the hook's spin joint. The chain is an axially stiff spring-damper whose length
  under the static load is the winch's l1(t) (input port ``winch`` = [l1, l1_dot]):

      f_s = k (l1 - s) + c (l1_dot - ds/dt) - (m1 + m2) g

  (generalised force on s, positive paying out; the last term carries the static load, so a
  chain hanging at rest has s = l1 exactly). k gives the chain's axial mode
  `chain_axial_frequency_hz` with the masses m1 + m2 below it, c its damping ratio
  `chain_axial_damping_ratio`; both far above the swing modes, so s follows l1(t) and the
  pendulum sees a time-varying length.
- Arm. Input port ``arm_wrench_B`` (6, [F (N); T (N m)] in B at Bo) is added to the
  propeller and disturbance wrenches.

Positions and velocities: see `crane_state_names` (joint1_x, joint1_y, chain_length, ...).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    ExternallyAppliedSpatialForce,
    ExternallyAppliedSpatialForceMultiplexer,
    MultibodyPlant,
)
from pydrake.multibody.tree import (
    PrismaticJoint,
    PrismaticSpring,
    SpatialInertia,
    UniversalJoint,
)
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from drake_systems.parameters import SamParameters
from drake_systems.sam_plant import (
    SamPlant,
    add_platform_wrench_inputs,
    export_platform_outputs,
    finish_sam_multibody_plant,
    hook_and_platform_inertias,
)
from drake_systems.validation import check_positive, check_range

CHAIN_AXIAL_FREQUENCY_HZ = 20.0  # [Hz] axial mode of the chain with the hook and platform
CHAIN_AXIAL_DAMPING_RATIO = 0.7  # [1]


def add_crane_multibody_plant(params: SamParameters, stiffness: float = 0.0,
                              damping: float = 0.0,
                              plant: MultibodyPlant | None = None) -> MultibodyPlant:
    """The finalised MultibodyPlant with the chain_length prismatic joint (module docstring):
    the chain's axial stiffness k (a PrismaticSpring about s = 0) and damping c (the joint's)
    are in the plant; the winch's share of the chain force is an input (WinchChainForce).
    Given a plant registered with a SceneGraph, the bodies get visual geometry as in
    drake_systems.sam_plant.add_sam_multibody_plant."""
    params.validate()
    plant = MultibodyPlant(0.0) if plant is None else plant
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -params.g])
    chain = plant.AddRigidBody("chain", SpatialInertia.Zero())
    chain_end = plant.AddRigidBody("chain_end", SpatialInertia.Zero())
    hook_inertia, platform_inertia = hook_and_platform_inertias(params)
    hook = plant.AddRigidBody("hook", hook_inertia)
    platform = plant.AddRigidBody("platform", platform_inertia)
    plant.AddJoint(UniversalJoint("joint1", plant.world_frame(), chain.body_frame(),
                                  params.joint1_damping))
    length = plant.AddJoint(PrismaticJoint("chain_length", chain.body_frame(),
                                           chain_end.body_frame(), [0.0, 0.0, -1.0],
                                           damping=damping))
    length.set_default_translation(params.l1)
    if stiffness > 0.0:
        plant.AddForceElement(PrismaticSpring(length, 0.0, stiffness))
    return finish_sam_multibody_plant(plant, params, chain, chain_end.body_frame(), hook,
                                      platform)


def crane_state_names(plant: MultibodyPlant) -> tuple[str, ...]:
    """Names of the plant's positions then velocities ("d" prefix), in state order."""
    names = [""] * plant.num_positions()
    suffixes = {"joint1": ("x", "y"), "joint2": ("roll", "pitch", "yaw")}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        for k in range(joint.num_positions()):
            suffix = suffixes.get(joint.name())
            names[joint.position_start() + k] = (f"{joint.name()}_{suffix[k]}" if suffix
                                                  else joint.name())
    return tuple(names) + tuple("d" + name for name in names)


class SuspensionInertialForce(LeafSystem):
    """The inertial force -m_i a_WS_W on each body of a frame translating with S.

    Input port: ``a_WS_W`` suspension point acceleration in W [m/s2] (3).
    Output port: ``spatial_forces`` list of ExternallyAppliedSpatialForce at the bodies'
    centres of mass (the hook's and the platform's body origins).
    """

    def __init__(self, bodies: list[tuple[int, float]]):
        super().__init__()
        self._bodies = [(index, float(mass)) for index, mass in bodies]
        self.acceleration_input = self.DeclareVectorInputPort("a_WS_W", 3)
        self.forces_output = self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: Value[list[ExternallyAppliedSpatialForce]](),
            self._calc_forces, prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc_forces(self, context, output):
        a = self.acceleration_input.Eval(context)
        forces = []
        for index, mass in self._bodies:
            force = ExternallyAppliedSpatialForce()
            force.body_index = index
            force.p_BoBq_B = np.zeros(3)
            force.F_Bq_W = SpatialForce(np.zeros(3), -mass * a)
            forces.append(force)
        output.set_value(forces)


class WinchChainForce(LeafSystem):
    """The winch's share of the elastic chain's generalised force on the chain_length
    coordinate s:

        f_s = k (l1 - s) + c (l1_dot - ds/dt) - preload
            = [k l1 + c l1_dot - preload]  -  k s  -  c ds/dt

    The bracket depends on the winch only: this system computes it, so it is evaluated once
    per winch sample, not at every derivative evaluation. The -k s and -c ds/dt parts are
    Drake's (C++) PrismaticSpring and the prismatic joint's damping.

    Input port: ``winch`` [l1 (m), l1_dot (m/s)] (2).
    Output port: ``generalized_force`` (nv): the bracket [N] at the chain_length velocity,
    zero elsewhere.
    Numeric parameters: [k (N/m), c (N s/m), preload (N)].
    """

    def __init__(self, plant: MultibodyPlant, stiffness: float, damping: float,
                 preload: float):
        super().__init__()
        joint = plant.GetJointByName("chain_length")
        self._nv = plant.num_velocities()
        self._v_slot = joint.velocity_start()
        self.DeclareNumericParameter(BasicVector([stiffness, damping, preload]))
        self.winch_input = self.DeclareVectorInputPort("winch", 2)
        self.force_output = self.DeclareVectorOutputPort(
            "generalized_force", self._nv, self._calc_force,
            prerequisites_of_calc={self.all_input_ports_ticket(),
                                   self.all_parameters_ticket()})

    def _calc_force(self, context, output):
        k, c, preload = context.get_numeric_parameter(0).value()
        l1, l1_dot = self.winch_input.Eval(context)
        force = np.zeros(self._nv)
        force[self._v_slot] = k * l1 + c * l1_dot - preload
        output.SetFromVector(force)


class ChainForceOnCrane(LeafSystem):
    """The force of the chain on the crane tip S, in W: its tension along the chain, from S
    towards the hook,

        f_S_W = T u_W,   T = preload - k (l1 - s) - c (l1_dot - ds/dt),   u_W = R_WC [0, 0, -1]

    (T = (m1 + m2) g for a chain hanging at rest; C is the chain body's frame).

    Input ports: ``state`` the MultibodyPlant state (nq + nv); ``winch`` [l1 (m), l1_dot
    (m/s)] (2). Output port: ``f_S_W`` [N] (3).
    """

    def __init__(self, plant: MultibodyPlant, stiffness: float, damping: float,
                 preload: float):
        super().__init__()
        joint1 = plant.GetJointByName("joint1")
        length = plant.GetJointByName("chain_length")
        self._angles = joint1.position_start()
        self._s = length.position_start()
        self._ds = plant.num_positions() + length.velocity_start()
        self._constants = (float(stiffness), float(damping), float(preload))
        self.state_input = self.DeclareVectorInputPort(
            "state", plant.num_positions() + plant.num_velocities())
        self.winch_input = self.DeclareVectorInputPort("winch", 2)
        self.force_output = self.DeclareVectorOutputPort(
            "f_S_W", 3, self._calc_force, prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc_force(self, context, output):
        k, c, preload = self._constants
        x = self.state_input.Eval(context)
        l1, l1_dot = self.winch_input.Eval(context)
        tension = preload - k * (l1 - x[self._s]) - c * (l1_dot - x[self._ds])
        # joint1: R_WC = Rx(a) Ry(b), so R_WC [0, 0, -1] = -(third column).
        a, b = x[self._angles], x[self._angles + 1]
        u = -np.array([math.sin(b), -math.sin(a) * math.cos(b), math.cos(a) * math.cos(b)])
        output.SetFromVector(tension * u)


def chain_spring_constants(params: SamParameters,
                           frequency_hz: float = CHAIN_AXIAL_FREQUENCY_HZ,
                           damping_ratio: float = CHAIN_AXIAL_DAMPING_RATIO):
    """(k [N/m], c [N s/m], preload [N]) of the chain for its axial mode (module docstring)."""
    check_positive("chain_axial_frequency_hz", frequency_hz)
    check_range("chain_axial_damping_ratio", damping_ratio, 0.0, 2.0)
    mass = params.m1 + params.m2
    omega = 2.0 * math.pi * frequency_hz
    return mass * omega**2, 2.0 * damping_ratio * mass * omega, mass * params.g


def make_crane_sam_plant(params: SamParameters,
                         chain_axial_frequency_hz: float = CHAIN_AXIAL_FREQUENCY_HZ,
                         chain_axial_damping_ratio: float = CHAIN_AXIAL_DAMPING_RATIO):
    """The plant diagram with crane inputs (module docstring); returns a SamPlant.

    Input ports: ``propeller_wrench_B`` (6), ``disturbance_wrench_B`` (6), ``arm_wrench_B``
    (6), all [F (N); T (N m)] in B at Bo; ``a_WS_W`` suspension point acceleration [m/s2]
    (3); ``winch`` [l1 (m); l1_dot (m/s)] (2).
    Output ports: those of the default plant, with the longer state (crane_state_names)
    and positions relative to S; and ``f_S_W`` the chain's force on the crane tip [N] (3).
    """

    params = params.validate()
    builder = DiagramBuilder()
    k, c, preload = chain_spring_constants(params, chain_axial_frequency_hz,
                                           chain_axial_damping_ratio)
    plant = builder.AddNamedSystem("multibody_plant", add_crane_multibody_plant(params, k, c))
    platform = plant.GetBodyByName("platform")
    hook = plant.GetBodyByName("hook")
    propellers = add_platform_wrench_inputs(
        builder, plant, ("propeller_wrench_B", "disturbance_wrench_B", "arm_wrench_B"))
    inertial = builder.AddNamedSystem("suspension_inertial_force", SuspensionInertialForce(
        [(hook.index(), params.m1), (platform.index(), params.m2)]))
    forces = builder.AddNamedSystem("spatial_force_sum",
                                    ExternallyAppliedSpatialForceMultiplexer(2))
    builder.Connect(propellers.get_spatial_forces_output_port(), forces.get_input_port(0))
    builder.Connect(inertial.forces_output, forces.get_input_port(1))
    builder.Connect(forces.get_output_port(), plant.get_applied_spatial_force_input_port())
    chain = builder.AddNamedSystem("elastic_chain", WinchChainForce(plant, k, c, preload))
    builder.Connect(chain.force_output, plant.get_applied_generalized_force_input_port())
    on_crane = builder.AddNamedSystem("chain_force_on_crane",
                                      ChainForceOnCrane(plant, k, c, preload))
    builder.Connect(plant.get_state_output_port(), on_crane.state_input)
    builder.ExportInput(inertial.acceleration_input, "a_WS_W")
    builder.ExportInput(chain.winch_input, "winch")
    builder.ConnectToSame(chain.winch_input, on_crane.winch_input)
    export_platform_outputs(builder, plant)
    builder.ExportOutput(on_crane.force_output, "f_S_W")
    diagram = builder.Build()
    diagram.set_name("sam_crane_plant")
    return SamPlant(diagram=diagram, plant=plant, params=params)


def set_crane_joint_angles(sam, root_context, *, joint1_xy=(0.0, 0.0),
                           joint2_rpy=(0.0, 0.0, 0.0), hook_spin: float = 0.0,
                           joint1_rates=(0.0, 0.0), joint2_rates=(0.0, 0.0, 0.0),
                           hook_spin_rate: float = 0.0, chain_length: float | None = None,
                           chain_length_rate: float = 0.0) -> None:
    """Joint angles [rad], rates [rad/s] and chain length [m] (default: params.l1, the
    static length) into a root context of a plant with crane inputs."""
    plant = sam.plant
    context = plant.GetMyMutableContextFromRoot(root_context)
    joint1 = plant.GetJointByName("joint1")
    joint1.set_angles(context, np.asarray(joint1_xy, dtype=float))
    joint1.set_angular_rates(context, np.asarray(joint1_rates, dtype=float))
    length = plant.GetJointByName("chain_length")
    length.set_translation(context, sam.params.l1 if chain_length is None else chain_length)
    length.set_translation_rate(context, chain_length_rate)
    spin = plant.GetJointByName("hook_spin")
    spin.set_angle(context, hook_spin)
    spin.set_angular_rate(context, hook_spin_rate)
    joint2 = plant.GetJointByName("joint2")
    joint2.set_angles(context, np.asarray(joint2_rpy, dtype=float))
    joint2.set_angular_velocity(context, np.asarray(joint2_rates, dtype=float))
