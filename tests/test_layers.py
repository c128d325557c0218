"""The pipeline's layering, as the design brief states it (§6 "Layers"):
each stage imports only the stages below it, and no module of a stage takes
part in an import cycle. Imports inside functions count too: a lazy import
is still a dependency."""

from __future__ import annotations

import ast
import collections
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# lower first; a package may import only packages of a strictly lower rank
RANK = {
    "source": 0, "robots": 0, "stdlib": 0, "samples": 0,
    "diagnostics": 1,
    "parser": 2,
    "typecheck": 3,
    "codegen": 4,
    "profiles": 5,
    "vm": 6,
    "fleet": 7,
    "net": 8, "verify": 8, "firmware": 8,
    "sim": 9,
    "formation": 10,
    "lsp": 11,
    "cli": 12,
}
# the commands' modules dispatch to each other (rmr run --transport, --replay-choices)
CYCLES_ALLOWED_IN = {"cli"}


def _modules() -> dict[str, Path]:
    mods = {}
    for p in (ROOT / "rmr").rglob("*.py"):
        name = ".".join(p.relative_to(ROOT).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = p
    return mods


def _imports(mods: dict[str, Path]) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = collections.defaultdict(set)
    for name, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                subs = [f"{node.module}.{a.name}" for a in node.names
                        if f"{node.module}.{a.name}" in mods]
                targets = subs if len(subs) == len(node.names) else [node.module, *subs]
            graph[name].update(t for t in targets if t.startswith("rmr") and t != name)
    return graph


def _stage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def upward_imports(graph) -> list[str]:
    out = []
    for src, targets in graph.items():
        s = _stage(src)
        for dst in targets:
            d = _stage(dst)
            if not s or not d or s == d:
                continue
            if RANK.get(d, 99) >= RANK.get(s, -1):
                out.append(f"{src} imports {dst} ({s} may not import {d})")
    return sorted(out)


def cycles(graph) -> list[list[str]]:
    index, low, stack, on, found = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in list(graph):
        if v not in index:
            visit(v)
    return [c for c in found if not all(_stage(m) in CYCLES_ALLOWED_IN for m in c)]


def test_every_stage_is_ranked():
    stages = {_stage(m) for m in _modules()} - {""}
    assert stages <= set(RANK), f"unranked stages: {sorted(stages - set(RANK))}"


def test_no_stage_imports_a_higher_one():
    problems = upward_imports(_imports(_modules()))
    assert not problems, "\n".join(problems)


def test_no_import_cycles():
    found = cycles(_imports(_modules()))
    assert not found, "\n".join(" <-> ".join(c) for c in found)


def test_the_checks_see_a_violation():
    graph = {"rmr.vm.x": {"rmr.cli.y"}, "rmr.cli.y": {"rmr.vm.x"},
             "rmr.codegen.a": {"rmr.codegen.b"}, "rmr.codegen.b": {"rmr.codegen.a"}}
    assert upward_imports(graph) == ["rmr.vm.x imports rmr.cli.y (vm may not import cli)"]
    assert sorted(cycles(graph)) == [["rmr.cli.y", "rmr.vm.x"], ["rmr.codegen.a", "rmr.codegen.b"]]
