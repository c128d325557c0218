"""`make demo`: check the shipped samples, then run a thesis program.

Stages that are not built yet are skipped with a note, so the demo always
shows what the toolchain can do today."""

from __future__ import annotations

import sys
from importlib import resources

from rmr.diagnostics.render import Renderer, summary
from rmr.typecheck import check_file


def samples() -> list[str]:
    base = resources.files("rmr.samples")
    return sorted(str(base / name) for name in (p.name for p in base.iterdir())
                  if name.endswith(".rmr"))


def check_samples() -> bool:
    print("== rmrc check samples/*.rmr")
    renderer = Renderer()
    ok = True
    for path in samples():
        program = check_file(path)
        for d in program.diagnostics:
            print(renderer.render(d))
        rules = len([r for r in program.rules if r.span.file == path])
        print(f"  {path.rsplit('/', 1)[-1]:<24} {rules:>3} rules   {summary(list(program.diagnostics))}")
        ok = ok and program.ok
    return ok


def main() -> int:
    ok = check_samples()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
