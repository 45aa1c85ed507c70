"""The closed loop: 3-D SAM plant, IMU, low-pass filter, damping controller, disturbance.

    push ---------------------------------------------> disturbance_wrench_B
                                                                 |
    +--> imu --w_WB_B--> low_pass_filter --w_lp_B--+            v
    |     |                                         +--> controller --> plant --+
    |     +-------------------q_WB, w_WB_B----------+                           |
    +-----------------------------------------------(w_WB_B, platform_pose)-----+

`build_closed_loop(config)` assembles it from a ClosedLoopConfig with named subsystems
("plant", "imu", "low_pass_filter", "controller", "push") and loggers for the plant state,
the IMU output, the filter state, the wrench, the platform pose and spatial velocity.
`simulate(closed_loop)` runs it, watching for non-finite values.

Loggers sample at the IMU period by default. A logger's sample at t_k is taken before the
sampled systems' updates of that instant (Drake publishes at the end of a step, updates at
the start of the next), so a held signal logged at t_k is the value held over
[t_{k-1}, t_k): for the wrench, the one that acted during that period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    TrajectorySource,
    VectorLogSink,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial

from diagrams.config import ClosedLoopConfig
from diagrams.crane_arm import add_crane_and_arm, plant_state_names_and_units, uses_crane_inputs
from drake_systems.controllers import (
    DiscreteImuDampingController,
    IdealDampingController,
    ImuDampingController,
)
from drake_systems.imu import ContinuousImu, SampledImu
from drake_systems.low_pass_filter import ContinuousLowPassFilter, DiscreteLowPassFilter
from drake_systems.parameters import tau_from_cutoff
from drake_systems.sam_plant import (
    STATE_NAMES,
    WRENCH_NAMES,
    SamPlant,
    make_sam_plant,
    set_joint_angles,
)


@dataclass
class LogChannel:
    """A logger and the names and units of its columns."""

    logger: VectorLogSink
    names: tuple[str, ...]
    units: tuple[str, ...]


@dataclass
class ClosedLoop:
    diagram: Diagram
    sam: SamPlant
    config: ClosedLoopConfig
    systems: dict
    logs: dict[str, LogChannel] = field(default_factory=dict)


# Integrators run with a fixed step equal to max_step (the IMU period by default), so that
# every step ends on a controller sample; the others are error-controlled.
FIXED_STEP_INTEGRATORS = ("runge_kutta2", "runge_kutta3")
_STATE_UNITS = ("rad",) * 6 + ("rad/s",) * 6
_WRENCH_UNITS = ("N",) * 3 + ("N m",) * 3
_POSE_UNITS = ("1",) * 4 + ("m",) * 3
_VELOCITY_UNITS = ("rad/s",) * 3 + ("m/s",) * 3


def push_wrench_trajectory(push, end_time: float) -> PiecewisePolynomial | None:
    """A zero-order-hold force pulse in B: impulse/duration along direction_deg, or None."""
    if push.impulse == 0.0:
        return None
    angle = math.radians(push.direction_deg)
    force = push.impulse / push.duration
    wrench = np.zeros(6)
    wrench[0] = force * math.cos(angle)
    wrench[1] = force * math.sin(angle)
    t0, t1 = push.start, push.start + push.duration
    t_end = max(end_time, t1) + 1.0
    times = [0.0, t0, t1, t_end] if t0 > 0.0 else [0.0, t1, t_end]
    values = ([np.zeros(6), wrench, np.zeros(6), np.zeros(6)] if t0 > 0.0
              else [wrench, np.zeros(6), np.zeros(6)])
    return PiecewisePolynomial.ZeroOrderHold(times, np.array(values).T)


def build_closed_loop(config: ClosedLoopConfig | None = None) -> ClosedLoop:
    """Assemble the closed loop of `config` (validated here) into a Diagram."""
    config = (config or ClosedLoopConfig()).validate()
    builder = DiagramBuilder()
    crane_inputs = uses_crane_inputs(config)
    sam = make_sam_plant(config.plant, crane_inputs=crane_inputs)
    plant = builder.AddNamedSystem("plant", sam.diagram)
    imu_config = config.imu
    period = 1.0 / imu_config.rate_hz
    tau = tau_from_cutoff(config.cutoff_hz())
    discrete = config.controller.discrete
    body_index = int(sam.plant.GetBodyByName("platform").index())
    if discrete:
        imu = SampledImu(body_index, imu_config.rate_hz,
                         math.radians(imu_config.gyro_noise_density_deg), imu_config.gyro_bias,
                         imu_config.seed)
    else:
        imu = ContinuousImu(body_index)
    builder.AddNamedSystem("imu", imu)
    builder.Connect(plant.GetOutputPort("body_poses"), imu.GetInputPort("body_poses"))
    builder.Connect(plant.GetOutputPort("body_spatial_velocities"),
                    imu.GetInputPort("body_spatial_velocities"))

    kind = config.controller.kind
    gains = config.gains()
    c = config.controller
    if kind == "proposed" and discrete and c.fmu is not None:
        # The exported controller FMU in place of the native one (same law, same timing).
        controller = builder.AddNamedSystem("controller", controller_fmu_block(config, period))
        builder.Connect(imu.GetOutputPort("w_WB_B"), controller.GetInputPort("w_WB_B"))
        builder.Connect(imu.GetOutputPort("q_WB"), controller.GetInputPort("q_WB"))
        wrench_port = controller.GetOutputPort("propeller_wrench_B")
        filter_port = None  # inside the FMU
    elif kind == "proposed" and discrete:
        # The platform's controller: filter and law in one sampled system.
        controller = builder.AddNamedSystem("controller", DiscreteImuDampingController(
            gains, tau, period, l1_input=c.l1_from_winch or c.scheduled,
            schedule=c.schedule if c.scheduled else None))
        builder.Connect(imu.GetOutputPort("w_WB_B"), controller.GetInputPort("w_WB_B"))
        builder.Connect(imu.GetOutputPort("q_WB"), controller.GetInputPort("q_WB"))
        wrench_port = controller.GetOutputPort("propeller_wrench_B")
        filter_port = controller.GetOutputPort("w_lp_B")
    else:
        lpf = builder.AddNamedSystem(
            "low_pass_filter",
            DiscreteLowPassFilter(3, tau, period) if discrete else ContinuousLowPassFilter(3, tau))
        builder.Connect(imu.GetOutputPort("w_WB_B"), lpf.GetInputPort("u"))
        filter_port = lpf.GetOutputPort("y")
    if kind == "off":
        controller = builder.AddNamedSystem("controller", ConstantVectorSource(np.zeros(6)))
        wrench_port = controller.get_output_port()
    elif kind == "proposed" and not discrete:
        if c.scheduled or c.l1_from_winch:
            from drake_systems.scheduled_gains import ScheduledImuDampingController

            law = ScheduledImuDampingController(c.schedule if c.scheduled else None, gains)
        else:
            law = ImuDampingController(gains)
        controller = builder.AddNamedSystem("controller", law)
        builder.Connect(imu.GetOutputPort("w_WB_B"), controller.GetInputPort("w_WB_B"))
        builder.Connect(filter_port, controller.GetInputPort("w_lp_B"))
        builder.Connect(imu.GetOutputPort("q_WB"), controller.GetInputPort("q_WB"))
        wrench_port = controller.GetOutputPort("propeller_wrench_B")
    elif kind == "ideal":  # the true (noise-free) rates and velocity
        controller = builder.AddNamedSystem("controller", IdealDampingController(gains))
        builder.Connect(plant.GetOutputPort("w_WB_B"), controller.GetInputPort("w_WB_B"))
        builder.Connect(plant.GetOutputPort("v_WBo_B"), controller.GetInputPort("v_WBo_B"))
        builder.Connect(imu.GetOutputPort("q_WB"), controller.GetInputPort("q_WB"))
        wrench_port = controller.GetOutputPort("propeller_wrench_B")
        if discrete:
            hold = builder.AddNamedSystem("controller_sample_and_hold",
                                          ZeroOrderHold(period, 6))
            builder.Connect(wrench_port, hold.get_input_port())
            wrench_port = hold.get_output_port()
    builder.Connect(wrench_port, plant.GetInputPort("propeller_wrench_B"))

    trajectory = push_wrench_trajectory(config.push, config.simulation.duration)
    if trajectory is None:
        push = builder.AddNamedSystem("push", ConstantVectorSource(np.zeros(6)))
    else:
        push = builder.AddNamedSystem("push", TrajectorySource(trajectory))
    builder.Connect(push.get_output_port(), plant.GetInputPort("disturbance_wrench_B"))

    # Loggers sample at the IMU period unless told otherwise: the same event times as the
    # controller, so logging adds no integrator steps of its own.
    log_period = config.simulation.log_period or period
    channels = {}

    def log(name, port, names, units):
        logger = builder.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), log_period))
        builder.Connect(port, logger.get_input_port())
        channels[name] = LogChannel(logger, tuple(f"{name}.{n}" for n in names), tuple(units))

    state_names, state_units = (plant_state_names_and_units(sam) if crane_inputs
                                else (STATE_NAMES, _STATE_UNITS))
    log("state", plant.GetOutputPort("state"), state_names, state_units)
    log("imu_w", imu.GetOutputPort("w_WB_B"), ("wx", "wy", "wz"), ("rad/s",) * 3)
    log("imu_q", imu.GetOutputPort("q_WB"), ("qw", "qx", "qy", "qz"), ("1",) * 4)
    if filter_port is not None:
        log("filter", filter_port, ("wx", "wy", "wz"), ("rad/s",) * 3)
    log("wrench", wrench_port, WRENCH_NAMES, _WRENCH_UNITS)
    log("disturbance", push.get_output_port(), WRENCH_NAMES, _WRENCH_UNITS)
    # The crane and arm (native twin or FMU, diagrams/crane_arm.py) when configured.
    extra = add_crane_and_arm(builder, config, sam, plant, log, period) if crane_inputs else {}
    if controller.HasInputPort("l1"):
        builder.Connect(_chain_length_port(builder, config, extra), controller.GetInputPort("l1"))

    watch = builder.AddNamedSystem("finite_watch", FiniteWatch(40 * period, state_names))
    builder.Connect(plant.GetOutputPort("state"), watch.state_input)
    builder.Connect(wrench_port, watch.wrench_input)

    builder.ExportOutput(plant.GetOutputPort("state"), "state")
    builder.ExportOutput(wrench_port, "propeller_wrench_B")
    builder.ExportOutput(imu.GetOutputPort("w_WB_B"), "imu_w_WB_B")
    builder.ExportOutput(imu.GetOutputPort("q_WB"), "imu_q_WB")
    if filter_port is not None:
        builder.ExportOutput(filter_port, "w_lp_B")
    builder.ExportOutput(plant.GetOutputPort("platform_pose"), "platform_pose")
    builder.ExportOutput(plant.GetOutputPort("platform_spatial_velocity"),
                         "platform_spatial_velocity")
    diagram = builder.Build()
    diagram.set_name("sam_closed_loop")
    systems = {"plant": plant, "imu": imu, "controller": controller, "push": push, **extra}
    return ClosedLoop(diagram=diagram, sam=sam, config=config, systems=systems, logs=channels)


def _chain_length_port(builder, config: ClosedLoopConfig, extra: dict):
    """The current chain length l1 [m]: the crane's winch reading, or the constant plant.l1."""
    crane = extra.get("crane")
    if crane is not None and crane.HasOutputPort("winch"):
        split = builder.AddNamedSystem("winch_split", Demultiplexer([1, 1]))
        builder.Connect(crane.GetOutputPort("winch"), split.get_input_port())
        return split.get_output_port(0)
    return builder.AddNamedSystem("chain_length",
                                  ConstantVectorSource([config.plant.l1])).get_output_port()


