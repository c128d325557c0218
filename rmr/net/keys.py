"""The Zenoh key-expression layout of a fleet, defined once.

    rmr/<fleet>/<robot>/in           datagrams for the robot (data and acks)
    rmr/<fleet>/<robot>/action       actions the robot starts (bridge driver)
    rmr/<fleet>/<robot>/done         action completions for the robot
    rmr/<fleet>/<robot>/sense        sensed facts inserted/retracted at the robot
    rmr/<fleet>/<robot>/status       the robot's progress (launcher's quiescence)
    rmr/<fleet>/<robot>/state        queryable: the robot's final state
    rmr/<fleet>/<robot>/beat         signed heartbeats: a closed fleet's membership
    rmr/<fleet>/sched                the scheduler's claims and grants (scheduler.py)
    rmr/<fleet>/alive/<robot>        liveliness token: membership
    rmr/<fleet>/control              fleet-wide commands (stop)

Fleet and robot names are restricted to [A-Za-z0-9_-] so that no name can
contain a key-expression wildcard or separator.
"""

from __future__ import annotations

import re

NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def check_name(kind: str, name: str) -> str:
    if not NAME.match(name):
        raise ValueError(f"{kind} name {name!r} must be 1-64 characters of "
                         "letters, digits, '_' and '-'")
    return name


def inbox(fleet: str, robot: str) -> str:
    return f"rmr/{fleet}/{robot}/in"


def action(fleet: str, robot: str) -> str:
    return f"rmr/{fleet}/{robot}/action"


def done(fleet: str, robot: str) -> str:
    return f"rmr/{fleet}/{robot}/done"


def sense(fleet: str, robot: str) -> str:
    return f"rmr/{fleet}/{robot}/sense"


def status(fleet: str, robot: str = "*") -> str:
    return f"rmr/{fleet}/{robot}/status"


def state(fleet: str, robot: str) -> str:
    return f"rmr/{fleet}/{robot}/state"


def beat(fleet: str, robot: str = "*") -> str:
    return f"rmr/{fleet}/{robot}/beat"


def sched(fleet: str) -> str:
    return f"rmr/{fleet}/sched"


def alive(fleet: str, robot: str = "*") -> str:
    return f"rmr/{fleet}/alive/{robot}"


def control(fleet: str) -> str:
    return f"rmr/{fleet}/control"


def robot_of(key: str) -> str:
    """The last segment of a liveliness or per-robot key."""
    return str(key).rstrip("/").split("/")[-1]
