"""Every input any fuzzer ever found a bug with (tests/fuzz/crashes/<name>/)
is replayed through that fuzzer's `one()`: each must now run clean."""

from __future__ import annotations

import pytest

from tests.fuzz import CRASHES, Worker, crash_files, fuzzer_names, load

CASES = [(name, path) for name in fuzzer_names() for path in crash_files(name)]


@pytest.mark.parametrize("name,path", CASES, ids=[f"{n}/{p.name}" for n, p in CASES])
def test_crash_replays_clean(name, path):
    worker = Worker(load(name).__name__)     # in a worker: a hang or blow-up is reported too
    try:
        status, res = worker.judge(path.read_bytes())    # a finding must recur to count
    finally:
        worker.stop()
    assert status in ("ok", "flaky"), f"{path.relative_to(CRASHES.parent)}: {res.key}\n{res.message}"


def test_every_crash_directory_has_a_fuzzer():
    dirs = {p.name for p in CRASHES.iterdir() if p.is_dir()} if CRASHES.exists() else set()
    assert dirs <= set(fuzzer_names())
