"""The replay viewer (rmr/sim/replay.py) in headless Chromium, driven over
the DevTools protocol (chromium_cdp.py): real replays of `rmr run --view`
(the corridor of Fig. 3.10 and the uniform circle of chapter 4), judged by
screenshots with the overlays on and off, a scripted click on a robot that
opens the inspector, zoom and pan, single steps and play speed, and a
synthetic 1,000-robot minute (bench/bench_replay.py measures its load time)."""

from __future__ import annotations

import json
import re
import struct
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from chromium_cdp import Browser, find_chromium
from rmr.cli.rmr import rmr
from rmr.sim.replay import ROBOT_RGB

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "samples"
ALL_OFF = "trails,paths,fov,messages,links,circle,gabriel,labels"

pytestmark = pytest.mark.skipif(find_chromium() is None,
                                reason="chromium not found (.ci/run installs Debian's chromium)")


def read_png(path: Path) -> np.ndarray:
    """8-bit RGB/RGBA, non-interlaced PNG -> (h, w, channels)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat = 8, b""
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
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, w * ch + 1)
    out = np.zeros((h, w * ch), np.int32)
    prev = np.zeros(w * ch, np.int32)
    for y in range(h):
        f, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        if f == 0:
            cur = line
        elif f == 2:
            cur = (line + prev) & 0xFF
        else:                                   # Sub, Average, Paeth: left to right
            cur = np.zeros_like(line)
            for x in range(w * ch):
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
        out[y] = cur
        prev = cur
    return out.reshape(h, w, ch)[:, :, :3].astype(np.uint8)


def near(img: np.ndarray, rgb, tol: int = 12) -> np.ndarray:
    return (np.abs(img.astype(int) - np.array(rgb)).max(axis=2) <= tol)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("replays")
    made = {}
    for name, program, world in (("corridor", "corridor.rmr", "corridor.toml"),
                                 ("circle", "uniform_circle.rmr", "circle.toml")):
        page, trace = out / f"{name}.html", out / f"{name}.jsonl"
        r = CliRunner().invoke(rmr, ["run", str(SAMPLES / program), "--world", str(SAMPLES / world),
                                     "--view", str(page), "--trace", str(trace)])
        assert r.exit_code == 0, r.output
        made[name] = (page, [json.loads(line) for line in trace.read_text().splitlines()])
    return made


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    b = Browser(tmp_path_factory.mktemp("chromium") / "profile")
    yield b
    b.close()


def canvas_box(browser) -> dict:
    return json.loads(browser.eval(
        "JSON.stringify(document.getElementById('arena').getBoundingClientRect())"))


def shot(browser, path: Path) -> tuple[np.ndarray, dict]:
    """The canvas only, as pixels (the page is drawn at device scale 1)."""
    browser.screenshot(path)
    img, box = read_png(path), canvas_box(browser)
    x, y = round(box["left"]) + 1, round(box["top"]) + 1           # inside the CSS border
    return img[y:y + round(box["height"]) - 2, x:x + round(box["width"]) - 2], box


def test_replay_is_self_contained(runs, browser):
    page, _ = runs["corridor"]
    text = page.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert "fetch(" not in text and "XMLHttpRequest" not in text and "import(" not in text
    browser.call("Network.enable", session=True)
    browser.events.clear()
    browser.open(page.as_uri())
    urls = [e["params"]["request"]["url"] for e in browser.events
            if e.get("method") == "Network.requestWillBeSent"]
    browser.call("Network.disable", session=True)
    assert urls and all(u.startswith(("file:", "data:")) for u in urls), urls


def test_no_debug_text_and_a_legend_and_scale(runs, browser):
    page, _ = runs["corridor"]
    browser.open(page.as_uri() + "?frame=50")
    body = browser.eval("document.body.innerText")
    assert "robot_px" not in body and "frame=" not in body
    legend = browser.eval("[...document.querySelectorAll('#legend li')].map(l => l.innerText)")
    for entry in ("robot", "trail", "planned path", "field of view", "radio message",
                  "radio link", "formation target circle", "Gabriel network", "obstacle"):
        assert any(entry in e for e in legend), (entry, legend)
    drawn = browser.eval("replay.drawn")
    # the bar is a round length in metres and as long on screen as it says
    assert drawn["scale_m"] in (0.1, 0.2, 0.5, 1, 2, 5, 10)
    px_per_m = browser.eval("replay.zoom") * (720 - 20) / 1.5
    assert drawn["scale_px"] == pytest.approx(drawn["scale_m"] * px_per_m, rel=1e-6)


@pytest.mark.parametrize("frame", [0, 120, 100_000])
def test_screenshots_with_overlays_on_and_off(runs, browser, tmp_path, frame):
    page, _ = runs["corridor"]
    browser.open(page.as_uri() + f"?frame={frame}")
    on, _ = shot(browser, tmp_path / f"on-{frame}.png")
    assert browser.eval("replay.drawn.labels") == 6
    browser.open(page.as_uri() + f"?frame={frame}&off={ALL_OFF}")
    off, _ = shot(browser, tmp_path / f"off-{frame}.png")
    for img in (on, off):                        # six discs of 0.07 m at ~467 px/m
        assert near(img, ROBOT_RGB, 0).sum() >= 6 * 2500
    fov = near(on, (255, 235, 219), 10) | near(on, (232, 210, 205), 14)   # over white / area
    assert fov.sum() > 6 * 300 and near(off, (255, 235, 219), 10).sum() < fov.sum() / 100
    assert (np.abs(on.astype(int) - off.astype(int)).max(axis=2) > 30).sum() > 6 * 300


def test_formation_overlays_target_circle_and_gabriel_network(runs, browser, tmp_path):
    page, _ = runs["circle"]
    frames = browser.open(page.as_uri() + "?frame=100000") and browser.eval("replay.frames")
    drawn = browser.eval("replay.drawn")
    assert drawn["circles"] == 1 and drawn["gabriel"] >= 7      # 8 robots: a connected network
    on, _ = shot(browser, tmp_path / "circle-on.png")
    pink, cyan = near(on, (228, 126, 197), 20).sum(), near(on, (37, 192, 208), 20).sum()
    assert pink > 80 and cyan > 200            # the circle runs mostly under the robots by now
    browser.open(page.as_uri() + "?frame=100000&off=circle,gabriel")
    off, _ = shot(browser, tmp_path / "circle-off.png")
    assert near(off, (228, 126, 197), 20).sum() < pink / 20
    assert near(off, (37, 192, 208), 20).sum() < cyan / 20
    assert frames > 100
    browser.open(page.as_uri() + "?frame=0")
    assert browser.eval("replay.drawn.circles") == 0              # not agreed yet at t = 0


def test_drawing_is_clipped_to_the_arena(runs, browser, tmp_path):
    """At the last frame robots stand at the wall of t, their fields of view
    reaching past it: nothing may be drawn in the margin around the arena."""
    page, _ = runs["corridor"]
    browser.open(page.as_uri() + "?frame=100000&on=links")
    img, box = shot(browser, tmp_path / "last.png")
    h, w, _ = img.shape
    pad, edge = 10, 2                             # the arena's 2 px border straddles its edge
    margin = np.ones((h, w), bool)
    margin[pad - edge:h - pad + edge, pad - edge:w - pad + edge] = False
    assert near(img, (255, 255, 255), 0)[margin].all()


def facts_at(trace: list[dict], robot: str, t: float) -> list[str]:
    held: dict[str, int] = {}
    for e in trace:
        if e.get("robot") != robot or e["t"] > t + 5e-4:
            continue
        if e["event"] == "insert":
            held[e["fact"]] = held.get(e["fact"], 0) + 1
        elif e["event"] == "remove":
            held[e["fact"]] -= 1
            if not held[e["fact"]]:
                del held[e["fact"]]
    return sorted(held)


@pytest.mark.parametrize("frame,robot", [(40, "r3"), (400, "r5")])
def test_click_opens_the_inspector_with_the_robots_facts(runs, browser, frame, robot):
    page, trace = runs["corridor"]
    browser.open(page.as_uri() + f"?frame={frame}")
    assert browser.eval("document.getElementById('inspector').hidden")
    x, y = browser.eval(f"replay.robotPixel('{robot}')")
    box = canvas_box(browser)
    browser.click(box["left"] + 1 + x, box["top"] + 1 + y)
    assert browser.eval("replay.selected") == robot
    assert not browser.eval("document.getElementById('inspector').hidden")
    assert browser.eval("document.getElementById('inspected').textContent") == robot
    shown = browser.eval("[...document.querySelectorAll('#facts li')].map(li => li.textContent)")
    t = browser.eval("replay.t")
    assert sorted(shown) == facts_at(trace, robot, t) and shown
    text = browser.eval("document.getElementById('inspector').innerText")
    assert f"started moveto({robot}, line)" in text
    browser.eval("document.getElementById('fwd').click()")          # follows the time
    assert browser.eval("replay.frame") == frame + 1
    browser.eval("document.getElementById('close').click()")
    assert browser.eval("document.getElementById('inspector').hidden")


def test_zoom_about_the_cursor_and_pan(runs, browser):
    page, _ = runs["corridor"]
    browser.open(page.as_uri() + "?frame=60")
    box = canvas_box(browser)
    x, y = browser.eval("replay.robotPixel('r2')")
    before = browser.eval("replay.drawn.scale_m")
    browser.wheel(box["left"] + 1 + x, box["top"] + 1 + y, -240)
    browser.wheel(box["left"] + 1 + x, box["top"] + 1 + y, -240)
    assert browser.eval("replay.zoom") == pytest.approx(1.25 ** 2)
    x2, y2 = browser.eval("replay.robotPixel('r2')")
    assert abs(x2 - x) < 1 and abs(y2 - y) < 1                       # the point stays put
    assert browser.eval("replay.drawn.scale_m") <= before
    cx, cy = box["left"] + 100, box["top"] + 100                      # drag: pan, no selection
    browser.mouse("mousePressed", cx, cy, button="left", clickCount=1)
    browser.mouse("mouseMoved", cx + 60, cy + 40, button="left")
    browser.mouse("mouseReleased", cx + 60, cy + 40, button="left", clickCount=1)
    x3, y3 = browser.eval("replay.robotPixel('r2')")
    assert (x3 - x2, y3 - y2) == pytest.approx((60, 40), abs=1)
    assert browser.eval("replay.selected") is None
    browser.eval("document.getElementById('fit').click()")
    assert browser.eval("replay.zoom") == 1 and browser.eval("replay.robotPixel('r2')") == \
        pytest.approx([x, y])


@pytest.mark.parametrize("speed", [1, 4])
def test_single_steps_and_play_speed(runs, browser, speed):
    page, _ = runs["corridor"]
    browser.open(page.as_uri() + "?frame=10")
    browser.eval("document.getElementById('fwd').click(); document.getElementById('fwd').click()")
    assert browser.eval("replay.frame") == 12
    browser.eval("document.getElementById('back').click()")
    assert browser.eval("replay.frame") == 11
    wall, sim = browser.eval(f"""new Promise(done => {{
        const sel = document.getElementById('speed'); sel.value = '{speed}';
        const t0 = replay.t, w0 = performance.now();
        document.getElementById('play').click();
        setTimeout(() => {{ document.getElementById('play').click();
                            done([(performance.now() - w0) / 1000, replay.t - t0]); }}, 1000);
    }})""")
    assert 0.5 * speed <= sim / wall <= 1.2 * speed + 0.1, (sim, wall)


def test_a_thousand_robot_minute_loads_and_draws(browser, tmp_path):
    sys.path.insert(0, str(ROOT / "bench"))
    from bench_replay import synthetic_recording
    from rmr.sim.replay import write_replay

    page = write_replay(tmp_path / "big.html", synthetic_recording(1000, 60))
    assert page.stat().st_size < 20e6
    browser.open(page.as_uri() + "?frame=600")
    assert browser.eval("replay.robots") == 1000 and browser.eval("replay.frames") == 1201
    assert browser.eval("replay.drawn.in_view") == 1000
    assert browser.eval("replay.drawn.labels") == 0                   # too many to name
    img, _ = shot(browser, tmp_path / "big.png")
    assert near(img, ROBOT_RGB, 0).sum() > 1000 * 5
    browser.open(page.as_uri() + "?frame=600&zoom=8")
    assert 0 < browser.eval("replay.drawn.labels") <= 150
