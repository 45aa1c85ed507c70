"""Spherical double pendulum of the SAM on Drake's MultibodyPlant (continuous, time_step = 0).

The chain of bodies and joints, from the world to the platform:

    world W --(joint1: UniversalJoint at the suspension point S)--> chain (massless)
          --(hook_spin: RevoluteJoint about the chain axis, at the hook H)--> hook (mass m1)
          --(joint2: BallRpyJoint at the hook)--> platform B (mass m2, box inertia)

Why these joints:
- joint1 is a universal joint (two swing angles of the chain about the suspension point's x
  and y axes). A third, twisting rotation of the chain is kinematically the same motion as
  the hook spinning about the chain axis, so it is not repeated here.
- hook_spin is a revolute joint about the chain axis (H's z axis): the hook turns freely
  about its own vertical axis and the chain twists (SPEC section 1). The hook is the mass m1
  at H with a small axial inertia (`hook_axial_inertia`; a thin disc, so its transverse
  inertia is half of it) so that this degree of freedom has inertia of its own.
- joint2 is a ball joint (three rotations, as roll-pitch-yaw angles of B's top frame in H):
  the platform swings in both directions below the hook and turns about link 2 (yaw).
  The roll-pitch-yaw chart is singular only at a pitch of +-90 deg, far from any swing of
  interest (a 45 deg tilt of link 2 bounds |pitch| by 45 deg).
All joints carry viscous damping (`joint1_damping`, `hook_spin_damping`, `joint2_damping`).

Frames (Drake's monogram notation): W is the inertial frame, z up, origin at the suspension
point S. H is the hook frame at the second joint with z along link 1 pointing up (towards S).
B is the platform frame at the platform CoM with z along link 2 pointing up (towards H); the
joint's frame on the platform is at p_BoJ_B = [0, 0, l2].

The platform's propeller wrench and the disturbance wrench are both given in B, at Bo, as
[f_B (N, 3); tau_B (N m, 3)] = [F; T] (force first, unlike Drake's SpatialForce). They are
summed and turned into a world-frame spatial force on the platform by Drake's Propeller
system with a unit basis of six "axes" (three pure forces along Bx, By, Bz, three pure
moments about them): exact, and scalar-convertible, so Linearize sees the whole plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform, RigidTransform_, RotationMatrix
from pydrake.multibody.math import SpatialVelocity_
from pydrake.multibody.plant import MultibodyPlant, Propeller, PropellerInfo
from pydrake.multibody.tree import (
    BallRpyJoint,
    FixedOffsetFrame,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
    UniversalJoint,
)
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import Adder
from pydrake.systems.scalar_conversion import TemplateSystem
from pydrake.systems.sensors import Gyroscope

from drake_systems.parameters import SamParameters

# Order of the generalised positions (and, with a "d" prefix, velocities) of the 3-D plant.
POSITION_NAMES = ("joint1_x", "joint1_y", "hook_spin", "joint2_roll", "joint2_pitch",
                  "joint2_yaw")
VELOCITY_NAMES = tuple("d" + name for name in POSITION_NAMES)
STATE_NAMES = POSITION_NAMES + VELOCITY_NAMES
WRENCH_NAMES = ("F_x", "F_y", "F_z", "T_x", "T_y", "T_z")
POSE_NAMES = ("qw", "qx", "qy", "qz", "x", "y", "z")
SPATIAL_VELOCITY_NAMES = ("wx", "wy", "wz", "vx", "vy", "vz")


def add_sam_multibody_plant(params: SamParameters,
                            plant: MultibodyPlant | None = None) -> MultibodyPlant:
    """A finalised continuous MultibodyPlant of the SAM (see the module docstring).

    Given a plant registered with a SceneGraph (AddMultibodyPlantSceneGraph), the bodies are
    added to it with visual geometry (chain, hook, link 2, platform box) for visualisation.
    """
    params.validate()
    plant = MultibodyPlant(0.0) if plant is None else plant
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -params.g])
    chain = plant.AddRigidBody("chain", SpatialInertia.Zero())
    hook_inertia, platform_inertia = hook_and_platform_inertias(params)
    hook = plant.AddRigidBody("hook", hook_inertia)
    platform = plant.AddRigidBody("platform", platform_inertia)
    plant.AddJoint(UniversalJoint("joint1", plant.world_frame(), chain.body_frame(),
                                  params.joint1_damping))
    chain_end = plant.AddFrame(
        FixedOffsetFrame("chain_end", chain.body_frame(), RigidTransform([0, 0, -params.l1])))
    return finish_sam_multibody_plant(plant, params, chain, chain_end, hook, platform)


def hook_and_platform_inertias(params: SamParameters) -> tuple[SpatialInertia, SpatialInertia]:
    """The hook (mass m1 at its origin, a thin disc of axial inertia hook_axial_inertia) and
    the platform (mass m2, a solid box about its centre of mass)."""
    axial = params.hook_axial_inertia / params.m1
    size = params.platform
    return (SpatialInertia(params.m1, np.zeros(3), UnitInertia(0.5 * axial, 0.5 * axial, axial)),
            SpatialInertia.SolidBoxWithMass(params.m2, size.size_x, size.size_y, size.size_z))


def finish_sam_multibody_plant(plant: MultibodyPlant, params: SamParameters, chain, hook_frame,
                               hook, platform) -> MultibodyPlant:
    """What every SAM plant has below the chain: the hook spin about the chain axis at
    `hook_frame`, joint 2 to the platform's top (l2 above its centre of mass), visual geometry
    when a SceneGraph is registered; then Finalize."""
    plant.AddJoint(RevoluteJoint("hook_spin", hook_frame, hook.body_frame(), [0.0, 0.0, 1.0],
                                 params.hook_spin_damping))
    platform_top = plant.AddFrame(
        FixedOffsetFrame("platform_top", platform.body_frame(), RigidTransform([0, 0, params.l2])))
    plant.AddJoint(BallRpyJoint("joint2", hook.body_frame(), platform_top,
                                params.joint2_damping))
    if plant.geometry_source_is_registered():
        _add_visual_geometry(plant, params, chain, hook, platform)
    plant.Finalize()
    return plant


def _add_visual_geometry(plant, params, chain, hook, platform) -> None:
    from pydrake.geometry import Box, Cylinder, Sphere

    steel, orange, blue = [0.3, 0.3, 0.3, 1.0], [0.95, 0.55, 0.1, 1.0], [0.2, 0.4, 0.8, 0.9]
    plant.RegisterVisualGeometry(chain, RigidTransform([0, 0, -params.l1 / 2]),
                                 Cylinder(0.02, params.l1), "chain", steel)
    plant.RegisterVisualGeometry(hook, RigidTransform(), Sphere(0.12), "hook", orange)
    plant.RegisterVisualGeometry(platform, RigidTransform([0, 0, params.l2 / 2]),
                                 Cylinder(0.015, params.l2), "link2", steel)
    size = params.platform
    plant.RegisterVisualGeometry(platform, RigidTransform(),
                                 Box(max(size.size_x, 0.05), max(size.size_y, 0.05),
                                     max(size.size_z, 0.05)), "platform", blue)


def _wrench_basis(body_index) -> list[PropellerInfo]:
    """Six unit 'propellers' at Bo: forces along Bx, By, Bz, then moments about them."""
    axes = (RotationMatrix.MakeYRotation(np.pi / 2),  # P's z along Bx
            RotationMatrix.MakeXRotation(-np.pi / 2),  # P's z along By
            RotationMatrix())  # P's z along Bz
    forces = [PropellerInfo(body_index, RigidTransform(R), 1.0, 0.0) for R in axes]
    moments = [PropellerInfo(body_index, RigidTransform(R), 0.0, 1.0) for R in axes]
    return forces + moments


@TemplateSystem.define("PlatformKinematics_")
def PlatformKinematics_(T):

    class Impl(LeafSystem_[T]):
        """Picks the platform's pose and spatial velocity out of the plant's body outputs.

        Input ports: ``body_poses`` and ``body_spatial_velocities`` (the MultibodyPlant's).
        Output ports:
          - ``platform_pose`` [qw, qx, qy, qz (quaternion of R_WB), x, y, z (p_WBo_W, m)] (7)
          - ``platform_spatial_velocity`` V_WB_W = [w_WB_W (rad/s, 3); v_WBo_W (m/s, 3)] (6)
          - ``v_WBo_B`` the platform CoM velocity expressed in B [m/s] (3)
        """

        def _construct(self, body_index: int = 0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._body_index = int(body_index)
            self.poses_port = self.DeclareAbstractInputPort(
                "body_poses", Value[list[RigidTransform_[T]]]())
            self.velocities_port = self.DeclareAbstractInputPort(
                "body_spatial_velocities", Value[list[SpatialVelocity_[T]]]())
            inputs = {self.all_input_ports_ticket()}
            self.pose_port = self.DeclareVectorOutputPort(
                "platform_pose", 7, self._calc_pose, prerequisites_of_calc=inputs)
            self.velocity_port = self.DeclareVectorOutputPort(
                "platform_spatial_velocity", 6, self._calc_velocity, prerequisites_of_calc=inputs)
            self.v_B_port = self.DeclareVectorOutputPort(
                "v_WBo_B", 3, self._calc_v_B, prerequisites_of_calc=inputs)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._body_index, converter=converter)

        def _X_WB(self, context):
            return self.poses_port.Eval(context)[self._body_index]

        def _V_WB(self, context):
            return self.velocities_port.Eval(context)[self._body_index]

        def _calc_pose(self, context, output):
            X_WB = self._X_WB(context)
            q = X_WB.rotation().ToQuaternion()
            output.SetFromVector(np.concatenate([[q.w(), q.x(), q.y(), q.z()],
                                                 X_WB.translation()]))

        def _calc_velocity(self, context, output):
            output.SetFromVector(self._V_WB(context).get_coeffs())

        def _calc_v_B(self, context, output):
            R_BW = self._X_WB(context).rotation().inverse()
            output.SetFromVector(R_BW.multiply(self._V_WB(context).translational()))

    return Impl


PlatformKinematics = PlatformKinematics_[None]


def add_platform_wrench_inputs(builder: DiagramBuilder, plant: MultibodyPlant,
                               names: tuple[str, ...]) -> Propeller:
    """Exported wrench inputs `names` (each [F; T] in B at Bo, 6), summed and turned into the
    platform's world-frame spatial force by Propeller (module docstring). Returns the
    Propeller; its spatial_forces output is the caller's to connect."""
    platform = plant.GetBodyByName("platform")
    adder = builder.AddNamedSystem("wrench_sum", Adder(len(names), 6))
    propellers = builder.AddNamedSystem("wrench_to_spatial_force",
                                        Propeller(_wrench_basis(platform.index())))
    builder.Connect(adder.get_output_port(), propellers.get_command_input_port())
    builder.Connect(plant.get_body_poses_output_port(), propellers.get_body_poses_input_port())
    for i, name in enumerate(names):
        builder.ExportInput(adder.get_input_port(i), name)
    return propellers


def export_platform_outputs(builder: DiagramBuilder, plant: MultibodyPlant) -> None:
    """The plant's exported outputs (see make_sam_plant): state, gyro, platform kinematics,
    body poses and velocities."""
    platform = plant.GetBodyByName("platform")
    gyro = builder.AddNamedSystem("gyroscope", Gyroscope(platform, RigidTransform()))
    builder.Connect(plant.get_body_poses_output_port(), gyro.get_body_poses_input_port())
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    gyro.get_body_velocities_input_port())
    kinematics = builder.AddNamedSystem("platform_kinematics",
                                        PlatformKinematics(int(platform.index())))
    builder.Connect(plant.get_body_poses_output_port(), kinematics.poses_port)
    builder.Connect(plant.get_body_spatial_velocities_output_port(), kinematics.velocities_port)
    builder.ExportOutput(plant.get_state_output_port(), "state")
    builder.ExportOutput(gyro.get_measurement_output_port(), "w_WB_B")
    builder.ExportOutput(kinematics.pose_port, "platform_pose")
    builder.ExportOutput(kinematics.velocity_port, "platform_spatial_velocity")
    builder.ExportOutput(kinematics.v_B_port, "v_WBo_B")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_body_spatial_velocities_output_port(),
                         "body_spatial_velocities")


