"""Example counts of the property tests, scaled by the hypothesis profile (``conftest.py``)."""

import os

from hypothesis import Phase, settings

THOROUGH_FACTOR = 20


def examples(n: int, shrink: bool = True) -> settings:
    """``@settings`` for a property: ``n`` examples (``THOROUGH_FACTOR``·n under ``thorough``);
    ``shrink=False`` for the strict xfails, whose failure is known (shrinking it only costs time)."""
    thorough = os.environ.get("HYPOTHESIS_PROFILE", "fast") == "thorough"
    phases = tuple(Phase) if shrink else (Phase.explicit, Phase.reuse, Phase.generate)
    return settings(max_examples=n * THOROUGH_FACTOR if thorough else n, deadline=None, phases=phases)
