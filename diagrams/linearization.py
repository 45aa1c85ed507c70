"""Linear models of the SAM from Drake's Linearize (SPEC section 5).

The synthesis package takes its (A, B, C) from here; the hand-derived matrices of SPEC
section 5 (`spec_planar_matrices`) are only the test oracle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Linearize, MatrixGain, Multiplexer

from drake_systems.low_pass_filter import ContinuousLowPassFilter
from drake_systems.parameters import SamParameters, model_cutoff_hz, tau_from_cutoff
from drake_systems.planar_plant import PlanarSamPlant, planar_parameter_vector

PLANAR_STATE_NAMES = ("q1", "dq1", "theta", "dtheta", "dtheta_lp")
PLANAR_INPUT_NAMES = ("F", "T")
PLANAR_OUTPUT_NAMES = ("v_b_estimate", "w_b")


@dataclass
class LinearModel:
    """dX = A X + B U, Y = C X, with the names and units of X, U and Y."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    tau: float  # [s] low-pass time constant used (nan where there is no filter)


def planar_measurement_matrix(l1: float, l2: float) -> np.ndarray:
    """C of SPEC section 5: Y = [l2 w + l1 w_lp, w] from X = [q1, dq1, theta, dtheta, w_lp]."""
    return np.array([[0.0, 0.0, 0.0, l2, l1], [0.0, 0.0, 0.0, 1.0, 0.0]])


def linearize_planar(params: SamParameters | None = None, cutoff_hz: float | None = None, *,
                     platform_inertia: float | None = 0.0) -> LinearModel:
    """(A, B, C) of the planar plant with the low-pass filter, from Drake's Linearize.

    The diagram is the planar plant, whose platform rate w = theta' feeds a continuous
    low-pass filter, and the measurement Y = [l2 w + l1 w_lp, w] built from Drake's
    Multiplexer and MatrixGain. It is linearised about the hanging rest position with zero
    input, then the plant's [q1, q2, q1', q2'] is mapped to SPEC's order
    X = [q1, dq1, theta, dtheta, dtheta_lp] (theta = q1 + q2) by an exact linear change of
    coordinates. Inputs U = [F (N), T (N m)].

    params: masses, lengths, joint damping (defaults: the nominal SAM).
    cutoff_hz: filter cut-off [Hz]; None takes SPEC's rule from the model formula.
    platform_inertia: I2 [kg m^2] of the planar platform; 0 is SPEC's point mass, None the
        platform box's inertia about y.
    """
    params = (params or SamParameters()).validate()
    if cutoff_hz is None:
        cutoff_hz = model_cutoff_hz(params)
    tau = tau_from_cutoff(cutoff_hz)
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem(
        "plant", PlanarSamPlant(planar_parameter_vector(params, platform_inertia)))
    lpf = builder.AddNamedSystem("low_pass_filter", ContinuousLowPassFilter(1, tau))
    mux = builder.AddNamedSystem("mux", Multiplexer([1, 1]))
    gain = builder.AddNamedSystem(
        "measurement", MatrixGain(np.array([[params.l2, params.l1], [1.0, 0.0]])))
    builder.Connect(plant.GetOutputPort("w_WB"), lpf.get_input_port())
    builder.Connect(plant.GetOutputPort("w_WB"), mux.get_input_port(0))
    builder.Connect(lpf.get_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), gain.get_input_port())
    builder.ExportInput(plant.GetInputPort("propeller_wrench"), "U")
    builder.ExportOutput(gain.get_output_port(), "Y")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    diagram.get_input_port().FixValue(context, np.zeros(2))
    linear = Linearize(diagram, context)
    # Drake orders the diagram state by subsystem: plant [q1, q2, dq1, dq2], then filter.
    # X = S x with S the exact change of coordinates to SPEC's order.
    S = np.array([
        [1.0, 0.0, 0.0, 0.0, 0.0],  # q1
        [0.0, 0.0, 1.0, 0.0, 0.0],  # dq1
        [1.0, 1.0, 0.0, 0.0, 0.0],  # theta = q1 + q2
        [0.0, 0.0, 1.0, 1.0, 0.0],  # dtheta = dq1 + dq2
        [0.0, 0.0, 0.0, 0.0, 1.0],  # dtheta_lp
    ])
    S_inv = np.linalg.inv(S)
    return LinearModel(
        A=S @ linear.A() @ S_inv,
        B=S @ linear.B(),
        C=linear.C() @ S_inv,
        state_names=PLANAR_STATE_NAMES,
        input_names=PLANAR_INPUT_NAMES,
        output_names=PLANAR_OUTPUT_NAMES,
        tau=tau,
    )


def spec_planar_matrices(m1: float, m2: float, l1: float, l2: float, g: float, tau: float):
    """The hand-derived (A, B, C) of SPEC section 5: the test oracle, never the design input.

    Point masses, no joint damping, first-order filter; X = [q1, dq1, theta, dtheta, w_lp],
    U = [F, T].
    """
    m12 = m1 + m2
    A = np.array([
        [0.0, 1.0, 0.0, 0.0, 0.0],
        [-g * m12 / (m1 * l1), 0.0, g * m2 / (m1 * l1), 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0],
        [g * m12 / (m1 * l2), 0.0, -g * m12 / (m1 * l2), 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0 / tau, -1.0 / tau],
    ])
    B = np.array([
        [0.0, 0.0],
        [0.0, -1.0 / (m1 * l1 * l2)],
        [0.0, 0.0],
        [1.0 / (m2 * l2), m12 / (m1 * m2 * l2**2)],
        [0.0, 0.0],
    ])
    return A, B, planar_measurement_matrix(l1, l2)


def linearize_sam(params: SamParameters | None = None) -> LinearModel:
    """(A, B, C) of the 3-D plant about the hanging rest position, from Drake's Linearize.

    X = the MultibodyPlant state [q (6); v (6)] (drake_systems.sam_plant.STATE_NAMES),
    U = the propeller wrench [F (N, 3); T (N m, 3)] in B, Y = w_WB_B [rad/s] (what the gyro
    measures). The disturbance input is held at zero.
    """
    from drake_systems.sam_plant import STATE_NAMES, WRENCH_NAMES, make_sam_plant

    sam = make_sam_plant(params)
    diagram = sam.diagram
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("propeller_wrench_B").FixValue(context, np.zeros(6))
    diagram.GetInputPort("disturbance_wrench_B").FixValue(context, np.zeros(6))
    linear = Linearize(diagram, context,
                       input_port_index=diagram.GetInputPort("propeller_wrench_B").get_index(),
                       output_port_index=diagram.GetOutputPort("w_WB_B").get_index())
    return LinearModel(A=linear.A(), B=linear.B(), C=linear.C(), state_names=STATE_NAMES,
                       input_names=WRENCH_NAMES, output_names=("wx", "wy", "wz"),
                       tau=float("nan"))


def oscillation_frequencies_hz(A: np.ndarray, *, tolerance: float = 1e-9) -> np.ndarray:
    """Distinct natural frequencies |Im(lambda)| / (2 pi) [Hz] of A's oscillatory modes."""
    eigenvalues = np.linalg.eigvals(A)
    frequencies = np.sort(np.abs(eigenvalues.imag[eigenvalues.imag > tolerance])) / (2 * np.pi)
    distinct: list[float] = []
    for f in frequencies:
        if not distinct or f - distinct[-1] > 1e-6 * max(f, 1.0):
            distinct.append(float(f))
    return np.array(distinct)
