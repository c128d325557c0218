"""Shared test configuration.

Hypothesis runs a modest number of examples in CI (profile "ci"); `make
fuzz` sets RMR_FUZZ=1, which selects the long "fuzz" profile and enables
the tests marked `@pytest.mark.fuzz` (skipped otherwise).
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

FUZZ = os.environ.get("RMR_FUZZ") == "1"

settings.register_profile("ci", max_examples=50, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("fuzz", max_examples=5000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("fuzz" if FUZZ else "ci")


def pytest_collection_modifyitems(config, items):
    if FUZZ:
        return
    skip = pytest.mark.skip(reason="long fuzz run: `make fuzz` (RMR_FUZZ=1)")
    for item in items:
        if item.get_closest_marker("fuzz") is not None:   # the marker, not the tests/fuzz package
            item.add_marker(skip)
