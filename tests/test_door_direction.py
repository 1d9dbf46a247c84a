"""Opening direction by trial pushes (thesis sec. 6.1.1): mrrtool.door.direction."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrrtool.door.direction import opening_direction
from mrrtool.errors import BadInput, MissingSignal
from mrrtool.log import JointLog

TRIALS = [dict(name="a", direction="pull", t_start=0.0, t_end=0.995),
          dict(name="b", direction="push", t_start=1.0, t_end=1.995)]


def _log(fz):
    t = np.arange(len(fz)) * 0.005
    wrench = np.zeros((len(fz), 6))
    wrench[:, 2] = fz
    return JointLog(t=t, joint_names=("j1",), q=np.zeros((len(fz), 1)), wrench=wrench)


def _ramp_then_yield(t, peak):
    """At rest for 0.1 s, then rising at 100 N/s until the door yields (or the push ends) at ``peak``."""
    return np.clip(100.0 * (t - 0.1), 0.0, peak)


@settings(max_examples=40, deadline=None)
@given(pull_peak=st.floats(1.0, 80.0), push_peak=st.floats(1.0, 80.0), offset=st.floats(-5.0, 5.0))
def test_the_direction_with_the_least_buildup_wins(pull_peak, push_peak, offset):
    """Each trial's build-up is its force's rise along its direction above its level in the
    trial's first 50 ms, whatever the sensor's standing offset; the smaller one wins."""
    t = np.arange(200) * 0.005
    fz = np.concatenate([offset + _ramp_then_yield(t, pull_peak), offset - _ramp_then_yield(t, push_peak)])
    found = opening_direction(_log(fz), TRIALS)
    pull, push = found.trials
    assert pull.force_buildup_n == pytest.approx(pull_peak, abs=1e-9)
    assert push.force_buildup_n == pytest.approx(push_peak, abs=1e-9)
    if abs(pull_peak - push_peak) > 1e-6:
        assert found.direction == ("pull" if pull_peak < push_peak else "push")


def test_bad_trials_are_bad_input():
    log = _log(np.zeros(400))
    with pytest.raises(BadInput, match="no trial pushes"):
        opening_direction(log)
    with pytest.raises(BadInput, match="expected pull or push"):
        opening_direction(log, [dict(TRIALS[0], direction="sideways"), TRIALS[1]])
    with pytest.raises(BadInput, match="needs pull and push"):
        opening_direction(log, [TRIALS[0], dict(TRIALS[1], direction="pull")])
    with pytest.raises(BadInput, match="no samples"):
        opening_direction(log, [TRIALS[0], dict(TRIALS[1], t_start=10.0, t_end=11.0)])
    with pytest.raises(MissingSignal):
        opening_direction(JointLog(t=log.t, joint_names=("j1",), q=log.q), TRIALS)
