"""Measured blocks in README.md and docs/*.md: every reported measurement
lives between markers that name the command which produced it and the day.

    <!-- BEGIN MEASURED: KEY | CMD | DATE | quick -->
    ```text
    (what CMD printed, verbatim)
    ```
    <!-- END MEASURED: KEY -->

The last field is `quick` (re-run by `make docs`) or `slow` (only by
`make docs-all`). CMD runs from the top of the tree with `python` meaning
the running interpreter. A command may print Markdown instead of text
(`--markdown` in CMD): then the block holds its output unfenced.

    python bench/docblocks.py            # rewrite the quick blocks
    python bench/docblocks.py --all      # rewrite every block
    python bench/docblocks.py --check    # exit 1 when a quick block's shape changed

`shape()` is what the tests compare: the output with every number replaced
by `#`, so a block's command and format are checked, never its figures.
"""

from __future__ import annotations

import argparse
import datetime
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN = re.compile(r"^<!-- BEGIN MEASURED: (?P<key>[\w.-]+) \| (?P<cmd>.+?) \| "
                   r"(?P<date>\d{4}-\d{2}-\d{2}) \| (?P<speed>quick|slow) -->$")
END = "<!-- END MEASURED: {key} -->"
NUMBER = re.compile(r"[-+]?\d[\d,]*(?:\.\d+)?(?:[eE][-+]?\d+)?")


@dataclass(frozen=True)
class Block:
    path: Path
    key: str
    cmd: str
    date: str
    speed: str
    body: str            # the output as stored (fence removed)
    start: int           # line index of BEGIN
    end: int             # line index of END

    @property
    def markdown(self) -> bool:
        return "--markdown" in self.cmd.split()

    def argv(self) -> list[str]:
        words = shlex.split(self.cmd)
        if words and words[0] == "python":
            words[0] = sys.executable
        return words


class BlockError(Exception):
    pass


def doc_files(root: Path = ROOT) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def blocks(path: Path) -> list[Block]:
    lines = path.read_text(encoding="utf-8").split("\n")
    found = []
    i = 0
    while i < len(lines):
        if lines[i].startswith("<!-- BEGIN MEASURED"):
            m = BEGIN.match(lines[i])
            if not m:
                raise BlockError(f"{path.name}:{i + 1}: malformed BEGIN MEASURED marker")
            end = END.format(key=m["key"])
            try:
                j = lines.index(end, i + 1)
            except ValueError:
                raise BlockError(f"{path.name}:{i + 1}: no `{end}`") from None
            body = lines[i + 1:j]
            if body and body[0].startswith("```"):
                body = body[1:-1] if body[-1].startswith("```") else body[1:]
            found.append(Block(path, m["key"], m["cmd"], m["date"], m["speed"],
                               "\n".join(body), i, j))
            i = j
        i += 1
    return found


def all_blocks(root: Path = ROOT) -> list[Block]:
    return [b for p in doc_files(root) for b in blocks(p)]


def shape(text: str) -> str:
    """The output's form: numbers become `#`, runs of spaces one space."""
    out = []
    for line in text.strip("\n").split("\n"):
        line = NUMBER.sub("#", line.rstrip())
        out.append(re.sub(r" {2,}", " ", line))
    return "\n".join(out)


def run(block: Block, timeout: float | None = None) -> str:
    proc = subprocess.run(block.argv(), cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)
    if proc.returncode != 0:
        raise BlockError(f"{block.path.name}: block {block.key}: `{block.cmd}` exited "
                         f"{proc.returncode}: {proc.stderr.strip()[-400:]}")
    return proc.stdout.rstrip("\n")


def rewrite(path: Path, outputs: dict[str, str], today: str) -> None:
    lines = path.read_text(encoding="utf-8").split("\n")
    for b in reversed(blocks(path)):
        if b.key not in outputs:
            continue
        head = f"<!-- BEGIN MEASURED: {b.key} | {b.cmd} | {today} | {b.speed} -->"
        body = outputs[b.key].split("\n")
        if not b.markdown:
            body = ["```text", *body, "```"]
        lines[b.start:b.end + 1] = [head, *body, END.format(key=b.key)]
    path.write_text("\n".join(lines), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--all", action="store_true", help="also the slow blocks")
    ap.add_argument("--check", action="store_true",
                    help="rewrite nothing; exit 1 when a quick block's shape changed")
    ap.add_argument("--key", action="append", help="only these blocks")
    args = ap.parse_args(argv)
    today = datetime.date.today().isoformat()
    status = 0
    for path in doc_files():
        outputs = {}
        for b in blocks(path):
            if (b.speed == "slow" and not args.all) or (args.key and b.key not in args.key):
                continue
            print(f"{path.relative_to(ROOT)}: {b.key}: {b.cmd}", file=sys.stderr)
            try:
                out = run(b)
            except BlockError as e:         # the block keeps what it held; the others go on
                print(f"  {e}", file=sys.stderr)
                status = 1
                continue
            if args.check:
                if shape(out) != shape(b.body):
                    print(f"  shape changed", file=sys.stderr)
                    status = 1
            else:
                outputs[b.key] = out
        if outputs:
            rewrite(path, outputs, today)
    return status


if __name__ == "__main__":
    raise SystemExit(main())
