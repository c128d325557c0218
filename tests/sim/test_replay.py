import re
import shutil
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

from rmr.sim.motion import Navigator, Simulation
from rmr.sim.planning import scenario_grid
from rmr.sim.radio import MessagePool
from rmr.sim.replay import ROBOT_RGB, Recorder, write_replay
from rmr.sim.scenario import load_scenario, shipped_scenario
from rmr.sim.world import World


def find_chromium():
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        p = shutil.which(name)
        if p:
            return p
    for p in ("/usr/bin/chromium", "/usr/lib/chromium/chromium"):
        if Path(p).exists():
            return p
    return None


def chromium(args, tmp_path, timeout=120):
    exe = find_chromium()
    if exe is None:
        pytest.skip("chromium not found (install Debian's `chromium`; .ci/run does)")
    base = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}", "--window-size=760,900",
            "--virtual-time-budget=4000"]
    return subprocess.run(base + args, capture_output=True, text=True, timeout=timeout)


def read_png(path: Path) -> np.ndarray:
    """8-bit RGB/RGBA, non-interlaced PNG -> (h, w, channels)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0
            ch = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = w * ch
    out = bytearray(h * stride)
    prev = bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)]
        if f == 0:
            cur = bytearray(line)
        elif f == 2:
            cur = bytearray((np.frombuffer(line, np.uint8) + np.frombuffer(bytes(prev), np.uint8))
                            .astype(np.uint8).tobytes())
        else:
            cur = bytearray(stride)
            for x in range(stride):
                a = cur[x - ch] if x >= ch else 0
                b = prev[x]
                c = prev[x - ch] if x >= ch else 0
                if f == 1:
                    pr = a
                elif f == 3:
                    pr = (a + b) >> 1
                else:
                    pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                    pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                cur[x] = (line[x] + pr) & 0xFF
        out[y * stride:(y + 1) * stride] = cur
        prev = cur
    return np.frombuffer(bytes(out), np.uint8).reshape(h, w, ch)


@pytest.fixture(scope="module")
def replay_file(tmp_path_factory):
    sc = load_scenario(shipped_scenario("corridor"))
    world = World(sc)
    nav = Navigator(world, scenario_grid(sc))
    t = sc.areas["t"].anchor()
    for i in range(sc.count):
        nav.goto(i, (t[0], t[1] - 0.3 + 0.12 * i))
    rec = Recorder(sc, every=3)
    radio = MessagePool(sc.radio, sc.count, seed=1)
    sim = Simulation(world, nav, rec)
    for k in range(120):
        if k % 30 == 0:
            radio.send(world.time, k // 30 % sc.count, None, "hello", 40)
        sim.step()
        for d in radio.deliver(world.time, world.pose):
            rec.message(d.message.sent_at, d.at, d.message.src, d.receiver)
    path = tmp_path_factory.mktemp("replay") / "corridor.html"
    write_replay(path, rec.recording(contacts=world.contacts_robot))
    return path, sc.count


def test_replay_is_self_contained(replay_file):
    path, _ = replay_file
    page = path.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)
    assert "fetch(" not in page and "XMLHttpRequest" not in page
    for part in ('id="arena"', 'id="slider"', 'id="play"', 'id="status"'):
        assert part in page


def test_headless_chromium_draws_robots(replay_file, tmp_path):
    path, count = replay_file
    done = chromium(["--dump-dom", path.as_uri() + "?frame=10"], tmp_path)
    m = re.search(r'id="status">([^<]*)<', done.stdout)
    assert m, done.stderr[-2000:]
    status = dict(kv.split("=") for kv in m.group(1).split())
    assert int(status["robots"]) == count
    # each robot is a disc of 0.07 m at ~466 px/m: about 3.3 px radius... at least some pixels
    assert int(status["robot_px"]) >= count * 20
    assert float(status["t"]) > 0

    shot = tmp_path / "replay.png"
    chromium([f"--screenshot={shot}", path.as_uri() + "?frame=10"], tmp_path)
    assert shot.exists() and shot.stat().st_size > 1000
    img = read_png(shot)
    red = (img[:, :, 0] == ROBOT_RGB[0]) & (img[:, :, 1] == ROBOT_RGB[1]) & (img[:, :, 2] == ROBOT_RGB[2])
    assert red.sum() >= count * 20