@dataclass
class SamPlant:
    """The 3-D plant diagram and handles into it."""

    diagram: Diagram
    plant: MultibodyPlant
    params: SamParameters

    def get_mutable_plant_context(self, root_context):
        return self.plant.GetMyMutableContextFromRoot(root_context)


def make_sam_plant(params: SamParameters | None = None, crane_inputs: bool = False) -> SamPlant:
    """The 3-D SAM plant as a Diagram (all of it scalar-convertible).

    With ``crane_inputs=True``: the plant of drake_systems/crane_plant.py instead, with a
    moving suspension point (input ``a_WS_W``), a winch (``winch`` = [l1, l1_dot], a
    prismatic ``chain_length`` joint) and the arm's wrench (``arm_wrench_B``) as inputs.

    Input ports (both in the platform frame B, at Bo, [F (N, 3); T (N m, 3)]):
      - ``propeller_wrench_B`` (6)
      - ``disturbance_wrench_B`` (6): the arm's reaction, a push, wind
    Output ports:
      - ``state`` MultibodyPlant state [q (6); v (6)], see STATE_NAMES [rad, rad/s]
      - ``w_WB_B`` platform angular velocity in B (what a perfect gyro measures) [rad/s] (3)
      - ``platform_pose`` [quaternion wxyz of R_WB; p_WBo_W (m)] (7)
      - ``platform_spatial_velocity`` [w_WB_W (rad/s); v_WBo_W (m/s)] (6)
      - ``v_WBo_B`` platform CoM velocity in B [m/s] (3)
      - ``body_poses``, ``body_spatial_velocities``: the MultibodyPlant's, for visualisers
    """
    params = (params or SamParameters()).validate()
    if crane_inputs:
        from drake_systems.crane_plant import make_crane_sam_plant
        return make_crane_sam_plant(params)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("multibody_plant", add_sam_multibody_plant(params))
    propellers = add_platform_wrench_inputs(builder, plant, ("propeller_wrench_B",
                                                             "disturbance_wrench_B"))
    builder.Connect(propellers.get_spatial_forces_output_port(),
                    plant.get_applied_spatial_force_input_port())
    export_platform_outputs(builder, plant)
    diagram = builder.Build()
    diagram.set_name("sam_plant")
    return SamPlant(diagram=diagram, plant=plant, params=params)


