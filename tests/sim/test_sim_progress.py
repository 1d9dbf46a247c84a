"""A simulation run in pieces for its progress display is bit for bit the run in one call."""

from __future__ import annotations

import numpy as np
import pytest

from mrrtool.experiments.scenarios import simulate_scenario
from mrrtool.sim.plant import PROGRESS_SAMPLES


@pytest.mark.parametrize("scenario, options", [
    ("fault-experiment", {"fault": "saturated", "fault_joint": "j1", "fault_time": 4.0, "duration": 12.0}),
    ("passive-test", {"duration": 16.0}),
])
def test_progress_reports_every_piece_and_changes_nothing(scenario, options):
    calls: list[tuple[int, int]] = []
    pieces = simulate_scenario(scenario, progress=lambda done, total: calls.append((done, total)), **options)
    whole = simulate_scenario(scenario, **options)
    n = whole.n_samples
    assert n > 2 * PROGRESS_SAMPLES  # the run went in at least three pieces
    assert calls == [(min(k, n), n) for k in range(PROGRESS_SAMPLES, n + PROGRESS_SAMPLES, PROGRESS_SAMPLES)]
    for signal in ("q", "dq", "tau_s", "tau_cmd"):
        assert np.array_equal(getattr(pieces, signal), getattr(whole, signal)), signal
    for name, series in whole.truth_series.items():
        assert np.array_equal(pieces.truth[name], series), name
