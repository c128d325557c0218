"""The language reference quotes the grammar file exactly, and every code
block it marks as `rmr` parses."""

from __future__ import annotations

import re
from pathlib import Path

from rmr.parser import grammar_text, parse

DOC = (Path(__file__).parents[2] / "docs" / "language.md").read_text()


def test_grammar_is_quoted_verbatim():
    m = re.search(r"<!-- grammar:begin -->\n```lark\n(.*?)```\n<!-- grammar:end -->", DOC, re.S)
    assert m, "docs/language.md must quote the grammar between the markers"
    assert m.group(1) == grammar_text().rstrip("\n") + "\n"


def test_examples_parse():
    blocks = re.findall(r"```rmr\n(.*?)```", DOC, re.S)
    assert len(blocks) >= 10
    for block in blocks:
        _, diags = parse(block, "doc.rmr")
        assert diags == [], (block, diags)
