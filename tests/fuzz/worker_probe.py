"""A stand-in fuzzer for the worker's own tests (test_worker.py): its input
is a command saying what one() does. Not a `fuzz_*` module, so no campaign
runs it."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from tests.fuzz import Finding

NAME = "worker_probe"
PREPARED = []


def prepare() -> None:
    """Burns CPU once, in the parent: not charged to any input."""
    t = time.process_time()
    while time.process_time() - t < float(os.environ.get("RMR_PROBE_PREPARE_CPU", "0")):
        pass
    PREPARED.append(os.getpid())


def seeds() -> list[bytes]:
    return [b"ok"]


def one(data: bytes):
    cmd, _, arg = data.decode().partition(" ")
    if cmd == "ok":
        return ("ok", tuple(PREPARED))              # the parent's pid if prepared there
    if cmd == "spin":                                # CPU in this process
        t = time.process_time()
        while time.process_time() - t < float(arg):
            pass
    elif cmd == "child":                             # CPU in a child process, waited for
        subprocess.run([sys.executable, "-c", "import time\nt=time.process_time()\n"
                        f"while time.process_time()-t<{float(arg)}: pass"], check=True)
    elif cmd == "sleep":                             # wall time, no CPU
        time.sleep(float(arg))
    elif cmd == "once":                              # a finding only the first time
        marker = Path(arg)
        if not marker.exists():
            marker.write_text("seen")
            raise Finding("oracle", "first time only", "once")
    elif cmd == "always":
        raise Finding("oracle", "every time", "always")
    return (cmd,)