def set_joint_angles(sam: SamPlant, root_context, *, joint1_xy=(0.0, 0.0), joint2_rpy=(0.0, 0.0,
                     0.0), hook_spin: float = 0.0, joint1_rates=(0.0, 0.0),
                     joint2_rates=(0.0, 0.0, 0.0), hook_spin_rate: float = 0.0) -> None:
    """Set the plant's joint angles [rad] and rates [rad/s] in a root context (any root
    context that contains the plant)."""
    if sam.plant.HasJointNamed("chain_length"):  # a plant with crane inputs
        from drake_systems.crane_plant import set_crane_joint_angles
        set_crane_joint_angles(sam, root_context, joint1_xy=joint1_xy, joint2_rpy=joint2_rpy,
                               hook_spin=hook_spin, joint1_rates=joint1_rates,
                               joint2_rates=joint2_rates, hook_spin_rate=hook_spin_rate)
        return
    context = sam.get_mutable_plant_context(root_context)
    q = np.array([*joint1_xy, hook_spin, *joint2_rpy], dtype=float)
    v = np.array([*joint1_rates, hook_spin_rate, *joint2_rates], dtype=float)
    sam.plant.SetPositions(context, q)
    sam.plant.SetVelocities(context, v)


def sam_energy(sam: SamPlant, root_context) -> float:
    """Kinetic plus potential energy of the 3-D plant [J]."""
    context = sam.plant.GetMyContextFromRoot(root_context)
    return sam.plant.CalcKineticEnergy(context) + sam.plant.CalcPotentialEnergy(context)
