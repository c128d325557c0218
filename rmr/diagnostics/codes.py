"""The one registry of diagnostic codes.

Every error (`E…`) and warning (`W…`) the toolchain reports is a row here:
code, severity, one-line title, longer explanation (`rmrc explain CODE`).
The CLI, the tests and the language server all read this table; quick fixes
are keyed by these codes. Codes are stable: never renumber, only add.
"""

from __future__ import annotations

from dataclasses import dataclass
from textwrap import dedent


@dataclass(frozen=True, slots=True)
class Code:
    code: str
    severity: str          # "error" or "warning"
    title: str
    explanation: str


def _row(code: str, title: str, explanation: str) -> Code:
    severity = "warning" if code.startswith("W") else "error"
    return Code(code, severity, title, dedent(explanation).strip())


CODES: dict[str, Code] = {c.code: c for c in [
    # ------------------------------------------------------------ input
    _row("E001", "invalid character", """
        The source contains a character that is not part of RMR's syntax.
        Names, variables, numbers, strings, comments and the punctuation of
        the grammar are the only things a program may contain.
        """),
    _row("E002", "unterminated string", """
        A string literal was opened with `"` but the line ended before the
        closing `"`. Strings cannot span lines; use `\\n` for a newline.
        """),
    _row("E003", "unterminated block comment", """
        A `/*` comment is never closed by `*/`. Everything after it would be
        ignored, so the compiler reports it instead.
        """),
    _row("E004", "syntax error", """
        The parser found a token that cannot continue the statement. The
        message says what was expected; the parser skips to the next `.` and
        goes on, so every syntax error of a file is reported in one run.
        """),
    _row("E005", "not a text file", """
        RMR sources are UTF-8 text. The file contains bytes that are not
        valid UTF-8, or NUL bytes (it is probably binary, e.g. an `.rmrb`).
        """),
    _row("E006", "file too large", """
        A source file, or a program's files together (the main file and
        everything it includes), hold more than 2 MiB. The front end needs
        about 1.6 KB of memory per statement, so this bounds it well under
        1 GB; no robot's program store holds a program of that size anyway.
        """),
    _row("E007", "missing `.`", """
        Every statement ends with `.`. A new statement started on a new line
        before the previous one was ended.
        """),
    _row("E008", "not a statement", """
        A statement without `-o` or `:-` must be a single fact, such as
        `location(R, s).` or `!id(R, 3).`. Guards and lists of facts only
        make sense in the body of a rule.
        """),
    _row("E009", "expression where a pattern is required", """
        The arguments of a fact in a rule body are patterns, and those of a
        top-level fact are values: variables, constants and literals only.
        Compute a value with a guard instead:
        `count(R, N), M = N - 1 -o count(R, M).`
        """),
    _row("E010", "number out of range", """
        Integers are 32-bit signed (-2147483648 to 2147483647); floats are
        IEEE binary32 and must be finite.
        """),
    # ------------------------------------------------------------ limits
    # (docs/language.md, "Limits": the front end refuses what the bytecode
    # cannot express, so whatever `rmrc check` accepts compiles)
    _row("E011", "expression nested too deeply", """
        An expression nests more than 200 operators deep, for example a sum
        of hundreds of terms or hundreds of `not`. Such a statement is not
        compiled. Compute the value in steps, binding each part to a variable
        with a guard: `Y1 = X + 1 + 1, Y = Y1 + 1 + 1`.
        """),
    _row("E012", "expression too deep for the evaluation stack", """
        The robots evaluate expressions on a stack of 48 values. A head fact
        pushes its arguments one after the other, and an operator whose
        right operand is itself a parenthesised expression keeps its left
        operand on the stack meanwhile, so `(X + (X + (X + ...)))` needs one
        value per level. Rewrite with left-nested operators
        (`X + X + X + ...` needs two) or bind parts to variables in guards.
        """),
    _row("E013", "comprehensions nested too deeply", """
        Comprehensions may nest 8 deep (a comprehension in the head of a
        comprehension counts one more). Split the work over several rules
        that derive intermediate facts.
        """),
    _row("E014", "too many arguments", """
        A fact or action has at most 32 arguments, the owner robot included.
        Group related values into several facts.
        """),
    _row("E015", "too many variables in a rule", """
        A rule, assertion or fact pattern uses more variables than the robots
        have registers (255, counting every comprehension's variables
        separately). Split the rule into several rules deriving intermediate
        facts.
        """),
    _row("E016", "include outside the project", """
        An `include` may name only files of the program's project (the
        directory of the file given on the command line, or the editor's
        workspace folder, and everything below it) and of the stdlib. Other
        directories must be named explicitly: `rmrc check --include-path DIR`
        (also `rmrc compile`). The file is not opened, so
        nothing of it is shown.
        """),
    _row("E017", "included file is not RMR source", """
        An included file is binary, not valid UTF-8, too large or not a
        regular file. Diagnostics name the file and show none of its
        contents.
        """),
    _row("E018", "program too large for the bytecode", """
        The program needs more predicates, constants, strings or goals than
        the bytecode can number (65,534 of each), or a deadline longer than
        2^32 milliseconds. Split the program, or use fewer distinct values.
        """),
    _row("E019", "statement too long", """
        A statement has more than 100,000 tokens (usually: a `.` is missing
        and the statement runs on). It is reported once and skipped up to
        its `.`; split long lists over several statements.
        """),
    # ------------------------------------------------------------ files
    _row("E020", "include file not found", """
        An `include "file.rmr".` names a file that does not exist. Paths are
        relative to the including file; the stdlib directory is searched
        next (for example `include "formation.rmr".`).
        """),
    _row("E021", "include cycle", """
        Files include each other in a cycle. Each file may be included once;
        remove one of the includes of the cycle.
        """),
    # ------------------------------------------------------------ declarations
    _row("E030", "unknown type", """
        A declaration names a type that does not exist. The types are
        `robot`, `int`, `float`, `bool`, `atom`, `area` and `string`.
        """),
    _row("E031", "duplicate declaration", """
        The same fact or action is declared twice with different kinds (a
        fact in one place and an action in another).
        """),
    _row("E032", "conflicting declaration", """
        The same name is declared twice with different signatures. A
        re-declaration is accepted only when it repeats the signature (as
        the thesis' Fig. 3.4 repeats the prelude's `moveto`).
        """),
    _row("E033", "invalid ensures clause", """
        The `ensures` clause of an action lists the facts its completion
        inserts. Each must be a fact (not an action) and may only use the
        parameters named in the declaration.
        """),
    _row("E034", "persistent and temporary uses conflict", """
        A predicate is persistent when it is written `!p(...)` in an initial
        fact or a rule head, temporary otherwise. The same predicate cannot
        be both: write `!` on every derivation of it, or on none. (In a body
        `!p(...)` only reads a temporary fact without consuming it.)
        """),
    # ------------------------------------------------------------ types
    _row("E040", "arity mismatch", """
        A fact or action is used with a different number of arguments than
        its declaration or its other uses.
        """),
    _row("E041", "type mismatch", """
        A value is used with two different types, for example an area in one
        use of a predicate and a number in another. The note points at the
        use that fixed the other type.
        """),
    _row("E042", "first argument is not a robot", """
        Every fact and action is owned by a robot: its first argument must be
        a robot (a variable or a robot constant such as `r1`).
        """),
    _row("E043", "undeclared action", """
        Actions must be declared with `type action name(...)` before they are
        used. Either the declaration comes later in the file, or the action
        belongs to a stdlib module that is not included.
        """),
    _row("E044", "action used as a fact", """
        An action is not stored in the fact database: it is handed to the
        robot and disappears. It cannot be matched in a rule body, be an
        initial fact, a goal, or a time assertion's start or finish. Match
        the fact its completion inserts (its `ensures` clause) instead.
        """),
    _row("E045", "unbound variable", """
        Range restriction: every variable of a rule's head, of a derived
        persistent fact and of a guard must be bound by a fact of the body
        (or by `X = expression` in the body). Otherwise the rule would have
        to invent a value.
        """),
    _row("E046", "free variable in a fact", """
        In a top-level fact or goal only the owner (first argument) may be a
        variable: it means "every robot". Any other variable would leave the
        fact's value undefined.
        """),
    _row("E047", "variable or constant expected", """
        Variables start with an uppercase letter or `_`; constants, types,
        predicate and action names with a lowercase letter. This position
        needs the other kind.
        """),
    _row("E048", "comprehension variable clash", """
        The variables listed in `{Vars | Body | Head}` are the ones the
        comprehension iterates over. Each must be new (not bound by the
        enclosing rule), listed once, and bound by the comprehension's body;
        other variables of that body must be bound by the enclosing rule.
        """),
    _row("E049", "type error in expression", """
        An operator is applied to values of the wrong type: arithmetic needs
        `int` or `float` operands of the same type, `and`/`or`/`not` need
        `bool`, and a guard must be a boolean expression.
        """),
    # ------------------------------------------------------------ assertions
    _row("E050", "invalid assertion start or finish", """
        In `assert(Start, Finish, Deadline, Violation)`, Start and Finish
        must be facts (not actions or expressions) owned by the same robot.
        """),
    _row("E051", "invalid assertion deadline", """
        The deadline of a time assertion is a positive number of seconds, or
        a variable bound by its Start fact.
        """),
    _row("E052", "invalid assertion violation", """
        The violation of a time assertion is an action or a fact, derived at
        the robot that owns Start when the deadline passes.
        """),
    # ------------------------------------------------------------ locality
    _row("E053", "body spans robots without a link", """
        A rule runs at one robot, the owner of its first body fact. It may
        read facts of another robot only through a link fact in the same
        body, such as `!edge(A, B)` or the runtime's `neighbor(A, B)`, so
        that the compiler can ship those facts along the link.
        """),
    _row("E055", "linear rule consumes another robot's fact", """
        A `-o` rule consumes the temporary facts it matches, but only at its
        home robot: a fact of another robot (reached through a link) is
        shipped as a copy and cannot be consumed. Read it with `!p(...)`,
        which matches without consuming, or move the rule to that robot.
        """),
    _row("E054", "rule without a body fact", """
        A rule runs at the robot that owns the first fact of its body, so its
        body must match at least one fact; a body of guards alone belongs to
        no robot.
        """),
    # ------------------------------------------------------------ warnings
    _row("W001", "derived but never used", """
        A rule derives this fact but no rule, goal or assertion ever reads
        it. That is fine for a result you only inspect; otherwise it may be
        a misspelling.
        """),
    _row("W002", "used but never derived", """
        A rule reads this fact but no initial fact, rule, action `ensures`
        clause or runtime sensor ever produces it, so the rule can never
        fire.
        """),
    _row("W003", "goal cannot be derived", """
        No rule head (directly or through an action's `ensures` clause) can
        produce a fact matching this goal, so it never changes rule priority.
        """),
    _row("W004", "duplicate declaration", """
        The same declaration appears twice with the same signature. The
        second one has no effect.
        """),
    _row("W005", "singleton variable", """
        A variable occurs only once in its rule, so it matches anything and
        is never used. Write `_` (or start its name with `_`) if that is
        what you mean.
        """),
    _row("W006", "empty program", """
        The file contains no statements.
        """),
    _row("W007", "float literal rounds to zero", """
        Floats are IEEE binary32, whose smallest positive value is about
        1.4e-45. A nonzero literal smaller than that, such as `1e-50`,
        becomes exactly 0.0. Write `0.0` if that is what you mean.
        """),
    # ------------------------------------------------------------ bytecode, targets (E1xx, owner: rmr/codegen)
    _row("E100", "not an RMR bytecode file", """
        The file does not start with the magic bytes `RMRB`. It is not a
        compiled `.rmrb` program (compile one with `rmrc compile`).
        """),
    _row("E101", "unsupported bytecode version", """
        The file was written for another version of the `.rmrb` format than
        this toolchain reads. Recompile the program from its source.
        """),
    _row("E102", "malformed bytecode header", """
        The fixed header is inconsistent: the file is shorter than its header
        or than the size the header records (truncated), or a header field
        has a value this format does not define.
        """),
    _row("E103", "bytecode checksum mismatch", """
        The CRC32 in the header does not match the file's contents: the file
        was damaged in transfer or storage. Recompile or copy it again.
        """),
    _row("E104", "invalid bytecode section layout", """
        A section's offset, size or row count is misaligned, overlaps another
        section or leaves the file, or a reserved field or flag bit is set.
        The message names the section and the byte offset.
        """),
    _row("E105", "invalid reference in bytecode", """
        A table row or instruction refers to a predicate, constant, string,
        goal, register, code range or data array that does not exist, or of
        the wrong kind. The message names the section and byte offset.
        """),
    _row("E106", "invalid type in bytecode", """
        A type code is unknown, or a constant, register or argument has a
        type that does not match the predicate it is used with.
        """),
    _row("E107", "invalid instruction", """
        The code contains an unknown opcode, a non-zero unused operand, an
        instruction out of place (e.g. a pattern outside a MATCH) or code
        that ends in the middle of an instruction sequence.
        """),
    _row("E108", "invalid register or stack use", """
        The code reads a register before binding it, binds one twice, or
        leaves the evaluation stack with the wrong number or types of values
        (the verifier checks the stack depth and types of all code).
        """),
    _row("E109", "invalid debug information", """
        The optional debug sections (names, source spans) are inconsistent
        with the program, e.g. one name per predicate is missing. Compile
        with `--no-debug` to leave them out.
        """),
    _row("E110", "program does not fit the target's program memory", """
        The compiled bytecode is larger than the memory the robot profile
        gives to programs (its flash times the profile's program share).
        Compile with `--no-debug`, simplify the program or pick a larger
        target with `--target`.
        """),
    _row("E111", "VM data does not fit the target's RAM", """
        The runtime's fixed data for this program (fact store, rule and
        assertion state, registers and stack) needs more RAM than the robot
        profile gives to the VM.
        """),
    _row("E112", "unknown or invalid robot profile", """
        `--target` names a profile that is not in `robots/`, or the profile
        file is not valid TOML with the required fields. The message lists
        the known profiles.
        """),
    _row("E113", "program exceeds a bytecode limit", """
        The program needs more than the format can express: more than 65534
        predicates, constants, strings or goals, more than 255 registers in a
        rule, more than 32 arguments, or an integer outside 32 bits.
        """),
    _row("E114", "rule cannot be localized", """
        A body fact belongs to a robot the rule's home robot reaches only
        through a third robot. The compiler ships facts along one link:
        add a link fact (`!edge(A, C)`) between the home robot and that
        robot, or split the rule in two.
        """),
    _row("E115", "cannot read or write file", """
        The compiler could not open an input file or write the output file
        (it does not exist, is a directory, or permission was denied).
        """),
    # ------------------------------------------------------------ signed bytecode (owner: rmr/net/auth.py)
    _row("E130", "bytecode is not signed", """
        A robot of a closed fleet (`rmr robot --trust FLEET`) runs only
        bytecode signed by the fleet's owner: compile it with
        `rmrc compile PROGRAM -o OUT.rmrb --sign FLEET/owner.key`, which
        writes the detached signature OUT.rmrb.sig beside it.
        """),
    _row("E131", "bytecode does not match its signature", """
        The .rmrb file was changed after it was signed, or its .sig file is
        not a bytecode signature. Compile and sign it again.
        """),
    _row("E132", "signed by a key the fleet does not trust", """
        The bytecode (or a robot's key) is not the one the fleet's roster
        names: bytecode must be signed by the fleet owner's key, and a robot
        must run with the key the roster has for its id.
        """),
    _row("E133", "invalid fleet roster", """
        The fleet directory's roster.json is missing, malformed, or its
        signature does not verify under its owner key (it was altered).
        Re-create it with `rmr fleet init` / `rmr fleet add`.
        """),
    _row("E134", "invalid key file", """
        A key file is missing, unreadable, or not an Ed25519 private key
        in PEM form (as `rmr fleet init` and `rmr fleet add` write them).
        """),
    _row("E116", "non-finite float constant in bytecode", """
        A float constant's binary32 word is a NaN or an infinity. The
        compiler never writes one (float literals are finite and arithmetic
        that overflows is a run-time error), so the file was altered.
        Recompile the program from its source.
        """),
    _row("E117", "firmware image does not fit the microcontroller", """
        `rmr firmware` linked the VM core, the host and the program for the
        chosen MCU, and the image needs more flash or RAM than the MCU has,
        or the program's plan and VM data do not fit the firmware's memory
        pool, or a host limit (pending events, fact arity) was exceeded.
        `rmr firmware size PROGRAM --mcu M` shows what each part takes.
        """),
    _row("E118", "cross compiler or emulator not installed", """
        `rmr firmware` needs the MCU's cross compiler and emulator: for
        cortex-m3 `arm-none-eabi-gcc` (Debian: gcc-arm-none-eabi,
        libnewlib-arm-none-eabi) and `qemu-system-arm`; for atmega328p
        `avr-gcc` (gcc-avr, avr-libc) and `simavr`.
        """),
    _row("E119", "firmware build or emulator run failed", """
        The cross compiler failed on the firmware sources, or the emulated
        MCU stopped without printing its final report (it crashed, hung past
        the time limit or its console was unreadable). The message shows the
        tool's last output. This is a bug in the firmware or the toolchain.
        """),
    # ------------------------------------------------------------ runtime, fleet (E2xx, owner: rmr/vm, rmr/fleet)
    _row("E200", "arithmetic error at run time", """
        An integer result left the 32-bit range, a float result left the
        binary32 range, or a number was divided by zero while a rule was
        matched or fired. The robot stops; the message names the rule.
        Guard the operation, e.g. `N < 2147483647, M = N + 1`.
        """),
    _row("E201", "cannot load the program", """
        The bytecode passed the verifier but uses something this VM or host
        cannot run (for example a rule whose body matches no fact).
        """),
    _row("E202", "fact store full", """
        Inserting a fact would exceed the robot's fact-store capacity (from
        its robot profile, or `--capacity`). Usually a rule derives new facts
        without end; the message names the rule that overflowed.
        """),
    _row("E203", "work budget exceeded", """
        Reacting to one event took more matching and firing steps than the
        per-event work budget (`--work-budget`). A program that never reaches
        quiescence, such as `p(R) -o p(R).`, is stopped here instead of
        hanging; the message names the rule.
        """),
    _row("E204", "area not in the world", """
        The program names an area that the world file does not define. Add
        it under `[areas]`, or run without a world file (then every area the
        program names exists).
        """),
    _row("E205", "host retracted a persistent fact", """
        Persistent facts are never removed; a host (sensor) may only
        retract temporary facts.
        """),
    _row("E206", "robot not in the fleet", """
        The program names a robot (such as `r5`) that the fleet does not
        have. Run with more robots (`--robots N` names them r1..rN) or name
        the fleet's robots in a scenario file.
        """),
    _row("E207", "invalid run configuration", """
        A run option or a field of the scenario or world file is invalid:
        for example `--loss 1` (a radio that loses everything delivers
        nothing), a negative latency, or an unreadable world file.
        """),
    _row("E250", "invalid transport configuration", """
        A distributed run's option is invalid: a fleet or robot name with
        characters other than letters, digits, `_` and `-`, a Zenoh
        endpoint that is not `PROTO/ADDRESS` (e.g. `tcp/127.0.0.1:7447`),
        or a Zenoh session that cannot be opened.
        """),
    _row("E251", "a robot process failed", """
        A robot process of a distributed run exited early or did not answer;
        the message shows the end of its log.
        """),
    _row("E252", "the distributed fleet did not become quiescent", """
        The robot processes were still busy (events pending or messages in
        flight) when the wall-clock limit (`--until`) passed; the result
        shows their state at that moment.
        """),
    _row("E208", "too many messages in flight on one link", """
        More fact messages from one robot to another were sent and not yet
        acknowledged than the per-link limit allows (`--max-in-flight-link`,
        `[limits] in_flight_per_link`, default 1024). Usually rules that
        send copies of a fact faster than they are consumed (equal values
        never merged); the message names the busiest links and predicates.
        """),
    _row("E209", "too many messages in flight in the fleet", """
        More fact messages were in flight in the whole fleet than the limit
        allows (`--max-in-flight`, `[limits] in_flight`, default 16 384 +
        64 per robot). Each robot's store may stay small while the messages
        multiply; the message names the busiest links and predicates.
        """),
    _row("E210", "too many firings at one virtual instant", """
        The fleet fired more rules at one virtual millisecond than the limit
        allows (`--max-firings-per-instant`, `[limits] firings_per_instant`,
        default 100 000 + 1 000 per robot). Growth at one instant (latency 0,
        facts sent to oneself) is never bounded by `--until`; this is. The
        message names the robots that fired most and the predicates they
        produced.
        """),
    _row("E211", "wall-clock budget exceeded", """
        The run took more wall-clock time than its budget (`--wall-limit`,
        `[limits] wall_seconds`, default 600 s). The message gives the
        virtual time reached and the robots that fired most.
        """),
    _row("E230", "VM engine not available", """
        `rmr run --engine c` asks for the C VM, but the extension
        `rmr.vm._cvm` was not built when rmr was installed (no C compiler
        was found). Install gcc and reinstall (`pip install -e .`), or run
        with `--engine py` (the reference VM, same results, slower).
        """),
    _row("E231", "program does not fit the C VM", """
        The C VM keeps everything in one arena sized from the program and
        the fact-store capacity; the program needs more than the arena
        holds, or exceeds one of the C VM's fixed limits (indexes per
        predicate, pattern depth). The message names the limit. Give the
        robot a larger arena (a profile with more RAM) or a smaller
        capacity, or run with `--engine py`.
        """),
    _row("W200", "action not implemented by the host", """
        The logical fleet simulates the stdlib's actions (`moveto`). Any
        other action, such as the thesis' `broadcast(A)`, is recorded in the
        run's actions and never completes, so nothing it `ensures` is
        inserted and a goal it would reach stays open (`rmr run --strict`
        fails on it).
        """),
    # ------------------------------------------------------------ scenarios, simulation (E3xx, owner: rmr/sim)
    _row("E300", "unreadable scenario file", """
        A scenario file must be UTF-8 TOML. The message gives the line and
        column where the TOML syntax went wrong.
        """),
    _row("E301", "unknown scenario key", """
        The scenario has a table or key the simulator does not know, often
        a misspelling. The message lists the keys that table accepts.
        """),
    _row("E302", "missing scenario field", """
        A required table or key is missing: `[arena]` with `width` and
        `height`, `[robots]` with `count` (or `positions` for explicit
        placement).
        """),
    _row("E303", "invalid scenario value", """
        A value has the wrong type or is out of range: sizes and ranges are
        positive numbers in metres, rates in Hz, `loss` is a probability in
        [0, 1) (a radio that loses every message delivers nothing), `seed`
        is an integer from 0 to 2^63 - 1, `count` an integer from 1.
        """),
    _row("E304", "invalid scenario geometry", """
        An obstacle, area or region is malformed: `rect = [x0, y0, x1, y1]`
        needs x0 < x1 and y0 < y1, a `polygon` needs at least three points
        and an area, a circle needs `center = [x, y]` and a positive
        `radius`, and all of them must lie inside the arena.
        """),
    _row("E305", "invalid or unknown area", """
        Area names are RMR constants (a lowercase letter first), and a
        placement `area = "NAME"` must name an area of the scenario.
        """),
    _row("E306", "robots cannot be placed", """
        The initial placement is not collision-free (robots closer than two
        radii, or overlapping an obstacle or the wall), or the simulator
        could not find a random collision-free and connected placement
        (thesis §4.2.1) for that many robots in the region. Enlarge the
        region, reduce `count`, or give explicit positions.
        """),
    _row("E307", "unknown robot profile", """
        `[robots] profile` names no robot profile in `robots/*.toml`.
        """),
    _row("E308", "fleet does not fit the scenario", """
        The command line asks for a fleet the scenario cannot give: for
        example `--robots N` when the scenario places its robots at explicit
        positions (a grid or random placement can place any number that
        fits). Edit `[robots]` in the scenario, or drop `--robots`.
        """),
    _row("E309", "scenario beyond the simulator's limits", """
        The scenario asks for more than the physical simulator runs: more
        than 20 000 robots (`[robots] count`, `positions` or `--robots`), or
        a planning grid beyond 4096 x 4096. The limits keep a run's memory
        and start-up bounded (docs/simulation.md, Limits); the logical
        fleet (no `--world` scenario) runs up to 100 000 robots.
        """),
    # ------------------------------------------------------------ formation (E4xx, owner: rmr/formation)
    _row("E400", "formation: no robot heard", """
        A robot running `form_circle` heard no other robot's hello within the
        active range (the smaller of the radio and sensing ranges) during the
        network construction (Algorithm 1, 1.5 s). Either the robot is
        isolated, which the thesis' connected-configuration assumption
        (§4.2.1) rules out, or the radio lost every message. The action
        fails at that robot.
        """),
    _row("E401", "formation: no agreement", """
        The robots running `form_circle` did not agree on their common
        knowledge (hull, bitmaps, leader) within `agree_timeout` (30 s): the
        leader's echo waves never came back unanimous. Causes: a network
        that is not connected within the active range, robots that started
        the action more than about a second apart, or a radio that loses
        most messages.
        """),
    _row("E402", "formation: no room on the circle", """
        The agreed circle (Algorithm 4) has fewer robot positions than the
        exact count n of robots: the estimate n-hat = min(FM, gamma * area)
        fell below n. This is what the thesis' parameters (k = 4 bitmaps,
        no margin) do about half the time; the defaults (k = 64, l = 32, a
        3-sigma margin, the dilated hull) make it rare. Choose larger `k` or
        `fm_margin` in the action's options. Also: no place on the robots'
        map (the arena's walls and static obstacles) has room for a circle
        of n robots; the robots first move the agreed circle to the nearest
        place with room and shrink it down to n positions, alike at every
        robot, and fail at once only when even that does not fit.
        """),
    _row("E403", "formation: not formed in time", """
        A formation action ran longer than its `max_time` (form_circle
        600 s, form_shape and form_line 180 s) without every robot of the
        group in place, or, for form_circle, the circle was not formed
        within `move_time` + `per_robot` x n seconds (60 s + 6 s per robot)
        of the agreement: robots that cannot reach or even out the circle
        say so long before a run's time limit. The message says which phase
        it was in and how many robots were known to have settled.
        """),
    _row("E404", "formation: invalid arguments", """
        A formation action was started with arguments it cannot use: an
        unknown shape (form_shape knows rectangle, triangle, rhombus and
        line), a side or spacing smaller than a robot's diameter, or a value
        that is not a number.
        """),
    _row("E405", "native action raised an exception", """
        The robot-side code of a native action (`form_circle`, `form_shape`,
        `form_line`, or one a package registers) raised an exception when it
        was created or at one of its ticks. The host stops the robot and
        fails that action at that robot, with the exception's type and text
        in the reason; the rest of the run goes on. This is a bug in the
        native: report it with the scenario and the seed.
        """),
    # ------------------------------------------------------------ verification (E5xx, owner: rmr/verify)
    _row("E500", "a run never reaches quiescence", """
        `rmrc verify` found an infinite run: a cycle of states the fleet can
        repeat forever (a livelock, such as two rules that undo each other,
        or a message bounced between robots without end). The counterexample
        is a lasso: the steps up to the cycle, then the cycle.
        """),
    _row("E501", "a runtime error is reachable", """
        Some order of firings, deliveries and completions makes a robot stop
        with a runtime error (E200 arithmetic, E202 fact store full). The
        counterexample is the shortest such run; replay it with
        `rmr run --replay-choices`.
        """),
    _row("E502", "deadlock: a robot waits for a message", """
        A run ends (nothing can fire, nothing is in flight) with a robot
        holding the temporary facts of a rule whose remaining body fact only
        another robot or an action could give it. Nobody can still send it:
        docs/verification.md gives the precise definition.
        """),
    _row("E503", "a time assertion can be violated", """
        Some order of events lets the assertion's deadline pass before its
        Finish fact is inserted. Action durations come from the world
        (`moveto`) or `--action-time NAME=MIN..MAX`.
        """),
    _row("E504", "an --always property fails", """
        A reachable state breaks the property given with `--always`. The
        counterexample is a shortest run to such a state.
        """),
    _row("E505", "an --eventually property fails", """
        Some maximal run (one that ends, or one that loops forever) never
        reaches a state where the `--eventually` property holds.
        """),
    _row("E506", "invalid property", """
        An `--always` or `--eventually` property is not a rule body in RMR
        syntax: fact patterns and guards separated by commas, optionally
        preceded by `not`, e.g. `--always 'not p(r1, X)'` or
        `--eventually 'done(R)'`.
        """),
    _row("E507", "invalid verify option", """
        An option of `rmrc verify` is out of range or malformed, such as
        `--action-time moveto=5..2` (write NAME=MIN..MAX in seconds, MIN <=
        MAX), a non-positive `--max-states`, or a fleet of no robots.
        """),
    _row("E508", "choice file does not fit", """
        `rmr run --replay-choices FILE` could not replay the run: the file is
        not a choice file `rmrc verify` wrote, or one of its steps is not
        possible (the program, the fleet or the world differs from the one
        it was checked with). The message names the first step that failed.
        """),
    _row("W500", "goal reached on no run", """
        `rmrc verify` explored the runs (within its bounds) and none of them
        reaches this goal at every robot it applies to.
        """),
    _row("W501", "exploration cut by the bounds", """
        The checker stopped at `--max-states` or `--max-depth` before it had
        seen every state, so a pass means only "no violation within the
        bounds". Raise the bounds, or reduce the fleet.
        """),
    _row("W502", "goal reached on some runs only", """
        Some maximal run reaches the goal and some other run ends (or loops)
        without it. The counterexample shows a run that misses it.
        """),
]}


def lookup(code: str) -> Code:
    return CODES[code]
