"""The node IR: what every robot runs, as immutable typed dataclasses.

The lowering (`lower.py`) builds it from a `CheckedProgram`; the encoder
(`encode.py`) writes it as `.rmrb`; the decoder (`decode.py`) returns it, and
`decode(encode(p)) == p` for every valid `p`. The VM (rmr/vm) executes it.
The IR mirrors the bytecode one to one: every field here is a field or an
instruction of the format table in `format.py`, so nothing is lost either way.

Node-level semantics (what the VM may rely on once `verify` accepted it):

* Every robot runs the same `Program`. A robot's fact store holds only facts
  it owns (first argument = itself).
* Values are 32-bit words whose meaning comes from a type in `TYPES`:
  `int` two's complement int32 (stored as its uint32 bits), `float` IEEE
  binary32 bits, `bool` 0/1, and `robot`/`area`/`atom`/`string` the index of
  an interned string in `Program.strings` (so equal words mean equal values).
  A robot the program never names has no string; the host gives it a word
  of its own (>= len(strings)) and maps names to words for the named ones.
* `constants[k]` is a typed word used by patterns and code (`Lit`, PUSH_CONST).
* A rule has registers 0..nregs-1 with types `reg_types`. Its body is matched
  left to right: a `Match` picks a fact of `pred` from the local store whose
  arguments satisfy the patterns (`Bind` sets an unbound register, `Eq`
  compares with a bound one, `Lit` with a constant, `Wild` accepts anything);
  a `Guard` evaluates stack code and either tests the bool on top
  (`bind is None`) or stores the value into register `bind`. A `Match` with
  `consume` removes its fact when the rule fires (only temporary facts of a
  linear rule). `home` is the register holding the robot that runs the rule
  (the owner of its first body fact), or None when that owner is a constant.
  A persistent (`linear=False`) rule fires once per distinct combination of
  matched facts.
* The head is run once per firing, in order: an `Emit` runs its code, which
  pushes exactly `arity(pred)` values, then FACT inserts the fact locally,
  SEND ships it (fact or action) to the robot in its first argument, ACTION
  hands the action to the host. A `Comprehension` matches its body against
  the local store (registers it binds are fresh) and runs its head once per
  match.
* `goals` of a rule: ids of goals its head can derive at its own robot,
  directly or through an action's `ensures` (a may-derive set: the VM ranks a
  rule high when one of these goals is open at the robot).
* Initial facts and goals: `owner` is a constant (that robot only) or None
  (every robot); `args` are constants for argument positions 1..arity-1.
* An assertion is armed by its `start` pattern (registers it binds are the
  instance's bindings), discharged by `finish`, and after `deadline_ms` (or
  the value of register `deadline_reg`, in seconds, times 1000) its
  `violation` emits run once.
* `generated` rules and predicates come from localization (relay rules that
  ship facts along a link) and map back to the user rule `source`.

Expression instructions (`Instr.op`) are the names of the rows of
`format.OPCODES` whose group is "expr"; their one-line meaning is there.

Changes after the first commit are additive only and listed here:
* SEND may carry an action as well as a fact: a head action owned by
  another robot is sent to it, and the receiving VM hands it to its host
  (FACT is always a fact, ACTION always a local action).
* A guard runs where the source writes it, or later once its inputs are
  bound, never earlier (so a run-time error such as division by zero
  happens exactly when the source order says).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Union

TYPES = ("robot", "int", "float", "bool", "atom", "area", "string")
NAMED_TYPES = ("robot", "area", "atom", "string")   # words index Program.strings


# ---------------------------------------------------------------- values

@dataclass(frozen=True, slots=True)
class Constant:
    type: str          # one of TYPES
    word: int          # uint32 bits

    @staticmethod
    def of_int(v: int) -> "Constant":
        return Constant("int", v & 0xFFFFFFFF)

    @staticmethod
    def of_float(v: float) -> "Constant":
        return Constant("float", struct.unpack("<I", struct.pack("<f", v))[0])

    @staticmethod
    def of_bool(v: bool) -> "Constant":
        return Constant("bool", int(bool(v)))


def word_to_int(word: int) -> int:
    return word - (1 << 32) if word & 0x80000000 else word


def word_to_float(word: int) -> float:
    return struct.unpack("<f", struct.pack("<I", word & 0xFFFFFFFF))[0]


# ---------------------------------------------------------------- code

@dataclass(frozen=True, slots=True)
class Instr:
    """One expression instruction: `op` names a row of format.OPCODES; `arg`
    is its operand (a register or constant index) or 0 when it has none."""
    op: str
    arg: int = 0


@dataclass(frozen=True, slots=True)
class Bind:
    reg: int


@dataclass(frozen=True, slots=True)
class Eq:
    reg: int


@dataclass(frozen=True, slots=True)
class Lit:
    const: int


@dataclass(frozen=True, slots=True)
class Wild:
    pass


Pattern = Union[Bind, Eq, Lit, Wild]


@dataclass(frozen=True, slots=True)
class Match:
    pred: int
    consume: bool
    args: tuple[Pattern, ...]      # one per argument of pred


@dataclass(frozen=True, slots=True)
class Guard:
    code: tuple[Instr, ...]        # leaves one value on the stack
    bind: int | None = None        # None: test the bool; else store into this register


BodyItem = Union[Match, Guard]

EMIT_KINDS = ("FACT", "SEND", "ACTION")


@dataclass(frozen=True, slots=True)
class Emit:
    kind: str                      # one of EMIT_KINDS
    pred: int
    code: tuple[Instr, ...]        # pushes arity(pred) values, first argument first


@dataclass(frozen=True, slots=True)
class Comprehension:
    body: tuple[BodyItem, ...]
    head: tuple["HeadItem", ...]


HeadItem = Union[Emit, Comprehension]


# ---------------------------------------------------------------- tables

@dataclass(frozen=True, slots=True)
class Predicate:
    id: int
    types: tuple[str, ...]         # first is always "robot"
    persistent: bool
    is_action: bool
    generated: bool = False
    interface: int | None = None   # string id of the name the host knows it by
                                   # (actions and runtime facts); None: internal

    @property
    def arity(self) -> int:
        return len(self.types)


@dataclass(frozen=True, slots=True)
class Rule:
    id: int
    home: int | None               # register of the robot running the rule
    linear: bool
    reg_types: tuple[str, ...]     # one per register
    body: tuple[BodyItem, ...]
    head: tuple[HeadItem, ...]
    goals: tuple[int, ...] = ()    # goal ids the head can derive, ascending
    generated: bool = False
    source: int = 0                # index of the user rule it comes from

    @property
    def nregs(self) -> int:
        return len(self.reg_types)


@dataclass(frozen=True, slots=True)
class Ensure:
    pred: int                      # the fact the action's completion inserts
    params: tuple[int, ...]        # for each argument: the action parameter index, or
                                   # ENSURE_CONST | k for the constant k (format.py)


@dataclass(frozen=True, slots=True)
class Action:
    pred: int
    ensures: tuple[Ensure, ...] = ()


@dataclass(frozen=True, slots=True)
class Goal:
    id: int
    pred: int
    owner: int | None              # constant id of the robot, None = every robot
    args: tuple[int, ...]          # constant ids, argument positions 1..


@dataclass(frozen=True, slots=True)
class InitialFact:
    pred: int
    owner: int | None
    args: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class Assertion:
    id: int
    reg_types: tuple[str, ...]
    start: Match                   # consume is False
    finish: Match                  # consume is False; may Eq start's registers
    deadline_ms: int               # used when deadline_reg is None
    deadline_reg: int | None       # register bound by start, seconds
    violation: tuple[Emit, ...]

    @property
    def nregs(self) -> int:
        return len(self.reg_types)


# ---------------------------------------------------------------- debug

@dataclass(frozen=True, slots=True)
class SrcSpan:
    file: int                      # index into Debug.files
    line: int
    col: int
    end_line: int
    end_col: int


@dataclass(frozen=True, slots=True)
class RuleDebug:
    name: str                      # e.g. "rule 2" or "relay of rule 2 at B"
    span: SrcSpan
    text: str                      # the source statement
    var_names: tuple[str, ...]     # one per register


@dataclass(frozen=True, slots=True)
class Debug:
    files: tuple[str, ...]
    predicate_names: tuple[str, ...]          # one per predicate
    rules: tuple[RuleDebug, ...]              # one per rule
    assertions: tuple[RuleDebug, ...]         # one per assertion
    goals: tuple[SrcSpan, ...]                # one per goal
    facts: tuple[SrcSpan, ...]                # one per initial fact


# ---------------------------------------------------------------- program

@dataclass(frozen=True, slots=True)
class Program:
    predicates: tuple[Predicate, ...]
    rules: tuple[Rule, ...]
    constants: tuple[Constant, ...]
    strings: tuple[str, ...]
    actions: tuple[Action, ...]               # one per action predicate, by pred id
    goals: tuple[Goal, ...]
    assertions: tuple[Assertion, ...]
    facts: tuple[InitialFact, ...]
    debug: Debug | None = None
    flags: int = field(default=0)             # reserved, 0

    def predicate_name(self, pred: int) -> str:
        if self.debug is not None and 0 <= pred < len(self.debug.predicate_names):
            return self.debug.predicate_names[pred]
        iface = self.predicates[pred].interface if 0 <= pred < len(self.predicates) else None
        return self.strings[iface] if iface is not None else f"p{pred}"

    def predicate_id(self, name: str) -> int | None:
        for p in self.predicates:
            if self.predicate_name(p.id) == name:
                return p.id
        return None

    def rule_name(self, rule: int) -> str:
        if self.debug is not None and 0 <= rule < len(self.debug.rules):
            return self.debug.rules[rule].name
        return f"rule {rule}"

    def constant_value(self, k: int):
        """The Python value of constant k (names for robot/area/atom/string)."""
        c = self.constants[k]
        if c.type == "int":
            return word_to_int(c.word)
        if c.type == "float":
            return word_to_float(c.word)
        if c.type == "bool":
            return bool(c.word)
        return self.strings[c.word]

    def stripped(self) -> "Program":
        """The same program without debug info (what `--no-debug` encodes)."""
        from dataclasses import replace
        return replace(self, debug=None)
