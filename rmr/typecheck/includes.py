"""Where an `include` may reach (docs/language.md, "Includes").

An include names a file relative to the including file, then to each
explicit include directory, then to the stdlib. Whatever it resolves to,
it is read only if its real path (symbolic links followed) lies inside

* the project: the directory of the file given on the command line (or
  the workspace root the language server is given), and everything below;
* an include directory given explicitly (`--include-path DIR`);
* the stdlib.

Anything else (`include "/etc/passwd".`, `include "../../x.rmr".` leaving
the project, a link pointing out of it) is refused with E016 before the
file is opened. `IncludePolicy.resolve` is the one implementation; the CLI
and the language server build a policy and call it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable


def _real(path: str) -> str:
    return os.path.realpath(os.path.abspath(path))


def _inside(path: str, root: str) -> bool:
    return path == root or path.startswith(root.rstrip(os.sep) + os.sep)


@dataclass(frozen=True)
class Resolved:
    """An include that may be read: `path` (as found) and its real path."""
    path: str
    real: str


@dataclass(frozen=True)
class Refused:
    """An include that resolved outside every allowed root (E016)."""
    path: str


@dataclass(frozen=True)
class IncludePolicy:
    project: str                       # real path of the project root
    include_paths: tuple[str, ...] = ()   # real paths of explicit include directories
    stdlib: str = ""

    @classmethod
    def for_main_file(cls, main_file: str, include_paths=(), project_root: str | None = None):
        """The policy of a program whose main file is `main_file`; the project
        is `project_root` (the LSP's workspace root) or the file's directory."""
        from rmr.source import stdlib_dir
        root = project_root if project_root is not None else (os.path.dirname(main_file) or ".")
        return cls(_real(root), tuple(_real(d) for d in include_paths), _real(stdlib_dir()))

    def allows(self, path: str) -> bool:
        real = _real(path)
        return any(_inside(real, r) for r in (self.project, *self.include_paths, self.stdlib) if r)

    def search_dirs(self, including_dir: str) -> list[str]:
        return [including_dir, *self.include_paths, self.stdlib]

    def resolve(self, name: str, including_dir: str,
                exists: Callable[[str], bool] = os.path.isfile) -> Resolved | Refused | None:
        """Where `include "name".` in a file of `including_dir` leads: the
        first allowed candidate that exists; else Refused when a candidate
        lies outside every allowed root (whether or not it exists: nothing
        outside is probed or opened); else None (not found)."""
        refused = None
        for d in self.search_dirs(including_dir):
            cand = os.path.join(d, name) if d else name
            if not self.allows(cand):
                refused = refused or Refused(cand)
                continue
            if exists(cand):
                return Resolved(cand, _real(cand))
        return refused


def resolve_include(name: str, including_file: str, workspace_root: str,
                    include_paths=()) -> Resolved | Refused | None:
    """For the language server: resolve `include "name".` written in
    `including_file`, with the project being `workspace_root`."""
    policy = IncludePolicy.for_main_file(including_file, include_paths, workspace_root)
    return policy.resolve(name, os.path.dirname(including_file))
