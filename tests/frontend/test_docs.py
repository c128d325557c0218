"""The language reference quotes the grammar file exactly, and every code
block the docs and the README mark as `rmr` parses."""

from __future__ import annotations

import re
from pathlib import Path

from rmr.parser import grammar_text, parse

ROOT = Path(__file__).parents[2]
DOC = (ROOT / "docs" / "language.md").read_text()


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


def test_every_rmr_block_in_the_docs_and_readme_parses():
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for block in re.findall(r"```rmr\n(.*?)```", page.read_text(), re.S):
            _, diags = parse(block, "doc.rmr")
            assert diags == [], (page.name, block, diags)
