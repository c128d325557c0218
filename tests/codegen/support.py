"""Shared helpers for the codegen tests."""

from __future__ import annotations

import os
from pathlib import Path

from rmr.codegen.driver import compile_file, compile_source

ROOT = Path(__file__).resolve().parents[2]
UPDATE = os.environ.get("RMR_UPDATE_GOLDEN") == "1"


def rel(path: Path) -> str:
    return str(path.resolve().relative_to(ROOT))


def compile_rel(path: Path, debug: bool = True):
    """Compile with a repository-relative path, so debug info is machine-independent."""
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        return compile_file(rel(path), debug=debug)
    finally:
        os.chdir(cwd)


def compiled_ok(text: str, debug: bool = True):
    c = compile_source(text, "t.rmr", debug=debug)
    assert c.ok, [f"{d.code} {d.span.line}:{d.span.col} {d.message}" for d in c.diagnostics if d.is_error]
    return c


def corpus() -> list[Path]:
    """Every sample and every program under tests/ that compiles (feature folders)."""
    paths = sorted((ROOT / "samples").glob("*.rmr"))
    paths += sorted(p for p in (ROOT / "tests").rglob("*.rmr") if not p.name.startswith("_"))
    return [p for p in paths if compile_rel(p).ok]
