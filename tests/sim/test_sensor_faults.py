"""Encoder failures injected into a logged joint (``sim.sensor_faults``)."""

import numpy as np
import pytest

from mrrtool import load_robot
from mrrtool.errors import InvalidParameter
from mrrtool.sim.scenarios import fault_experiment
from mrrtool.sim.sensor_faults import encoder_failure

ROBOT = load_robot("mrr-2link")
LOG = fault_experiment(noise="realistic", seed=2, duration=2.0)
A = 1 - np.exp(-2 * np.pi * ROBOT.sensors.velocity_filter_hz * 1e-3)  # the drive's velocity filter
K0 = 1200  # sample of t_fail = 1.2 s


def test_frozen_reading_holds_and_the_velocity_decays_through_the_drive_filter():
    out = encoder_failure(LOG, ROBOT, "j1", "frozen", 1.2)
    assert np.all(out.q[K0:, 0] == LOG.q[K0 - 1, 0]) and np.array_equal(out.q[:K0], LOG.q[:K0])
    # the encoder's difference is 0 from K0: q̇ decays by (1 − a) per sample from its last value
    decay = LOG.dq[K0 - 1, 0] * (1 - A) ** np.arange(1, 6)
    np.testing.assert_allclose(out.dq[K0:K0 + 5, 0], decay, rtol=1e-9, atol=1e-15)
    assert np.array_equal(out.dq[:K0], LOG.dq[:K0])


def test_slip_offsets_the_reading_by_whole_counts_and_spikes_the_velocity():
    out = encoder_failure(LOG, ROBOT, "j1", "slip", 1.2, counts=100)
    count = 2 * np.pi / (4 * ROBOT.sensors.encoder_lines * ROBOT.joint("j1").gear_ratio)
    np.testing.assert_allclose(out.q[K0:, 0] - LOG.q[K0:, 0], 100 * count, rtol=1e-9)
    spike = (out.dq - LOG.dq)[K0:K0 + 3, 0]
    np.testing.assert_allclose(spike, 100 * count / 1e-3 * A * (1 - A) ** np.arange(3), rtol=1e-9)
    assert out.meta["sensor_failure"] == {"joint": "j1", "kind": "slip", "t_fail": 1.2, "counts": 100.0}


def test_other_joints_and_signals_and_the_input_are_untouched():
    q_before = LOG.q.copy()
    out = encoder_failure(LOG, ROBOT, "j1", "slip", 1.2)  # default: one motor revolution
    assert out.q[-1, 0] - LOG.q[-1, 0] == pytest.approx(2 * np.pi / ROBOT.joint("j1").gear_ratio)
    for name in ("tau_cmd", "tau_s", "q_des", "mode"):
        assert np.array_equal(getattr(out, name), getattr(LOG, name))
    assert np.array_equal(out.q[:, 1], LOG.q[:, 1]) and np.array_equal(out.dq[:, 1], LOG.dq[:, 1])
    assert np.array_equal(LOG.q, q_before) and "sensor_failure" not in LOG.meta


@pytest.mark.parametrize(("kwargs", "parameter"), [
    ({"kind": "stuck"}, "kind"), ({"joint": "j9"}, "joint"), ({"t_fail": 5.0}, "t_fail"),
    ({"t_fail": float("nan")}, "t_fail"), ({"counts": float("inf")}, "counts"),
])
def test_bad_arguments_name_the_parameter(kwargs, parameter):
    args = {"joint": "j1", "kind": "slip", "t_fail": 1.0} | kwargs
    with pytest.raises(InvalidParameter) as err:
        encoder_failure(LOG, ROBOT, **args)
    assert err.value.parameter == parameter