def controller_fmu_block(config: ClosedLoopConfig, period: float):
    """The exported controller FMU (config.controller.fmu) as an FmuBlock at the IMU period,
    with its parameters set from the configuration."""
    from fmu.block import FmuBlock, PortMap

    gains = config.gains()
    parameters = {"Kv": gains.Kv, "Kw": gains.Kw, "l1": gains.l1, "l2": gains.l2,
                  "cutoff_hz": config.cutoff_hz(), "k_yaw": gains.k_yaw, "d_yaw": gains.d_yaw,
                  "yaw_ref": gains.yaw_ref}
    for name in ("max_force", "max_torque"):  # the FMU's default start value means no limit
        if math.isfinite(getattr(gains, name)):
            parameters[name] = getattr(gains, name)
    return FmuBlock(
        config.controller.fmu,
        outputs={"propeller_wrench_B": PortMap(WRENCH_NAMES, _WRENCH_UNITS)},
        inputs={"w_WB_B": PortMap.uniform(("w_WB_B_x", "w_WB_B_y", "w_WB_B_z"), "rad/s"),
                "q_WB": PortMap.uniform(("q_WB_w", "q_WB_x", "q_WB_y", "q_WB_z"), "1")},
        parameters=parameters, step_size=period, name="controller_fmu")


