"""Runtime faults: a robot's program went wrong (never the VM itself)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Where:
    """A rule's or assertion's place in the source (from the debug section)."""
    name: str                    # "rule 3", "assertion 1", "relay of rule 2 at B"
    file: str = "<no debug info>"
    line: int = 0
    col: int = 0
    end_line: int = 0
    end_col: int = 0
    text: str = ""               # the source statement


class VMFault(Exception):
    """Stops the robot. `code` is a registered E2xx diagnostic code."""

    def __init__(self, code: str, message: str, robot: str, where: Where | None = None,
                 time_ms: int = 0) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.robot = robot
        self.where = where
        self.time_ms = time_ms

    def __str__(self) -> str:
        at = f" in {self.where.name}" if self.where else ""
        return f"robot {self.robot}{at}: {self.message}"


class LoadError(ValueError):
    """The program cannot run on this host (e.g. an IR feature the VM lacks)."""
