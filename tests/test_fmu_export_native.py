"""The exported FMU is the project's native discrete controller, not only its Python twin.

The native controller is drake_systems.controllers.DiscreteImuDampingController (filter and
law in one sampled system, the one the closed-loop diagram uses): its update at t_k reads its
inputs, stores the wrench f(w, q, x) as the output held over [t_k, t_k+1) and then updates
the filter. Fed with recorded inputs through a Drake diagram, it must give the outputs that
the FMU gives when driven the way the project's import block drives it: at t_k set the
inputs, read the outputs, then doStep(t_k, h).

(The closed-loop comparison in the full SAM diagram needs the FMU import block, which does
not exist yet.)
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pydrake")

from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import Demultiplexer, TrajectorySource  # noqa: E402
from pydrake.trajectories import PiecewisePolynomial  # noqa: E402
from test_fmu_export import ATOL, FmuDriver, H, test_parameters  # noqa: E402

from drake_systems.controllers import DampingGains, DiscreteImuDampingController  # noqa: E402
from drake_systems.parameters import tau_from_cutoff  # noqa: E402
from fmu.controller_reference import example_inputs  # noqa: E402
from fmu.export import export_controller_fmu  # noqa: E402

N_SAMPLES = 1200  # 3 s at 400 Hz


def _native_outputs(p, w: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Wrench of the native discrete controller over [t_k, t_k+1), k = 0..n-1 (n x 6)."""
    n = w.shape[0]
    # sample k held over [t_k - h/2, t_k + h/2): the update at t_k reads exactly sample k
    breaks = (np.arange(n + 1) - 0.5) * H
    breaks[0] = -H
    samples = np.hstack([w, q]).T
    source_values = np.hstack([samples, samples[:, -1:]])
    trajectory = PiecewisePolynomial.ZeroOrderHold(breaks, source_values)
    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(trajectory))
    gains = DampingGains(Kv=p.Kv, Kw=p.Kw, l1=p.l1, l2=p.l2, k_yaw=p.k_yaw, d_yaw=p.d_yaw,
                         yaw_ref=p.yaw_ref, max_force=p.max_force, max_torque=p.max_torque)
    controller = builder.AddSystem(
        DiscreteImuDampingController(gains, tau_from_cutoff(p.cutoff_hz), H))
    split = builder.AddSystem(Demultiplexer([3, 4]))
    builder.Connect(source.get_output_port(), split.get_input_port())
    builder.Connect(split.get_output_port(0), controller.GetInputPort("w_WB_B"))
    builder.Connect(split.get_output_port(1), controller.GetInputPort("q_WB"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    controller_context = controller.GetMyContextFromRoot(context)
    port = controller.GetOutputPort("propeller_wrench_B")
    simulator.Initialize()
    u = np.empty((n, 6))
    for k in range(n):
        simulator.AdvanceTo((k + 0.5) * H)
        u[k] = port.Eval(controller_context)
    return u


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fmu_equals_native_discrete_controller_on_recorded_inputs(tmp_path, fmi_version):
    # the native filter starts at zero; saturation and the yaw wrap are exercised
    p = replace(test_parameters(), w_lp_start_x=0.0, w_lp_start_y=0.0, w_lp_start_z=0.0)
    w, q = example_inputs(N_SAMPLES, H, seed=5)
    native = _native_outputs(p, w, q)
    path = export_controller_fmu(tmp_path / "c.fmu", fmi_version=fmi_version, parameters=p,
                                 windows=False)
    driver = FmuDriver(path, fmi_version)
    driver.initialize()
    u, _ = driver.run(w, q)
    driver.close()
    np.testing.assert_allclose(u, native, rtol=0, atol=ATOL)
    assert np.any(np.linalg.norm(native[:, :3], axis=1) >= p.max_force * (1 - 1e-12))