def set_initial_conditions(closed_loop: ClosedLoop, context) -> None:
    """Joint angles and rates of config.initial into a root context."""
    initial = closed_loop.config.initial
    set_joint_angles(closed_loop.sam, context,
                     joint1_xy=np.radians(initial.joint1_deg),
                     joint2_rpy=np.radians(initial.joint2_deg),
                     joint1_rates=initial.joint1_rate, joint2_rates=initial.joint2_rate)


class FiniteWatch(LeafSystem):
    """Stops a simulation when the plant state or the wrench stops being finite.

    A periodic check (every `period` seconds) rather than a per-step monitor, so that it costs
    nothing measurable; the message names the signals and the time of the check.
    Input ports: ``state`` (size of STATE_NAMES) and ``wrench`` (6).
    """

    def __init__(self, period: float, state_names: tuple[str, ...] = STATE_NAMES):
        super().__init__()
        self._state_names = tuple(state_names)
        self.state_input = self.DeclareVectorInputPort("state", len(self._state_names))
        self.wrench_input = self.DeclareVectorInputPort("wrench", 6)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._check)

    def _check(self, context):
        state = self.state_input.Eval(context)
        wrench = self.wrench_input.Eval(context)
        if np.isfinite(state).all() and np.isfinite(wrench).all():
            return EventStatus.Succeeded()
        bad = [f"plant state {self._state_names[i]}"
               for i in np.flatnonzero(~np.isfinite(state))]
        bad += [f"controller wrench {WRENCH_NAMES[i]}"
                for i in np.flatnonzero(~np.isfinite(wrench))]
        return EventStatus.Failed(self, "non-finite " + ", ".join(bad))


