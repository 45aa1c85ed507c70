"""The scheduled-gain controller: at any l1 it is the IMU-only law with the interpolated gains."""

from __future__ import annotations

import numpy as np
import pytest

from drake_systems.controllers import DampingGains, ImuDampingController
from drake_systems.scheduled_gains import ScheduledGains, ScheduledImuDampingController
from drake_systems.validation import ConfigError

TABLE = {"l1": [4.0, 10.0], "Kv": [60.0, 45.0], "Kw": [106.0, 57.0], "cutoff_hz": [0.51, 0.44]}


@pytest.mark.parametrize("l1", [4.0, 7.0, 10.0, 12.0])
def test_scheduled_controller_equals_fixed_law_with_interpolated_gains(l1):
    w, w_lp, q = np.array([0.1, -0.2, 0.05]), np.array([0.03, 0.04, 0.0]), np.array([1.0, 0, 0, 0])
    scheduled = ScheduledImuDampingController(TABLE)
    context = scheduled.CreateDefaultContext()
    for port, value in ((scheduled.w_input, w), (scheduled.w_lp_input, w_lp),
                        (scheduled.q_input, q), (scheduled.l1_input, [l1])):
        port.FixValue(context, value)
    held = min(max(l1, 4.0), 10.0)
    fraction = (held - 4.0) / 6.0
    Kv, Kw = 60.0 - 15.0 * fraction, 106.0 - 49.0 * fraction
    fixed = ImuDampingController(DampingGains(Kv=Kv, Kw=Kw, l1=l1))
    fixed_context = fixed.CreateDefaultContext()
    for name, value in (("w_WB_B", w), ("w_lp_B", w_lp), ("q_WB", q)):
        fixed.GetInputPort(name).FixValue(fixed_context, value)
    np.testing.assert_allclose(
        scheduled.wrench_output.Eval(context),
        fixed.GetOutputPort("propeller_wrench_B").Eval(fixed_context), rtol=1e-12, atol=1e-12)

    gains = ScheduledGains(TABLE)
    gains_context = gains.CreateDefaultContext()
    gains.l1_input.FixValue(gains_context, [l1])
    np.testing.assert_allclose(gains.gains_output.Eval(gains_context)[:2], [Kv, Kw], rtol=1e-12)


def test_bad_schedule_table_is_rejected():
    with pytest.raises(ConfigError, match="strictly increasing"):
        ScheduledGains({**TABLE, "l1": [10.0, 4.0]})
    with pytest.raises(ConfigError, match="no 'Kw'"):
        ScheduledGains({key: value for key, value in TABLE.items() if key != "Kw"})
