"""A bounded libFuzzer campaign over the C loader, verifier and VM
(rmr/vm/c/fuzz): fixed seed, RMR_CFUZZ_SECONDS (default 60) seconds.
`make fuzz-c` runs the same campaign for FUZZ_SECONDS."""

from __future__ import annotations

import os
import runpy
import shutil

import pytest

from tests.codegen.support import ROOT

pytestmark = pytest.mark.skipif(shutil.which("clang") is None, reason="clang (libFuzzer) not installed")

campaign = runpy.run_path(str(ROOT / "rmr" / "vm" / "c" / "fuzz" / "campaign.py"))


def test_bounded_campaign_finds_nothing(tmp_path):
    seconds = int(os.environ.get("RMR_CFUZZ_SECONDS", "60"))
    r = campaign["run"](seconds, 1, tmp_path)
    stats = campaign["stats"](r.stderr)
    assert r.returncode == 0, r.stderr[-4000:]
    assert not any((tmp_path / "crashes").iterdir())
    assert stats["number_of_executed_units"] > 1000
    assert len(list((tmp_path / "corpus").iterdir())) >= 20
