"""CI's fuzzing: every fuzzer runs for RMR_FUZZ_CI_SECONDS (default 60) from
a fixed seed and must find nothing. A finding is saved under
tests/fuzz/crashes/ (so it becomes a replayed regression once fixed)."""

from __future__ import annotations

import os

import pytest

from tests.fuzz import campaign, fuzzer_names, load

SECONDS = float(os.environ.get("RMR_FUZZ_CI_SECONDS", "60"))
SEED = 20261218


# Every fuzzer must find nothing: no expected failures (a finding is fixed,
# and its input kept under tests/fuzz/crashes/, before this passes).
@pytest.mark.parametrize("name", fuzzer_names())
def test_campaign_finds_nothing(name):
    stats = campaign(load(name), SECONDS, SEED)
    print(stats.line())
    assert stats.inputs > 0
    assert not stats.findings, "\n".join(
        f"{key}: {f.message[:1500]}\n  saved as {path}" for key, (f, path) in stats.findings.items())
