"""Module docstrings describe the code as it is: every file, flag and
function a docstring names in backquotes must exist."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE_DIRS = {"stdlib": "stdlib", "robots": "robots", "samples": "samples"}
PATH_LIKE = re.compile(r"^[\w./-]+\.(py|md|rmr|toml|lark|h|c)$")     # sources, not outputs
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]+")
# `name()` or `rmr.x.name`: a Python name (RMR facts like `moveto(R, A)` have arguments)
CALL = re.compile(r"^(?:rmr(?:\.\w+)*\.(\w+)|(?:\w+\.)*(\w+)\(\))$")


def _modules() -> list[Path]:
    return sorted(p for p in (ROOT / "rmr").rglob("*.py"))


def _defined_names() -> set[str]:
    names: set[str] = set()
    for path in _modules():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.add(node.name)
            elif isinstance(node, ast.Assign):
                names.update(t.id for t in node.targets if isinstance(t, ast.Name))
                names.update(t.attr for t in node.targets if isinstance(t, ast.Attribute))
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, (ast.Name, ast.Attribute)):
                names.add(getattr(node.target, "id", None) or node.target.attr)
    return names


def _cli_text() -> str:
    """Every source that can define an option (commands, `python -m` tools):
    a flag named in a docstring must appear there as a string."""
    return "\n".join(p.read_text(encoding="utf-8") for p in (ROOT / "rmr").rglob("*.py"))


def _path_exists(ref: str, module: Path) -> bool:
    candidates = [ROOT / ref, module.parent / ref, ROOT / "rmr" / ref]
    head = ref.split("/")[0]
    if head in PACKAGE_DIRS:
        candidates.append(ROOT / ref)
    if "/" not in ref:                      # a bare file name: anywhere in the tree
        return any(True for _ in ROOT.glob(f"**/{ref}")) or any(c.exists() for c in candidates)
    return any(c.exists() for c in candidates)


def _is_module(ref: str) -> bool:
    parts = ref.rstrip("()").split(".")
    return (ROOT.joinpath(*parts).with_suffix(".py").exists()
            or ROOT.joinpath(*parts).is_dir())


def _references(doc: str):
    for m in re.finditer(r"`([^`\n]+)`", doc):
        yield m.group(1).strip()


def _problems() -> list[str]:
    names = _defined_names()
    cli = _cli_text()
    out = []
    for module in _modules():
        tree = ast.parse(module.read_text(encoding="utf-8"))
        doc = ast.get_docstring(tree)
        if not doc:
            continue
        rel = module.relative_to(ROOT)
        # bare file references (e.g. "see corridor.py") count too
        refs = set(_references(doc)) | set(re.findall(r"(?<![\w`/.-])([\w/.-]+\.(?:py|md))\b", doc))
        for ref in sorted(refs):
            word = ref.split()[0] if ref.split() else ref
            if PATH_LIKE.match(word) and not word.startswith("."):
                if "*" not in word and not _path_exists(word, module):
                    out.append(f"{rel}: names the file {word}, which does not exist")
                continue
            m = CALL.match(word)
            if m and (m.group(1) or m.group(2)) not in names and not _is_module(word):
                out.append(f"{rel}: names {word}, which is not defined in rmr/")
        for flag in sorted(set(FLAG.findall(doc))):
            if f'"{flag}"' not in cli and f"'{flag}'" not in cli:
                out.append(f"{rel}: names the flag {flag}, which no command accepts")
    return out


def test_module_docstrings_name_only_what_exists():
    problems = _problems()
    assert not problems, "\n".join(problems)


def test_the_check_finds_a_stale_name(tmp_path, monkeypatch):
    """The law above is not vacuous: a docstring naming a missing function fails."""
    fake = ROOT / "rmr" / "_docstring_probe.py"
    fake.write_text('"""Calls `no_such_function_anywhere()` and reads `docs/nothing.md`;\n'
                    'run with `--no-such-flag`."""\n', encoding="utf-8")
    try:
        problems = [p for p in _problems() if "_docstring_probe" in p]
    finally:
        fake.unlink()
    assert len(problems) == 3, problems
