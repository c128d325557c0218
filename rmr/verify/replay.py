"""Choice files, and replaying one run of the model exactly.

A choice file (JSON) names the program, the fleet, the world and the
action times the run was checked with, and lists its steps in order:

    {"fire": "r1", "draws": [1, 0]}    r1 fires; its VM's PRNG returns these
    {"deliver": ["r1", "r2"]}          the oldest message r1 -> r2 arrives
    {"complete": "r1", "index": 0, "action": "moveto(r1, t)"}
    {"timer": "r1"}                    r1's due deadlines fire
    {"tick_ms": 10000}                 the clock advances to 10 s

Replaying runs the same VMs with a `ChoiceScript` as each robot's PRNG,
so every draw of `select_one_rule` is the recorded one; a step that does
not fit (a rule that is not there, a draw out of range, a message that
is not in flight) is an error, never a silent divergence.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from rmr.fleet.fleet import Fleet, RobotReport, RunResult, unimplemented_warning
from rmr.verify.model import ChoiceMismatch, Model, ModelConfig, State

FORMAT = "rmr-choices/1"


class ChoiceFileError(ValueError):
    """An unreadable choice file, or one that does not fit the program (E508)."""


def label_to_step(label: tuple, state: State | None = None, program=None) -> dict:
    kind = label[0]
    if kind == "fire":
        return {"fire": label[1], "draws": list(label[2])}
    if kind == "deliver":
        return {"deliver": [label[1], label[2]]}
    if kind == "complete":
        step = {"complete": label[1], "index": label[2]}
        if state is not None and program is not None:
            a = state.actions[label[2]]
            step["action"] = program.fact_text(a.pred, a.args)
        return step
    if kind == "timer":
        return {"timer": label[1]}
    return {"tick_ms": label[1]}


def step_to_label(step) -> tuple:
    if not isinstance(step, dict):
        raise ChoiceFileError(f"a step is an object, not {step!r}")
    try:
        if "fire" in step:
            draws = step.get("draws", [])
            if not all(isinstance(d, int) and not isinstance(d, bool) for d in draws):
                raise ChoiceFileError(f"draws are integers: {step!r}")
            return ("fire", str(step["fire"]), tuple(draws))
        if "deliver" in step:
            src, dst = step["deliver"]
            return ("deliver", str(src), str(dst))
        if "complete" in step:
            return ("complete", str(step["complete"]), int(step["index"]))
        if "timer" in step:
            return ("timer", str(step["timer"]))
        if "tick_ms" in step:
            return ("tick", int(step["tick_ms"]))
    except (TypeError, ValueError, KeyError, OverflowError):
        raise ChoiceFileError(f"malformed step {step!r}") from None
    raise ChoiceFileError(f"unknown step {step!r}")


def write_choices(path: str, program_path: str, config: ModelConfig, steps: list[dict],
                  violation: dict | None, world_path: str | None = None) -> None:
    data = {"format": FORMAT, "program": program_path, "robots": list(config.robots),
            "world": world_path, "capacity": config.capacity,
            "action_time": {k: [lo, hi] for k, (lo, hi) in config.action_time.items()},
            "violation": violation, "steps": steps}
    Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def read_choices(path: str) -> dict:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as e:
        raise ChoiceFileError(f"cannot read choice file {path}: {e.strerror}") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ChoiceFileError(f"{path}: not a JSON choice file: {e}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ChoiceFileError(f"{path}: not an {FORMAT} choice file")
    if not isinstance(data.get("steps"), list) or not isinstance(data.get("robots"), list):
        raise ChoiceFileError(f"{path}: a choice file lists `robots` and `steps`")
    if not all(isinstance(r, str) and r for r in data["robots"]) or not data["robots"]:
        raise ChoiceFileError(f"{path}: `robots` is a list of robot names")
    if data.get("world") is not None and not isinstance(data["world"], str):
        raise ChoiceFileError(f"{path}: `world` is the path of a world file, or null")
    cap = data.get("capacity")
    if cap is not None and (not isinstance(cap, int) or isinstance(cap, bool) or cap < 1):
        raise ChoiceFileError(f"{path}: `capacity` is a positive number of facts")
    at = data.get("action_time") or {}
    try:
        data["action_time"] = {str(k): (int(v[0]), int(v[1])) for k, v in at.items()}
        if any(lo < 0 or hi < lo for lo, hi in data["action_time"].values()):
            raise ValueError
    except (TypeError, ValueError, IndexError, AttributeError, OverflowError):
        raise ChoiceFileError(f"{path}: `action_time` maps names to [min_ms, max_ms]") from None
    return data


@dataclass
class Replay:
    result: RunResult
    state: State
    records: list[dict]


def replay(program, config: ModelConfig, labels: list[tuple], trace=None) -> Replay:
    """Run `labels` from the initial state; every record also goes to `trace`."""
    clock = {"now": 0}
    records: list[dict] = []
    actions: dict[str, list[dict]] = {r: [] for r in config.robots}
    counts = {"sent": 0, "delivered": 0}
    seqs: dict[tuple, int] = {}
    warned: list[str] = []

    def emit(record: dict) -> None:
        rec = {"t": clock["now"] / 1000, **record}
        records.append(rec)
        if trace:
            trace(rec)

    def log(record: dict, state) -> None:
        kind = record["event"]
        if kind == "action_start":
            actions[record["robot"]].append({"t": clock["now"] / 1000,
                                             "action": record["action"]})
            if not record["hosted"]:
                name = record["action"].split("(")[0]
                msg = unimplemented_warning(name, Fleet.HOST_NAME)
                if msg not in warned:
                    warned.append(msg)
            return
        if kind in ("send", "deliver"):
            link = (record["robot"], record["to"], kind)
            record = {**record, "seq": seqs.get(link, 0)}     # FIFO: the n-th sent, delivered
            seqs[link] = record["seq"] + 1
            counts["sent" if kind == "send" else "delivered"] += 1
        emit(record)

    def observe(rid: str):
        return lambda kind, **fields: emit({"event": kind, "robot": rid, **fields})

    model = Model(program, config, observe=observe, log=log)
    state = model.initial()
    for n, label in enumerate(labels, 1):
        enabled = model.labels(state)
        if label not in enabled:
            raise ChoiceFileError(f"step {n} ({_describe(label)}) is not possible in the "
                                  "state the run has reached: the choice file does not fit "
                                  "this program and fleet")
        try:
            if label[0] == "tick":
                clock["now"] = label[1]
            state = model.apply(state, label)
        except ChoiceMismatch as e:
            raise ChoiceFileError(f"step {n} ({_describe(label)}): {e}") from None
    robots = [RobotReport(r, vm.facts(), actions[r], vm.firings, vm.fault)
              for r, vm in state.vms.items()]
    assertions = []
    for a in program.assertions:
        vms = state.vms.values()
        assertions.append({"assertion": a.where.name, "line": a.where.line,
                           "text": a.where.text,
                           "met": sum(vm.assertion_counts[a.id].met for vm in vms),
                           "violated": sum(vm.assertion_counts[a.id].violated for vm in vms),
                           "pending": sum(vm.assertion_counts[a.id].armed for vm in vms)})
    network = {"sent": counts["sent"], "delivered": counts["delivered"], "datagrams": 0,
               "lost": 0, "duplicated": 0, "retransmitted": 0, "duplicates_dropped": 0,
               "acks": 0}
    result = RunResult(0, robots, assertions, network, state.now, warned, len(labels),
                       state.faulted())
    return Replay(result, state, records)


def _describe(label: tuple) -> str:
    kind = label[0]
    if kind == "fire":
        return f"{label[1]} fires with draws {list(label[2])}"
    if kind == "deliver":
        return f"deliver {label[1]} -> {label[2]}"
    if kind == "complete":
        return f"{label[1]} completes action {label[2]}"
    if kind == "timer":
        return f"{label[1]}'s timers"
    return f"clock to {label[1]} ms"
