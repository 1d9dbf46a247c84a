"""Hypothesis profiles of the property tests.

``fast`` (the default, used by CI): small example counts, derandomized, so the folder runs in a
few seconds and the strict xfails are deterministic. ``thorough``: every test's example count
times ``budget.THOROUGH_FACTOR``, with random generation, for a longer hunt::

    HYPOTHESIS_PROFILE=thorough pytest tests/property --hypothesis-seed=0 --hypothesis-show-statistics
"""

import os

from hypothesis import HealthCheck, settings

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "fast")

settings.register_profile("fast", deadline=None, derandomize=True, database=None, print_blob=False,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("thorough", deadline=None, derandomize=False, database=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(PROFILE)
