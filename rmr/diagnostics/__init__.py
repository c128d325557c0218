"""Diagnostics shared by every stage: the code registry and the Diagnostic.

Owns: `codes.CODES` (the registry), `Diagnostic`, rendering for terminals
and JSON. Imports nothing from the rest of rmr except `rmr.source.Span`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rmr.diagnostics.codes import CODES, Code, lookup
from rmr.source import Span


@dataclass(frozen=True, slots=True)
class Note:
    span: Span
    message: str


@dataclass(frozen=True, slots=True)
class Diagnostic:
    code: str
    message: str
    span: Span
    notes: tuple[Note, ...] = field(default=())

    def __post_init__(self):
        if self.code not in CODES:
            raise KeyError(f"unregistered diagnostic code {self.code}")

    @property
    def severity(self) -> str:
        return CODES[self.code].severity

    @property
    def is_error(self) -> bool:
        return self.severity == "error"


def has_errors(diags) -> bool:
    return any(d.is_error for d in diags)


def sort_key(d: Diagnostic):
    return (d.span.file, d.span.line, d.span.col, d.code)


__all__ = ["CODES", "Code", "Diagnostic", "Note", "has_errors", "lookup", "sort_key"]
