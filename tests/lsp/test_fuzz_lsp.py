"""The LSP fuzzer's seeds and a bounded number of its mutations, with a
fixed seed: none is a finding (the long campaigns run under `make fuzz`)."""

from __future__ import annotations

import random

from tests.fuzz import fuzz_lsp


def test_seeds_and_mutations_find_nothing():
    rng = random.Random(13)
    corpus = fuzz_lsp.seeds()
    for data in corpus:
        fuzz_lsp.one(data)
    for _ in range(60):
        data = fuzz_lsp.mutate(rng.choice(corpus), rng)
        fuzz_lsp.one(data)
        corpus.append(data)


def test_a_silent_server_would_be_a_finding(monkeypatch):
    """The oracle works: a server that drops a request is reported."""
    from rmr.lsp import server as S
    real = S.RmrProtocol.handle_message

    def drop_hover(self, raw):
        if isinstance(raw, dict) and raw.get("method") == "textDocument/hover":
            return
        real(self, raw)
    monkeypatch.setattr(S.RmrProtocol, "handle_message", drop_hover)
    try:
        fuzz_lsp.one(fuzz_lsp.seeds()[0])
    except fuzz_lsp.Finding as e:
        assert "no response" in str(e)
    else:
        raise AssertionError("a dropped request was not reported")


class _Usage:
    def __init__(self, kb):
        self.ru_maxrss = kb


def test_a_run_already_over_the_limit_is_not_a_finding(monkeypatch):
    """The memory limit is on what one input adds: a test process whose
    high-water mark is already over 1 GB (stop 17's CI) finds nothing."""
    monkeypatch.setattr(fuzz_lsp.resource, "getrusage", lambda who: _Usage(3 << 20))
    fuzz_lsp.one(fuzz_lsp.seeds()[0])


def test_an_input_that_raises_the_peak_by_over_a_gigabyte_is_a_finding(monkeypatch):
    peaks = iter([1 << 10, 3 << 20])        # before the input, after it (kB)
    monkeypatch.setattr(fuzz_lsp.resource, "getrusage", lambda who: _Usage(next(peaks)))
    monkeypatch.setattr(fuzz_lsp, "_resident_kb", lambda: 1 << 10)
    try:
        fuzz_lsp.one(fuzz_lsp.seeds()[0])
    except fuzz_lsp.Finding as e:
        assert "peak RSS" in str(e)
    else:
        raise AssertionError("an input that grew the process by 3 GB was not reported")