class SimulationFault(RuntimeError):
    """A run stopped by a non-finite value; carries the time and the logs up to it."""

    def __init__(self, message: str, time: float, logs: dict):
        super().__init__(message)
        self.time = time
        self.logs = logs


@dataclass
class Trajectories:
    """Logged signals: per channel the sample times [s] and data (columns are signals)."""

    time: np.ndarray
    channels: dict[str, np.ndarray]
    names: dict[str, tuple[str, ...]]
    units: dict[str, tuple[str, ...]]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]


def collect_logs(closed_loop: ClosedLoop, context) -> Trajectories:
    channels, names, units = {}, {}, {}
    time = None
    for key, channel in closed_loop.logs.items():
        log = channel.logger.FindLog(context)
        t = log.sample_times()
        data = log.data().T.copy()
        if time is None or len(t) < len(time):
            time = t.copy()
        channels[key] = data
        names[key] = channel.names
        units[key] = channel.units
    n = len(time)
    channels = {key: value[:n] for key, value in channels.items()}
    return Trajectories(time=time, channels=channels, names=names, units=units)


def make_simulator(closed_loop: ClosedLoop, context=None) -> Simulator:
    """A Simulator with the configured integrator and the initial conditions of the config."""
    diagram = closed_loop.diagram
    if context is None:
        context = diagram.CreateDefaultContext()
        set_initial_conditions(closed_loop, context)
    simulator = Simulator(diagram, context)
    sim_config = closed_loop.config.simulation
    max_step = sim_config.max_step or 1.0 / closed_loop.config.imu.rate_hz
    integrator = ResetIntegratorFromFlags(simulator, sim_config.integrator, max_step)
    if sim_config.integrator not in FIXED_STEP_INTEGRATORS:
        integrator.set_target_accuracy(sim_config.accuracy)
    else:
        integrator.set_fixed_step_mode(True)
    simulator.Initialize()
    return simulator


def simulate(closed_loop: ClosedLoop, duration: float | None = None,
             simulator: Simulator | None = None) -> Trajectories:
    """Run the closed loop for `duration` [s] (default: the configured one) and return its logs.

    A non-finite state or wrench stops the run with a SimulationFault naming the time and the
    signal; the fault carries the logs up to that moment.
    """
    simulator = simulator or make_simulator(closed_loop)
    duration = closed_loop.config.simulation.duration if duration is None else duration
    context = simulator.get_context()
    try:
        simulator.AdvanceTo(duration)
    except RuntimeError as error:
        logs = collect_logs(closed_loop, context)
        raise SimulationFault(f"simulation stopped at t = {context.get_time():.6g} s: {error}",
                              context.get_time(), logs) from error
    return collect_logs(closed_loop, context)
