"""Every measured figure in README.md and docs/ sits in a MEASURED block
naming its command (bench/docblocks.py); the command must still exist with
those flags, and a quick block must still have the shape the command prints."""

from __future__ import annotations

import datetime
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
import docblocks  # noqa: E402

BLOCKS = docblocks.all_blocks()


def _id(b):
    return f"{b.path.name}:{b.key}"


def test_blocks_parse_and_keys_are_unique():
    keys = [b.key for b in BLOCKS]
    assert len(keys) == len(set(keys)), sorted(k for k in keys if keys.count(k) > 1)
    for b in BLOCKS:
        datetime.date.fromisoformat(b.date)
        assert b.body.strip(), f"{_id(b)} is empty"


def test_malformed_markers_are_refused(tmp_path):
    doc = tmp_path / "x.md"
    doc.write_text("<!-- BEGIN MEASURED: a | python bench/x.py | 2026-01-01 | quick -->\n1\n")
    with pytest.raises(docblocks.BlockError, match="no `<!-- END MEASURED: a -->`"):
        docblocks.blocks(doc)
    doc.write_text("<!-- BEGIN MEASURED: a | python bench/x.py | yesterday | quick -->\n")
    with pytest.raises(docblocks.BlockError, match="malformed"):
        docblocks.blocks(doc)


def test_shape_ignores_figures_only():
    assert docblocks.shape("| 10 | 1,183,920 | 19.7x |") == docblocks.shape("| 1000 | 5 | 2.5x |")
    assert docblocks.shape("| 10 | 19.7 |") != docblocks.shape("| 10 | 19.7 | 3 |")


@pytest.mark.parametrize("block", BLOCKS, ids=_id)
def test_block_command_exists_with_its_flags(block):
    argv = block.argv()
    script = next((w for w in argv[1:] if w.endswith(".py")), None)
    if script is not None:
        assert (ROOT / script).exists(), f"{_id(block)}: {script} does not exist"
    flags = [w.split("=")[0] for w in shlex.split(block.cmd) if w.startswith("--")]
    if flags:
        # the command and its subcommands (`-m rmr.cli.rmr firmware size`): the words
        # up to the first option or file argument
        head = argv[:3] if argv[1] == "-m" else argv[:2]
        for word in argv[len(head):]:
            if word.startswith("-") or "/" in word or "." in word:
                break
            head.append(word)
        help_argv = head + ["--help"]
        out = subprocess.run(help_argv, cwd=ROOT, capture_output=True, text=True, timeout=120,
                             env={**os.environ, "NO_COLOR": "1", "COLUMNS": "200"})
        assert out.returncode == 0, out.stderr[-500:]
        for flag in flags:
            assert flag in out.stdout, f"{_id(block)}: `{flag}` is no longer an option"


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.speed == "quick"], ids=_id)
def test_quick_block_has_the_shape_its_command_prints(block):
    fresh = docblocks.run(block, timeout=300)
    assert docblocks.shape(fresh) == docblocks.shape(block.body), (
        f"{_id(block)}: `{block.cmd}` now prints a different table; run `make docs`")
