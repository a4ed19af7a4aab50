"""The served web viewer in headless Chromium, on a full ascent replayed in real time through the
viewer node: its lag behind the stream (the viewer's own time cursor, read from the page, against
the sim time sent), and screenshots at lift-off, max-Q and burnout showing the vehicle at three
places of its trajectory. Skipped, with the reason, without `chromium` and Python `playwright`
(`apt-get install chromium`, `pip install playwright`, never `playwright install`).

ARESIM_DOCS_IMG=DIR copies the screenshots there (docs/img holds the ones of docs/recording.md)."""
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from test_recorder import ROOT, bench

SHOTS = ("liftoff", "max_q", "burnout")
SHOT_SETTLE_S = 3.0
VIEWPORT = (640, 360)
DOCS_VIEWPORT = (1280, 720)
MARKER = np.array((255, 0, 255))  # rerun_log.MARKER_RGB
# the browser's frames: a software-rasterised page draws one to three a second on two cores, and
# the viewer ingests at most 10 ms of what it received each frame (docs/recording.md). So the lag is
# held to a flush (LIVE_FLUSH_S) and FRAMES_BEHIND of the page's own frames: 1 s at 3 frames a second.
# A page that draws fewer than MIN_FPS cannot show a real-time stream whatever is sent to it: its
# lag is then the machine's, reported and not judged
COUNT_FRAMES = ("() => { window.__aresim_frames = 0; const tick = () => { window.__aresim_frames += 1; "
                "requestAnimationFrame(tick); }; requestAnimationFrame(tick); }")
MIN_FPS = 0.75
FRAMES_BEHIND = 1.5


def _browser():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return None, "python playwright is not installed (pip install playwright)"
    if not exe:
        return None, "no chromium (apt-get install chromium)"
    return exe, ""


def _varint(b, i):
    r = s = 0
    while True:
        c = b[i]
        i += 1
        r |= (c & 0x7F) << s
        s += 7
        if c < 0x80:
            return r, i


def _fields(b):
    """[(field number, value)] of a protobuf message: varints as ints, length-delimited as bytes."""
    out, i = [], 0
    while i < len(b):
        key, i = _varint(b, i)
        f, wt = key >> 3, key & 7
        if wt == 0:
            v, i = _varint(b, i)
        elif wt == 2:
            n, i = _varint(b, i)
            v, i = b[i:i + n], i + n
        elif wt in (1, 5):
            n = 8 if wt == 1 else 4
            v, i = b[i:i + n], i + n
        else:
            raise ValueError(f"wire type {wt}")
        out.append((f, v))
    return out


def cursor_s(state):
    """The viewer's time cursor on sim_time (s) from the web viewer's ``viewer_state()`` bytes: the
    recording's state (field 3) holds the active timeline and time (field 3: timeline name, then
    the time in ns in field 3.1)."""
    for f, rec in _fields(state):
        if f != 3:
            continue
        for f2, cur in _fields(rec):
            if f2 != 3:
                continue
            d = dict(_fields(cur))
            name = dict(_fields(d.get(1, b""))).get(1)
            if name == b"sim_time":
                return dict(_fields(d[3])).get(1, 0) / 1e9 if 3 in d else 0.0
    return None


class SentClock:
    """A stand-in logger for replay(): the sim time of the newest state sent."""

    def __init__(self):
        self.t = None

    def wants(self, topic, t_s):
        if topic == "ares/vehicle/state":
            self.t = t_s
        return False


@pytest.fixture(scope="module")
def ascent_mcap(tmp_path_factory):
    from aresim.flight import simulate
    from aresim.recording.flight_log import write_flight
    from aresim.vehicle import load
    veh = load()
    path = tmp_path_factory.mktemp("ascent") / "ascent.mcap"
    write_flight(veh, simulate(veh, veh.duration_s), str(path), {"command": "test"})
    return path


def _event_times(path):
    from aresim.recording.flight_events import FlightEvents
    from aresim.recording.reader import read_messages
    ev = FlightEvents()
    for m in read_messages(path, topics=["ares/vehicle/condition"]):
        ev.update(m.decode())
    return {k: v[0] for k, v in ev.found.items()}


def _marker_xy(png):
    from PIL import Image
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    hit = np.abs(img - MARKER).sum(axis=2) < 60
    ys, xs = np.nonzero(hit)
    return (float(xs.mean()), float(ys.mean()), int(hit.sum())) if len(xs) else (None, None, 0)


@pytest.mark.slow
@pytest.mark.skipif(_browser()[0] is None, reason=_browser()[1] or "no browser")
def test_web_viewer_keeps_up_with_a_real_time_ascent(tmp_path, ascent_mcap):
    from playwright.sync_api import sync_playwright

    from aresim.nodes.common import open_session
    from aresim.recording.replay import replay
    events = _event_times(ascent_mcap)
    shot_at = {"liftoff": events["liftoff"] + 3.0, "max_q": events["max_q"], "burnout": events["burnout"]}
    port = bench.free_port()
    v = subprocess.Popen([sys.executable, "-m", "aresim.nodes.viewer", "--rerun", "serve", "--listen",
                          f"tcp/127.0.0.1:{port}"], cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    session = None
    try:
        assert v.stdout.readline().strip() == "ready"
        url, t_end = None, time.monotonic() + 10
        while url is None and time.monotonic() < t_end:
            m = re.search(r"(http://127\.0\.0\.1:\d+/\S*)", v.stderr.readline())
            url = m.group(1) if m else None
        assert url, "no viewer URL"
        if shutil.which("ss"):
            for line in subprocess.run(["ss", "-ltnp"], capture_output=True, text=True).stdout.splitlines():
                if "rerun" in line:
                    assert "127.0.0.1:" in line.split()[3], line  # nothing beyond loopback
        session = open_session([f"tcp/127.0.0.1:{port}"], [])
        clock, lags, shots, shot_wall, frames = SentClock(), [], {}, [], []
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=_browser()[0], headless=True,
                                  args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
            try:
                # the size decides the frame rate of a software-rendered viewer, and so how soon it
                # ingests: the rasteriser's cost is per pixel and is the machine's, not what aresim
                # sends, so the lag is measured on a small page and the docs' pictures on a large one
                w, h = DOCS_VIEWPORT if os.environ.get("ARESIM_DOCS_IMG") else VIEWPORT
                page = b.new_page(viewport={"width": w, "height": h})
                page.set_default_timeout(30_000)
                page.goto(url)
                page.wait_for_function("typeof window._handle !== 'undefined'", timeout=60_000)
                time.sleep(5)  # the wasm viewer settles before the stream starts
                page.evaluate(COUNT_FRAMES)
                feed = threading.Thread(target=replay, args=(ascent_mcap, session),
                                        kwargs={"rate": 1.0, "logger": clock, "wait_s": 2.0}, daemon=True)
                feed.start()
                deadline = time.monotonic() + 200
                while time.monotonic() < deadline and (feed.is_alive() or len(shots) < len(SHOTS)):
                    time.sleep(0.5)
                    sent = clock.t
                    cur = cursor_s(bytes(page.evaluate("Array.from(window._handle.viewer_state())")))
                    if feed.is_alive():
                        frames.append((time.monotonic(), page.evaluate("window.__aresim_frames")))
                    if sent is None or cur is None:
                        continue
                    if feed.is_alive() and sent > 2.0:
                        lags.append((time.monotonic(), sent - cur))
                    for name in SHOTS:
                        if name not in shots and cur >= shot_at[name] - 0.05:
                            shots[name] = tmp_path / f"ascent-{name.replace('_', '')}.png"
                            page.screenshot(path=str(shots[name]))
                            shot_wall.append(time.monotonic())
                    if not feed.is_alive() and cur >= clock.t - 0.05 and len(shots) < len(SHOTS):
                        break
                feed.join(timeout=10)
                print(f"stream ended at {clock.t} s; the viewer's cursor at {cur} s")
            finally:
                b.close()
    finally:
        if session is not None:
            session.close()
        v.send_signal(2)
        try:
            v.wait(timeout=30)
        except subprocess.TimeoutExpired:
            v.kill()
            v.wait()
    every = np.array([x for _, x in lags])
    # a screenshot makes the page render for it: the samples of the next 3 s measure the test
    lag = np.array([x for w, x in lags if not any(0.0 <= w - s < SHOT_SETTLE_S for s in shot_wall)])
    p50, p95, worst = np.percentile(lag, 50), np.percentile(lag, 95), lag.max()
    print(f"web viewer lag behind a real-time ascent ({len(lag)} samples, 0.5 s apart, none within "
          f"{SHOT_SETTLE_S:g} s after a screenshot): median {p50:.2f} s, p95 {p95:.2f} s, max {worst:.2f} s; "
          f"all {len(every)} samples: median {np.percentile(every, 50):.2f} s, p95 {np.percentile(every, 95):.2f} s, "
          f"max {every.max():.2f} s")
    marks = {k: _marker_xy(f) for k, f in shots.items()}
    print("screenshots:", {k: str(f) for k, f in shots.items()}, "vehicle marker (x, y, pixels):", marks)
    if os.environ.get("ARESIM_DOCS_IMG"):
        out = Path(os.environ["ARESIM_DOCS_IMG"])
        out.mkdir(parents=True, exist_ok=True)
        for f in shots.values():
            shutil.copy(f, out / f.name)
    assert set(shots) == set(SHOTS), f"the viewer never showed {set(SHOTS) - set(shots)}"
    pts = [marks[k] for k in SHOTS]
    assert all(n > 20 for _, _, n in pts), pts  # the vehicle marker is drawn in each
    for a, c in ((0, 1), (1, 2)):
        assert np.hypot(pts[a][0] - pts[c][0], pts[a][1] - pts[c][1]) > 15, pts  # ... and has moved
    fps = (frames[-1][1] - frames[0][1]) / (frames[-1][0] - frames[0][0])
    msg = (f"the web viewer lags {p50:.2f} s (median), {p95:.2f} s (p95), {worst:.2f} s (max); "
           f"the page drew {fps:.2f} frames/s")
    print(msg)
    if fps < MIN_FPS:
        pytest.skip(f"{msg}: under {MIN_FPS:g} frames/s this machine cannot show a real-time stream")
    from aresim.recording.rerun_log import LIVE_FLUSH_S
    # the median within a flush and 1.5 frames, and the tail within twice that: a viewer that ingests
    # a flush a frame late shows it in the tail first, and one that falls behind grows past both
    bound = LIVE_FLUSH_S + FRAMES_BEHIND / fps
    assert p50 < bound and p95 < 2.0 * bound, f"{msg}; allowed {bound:.2f} s (median), {2 * bound:.2f} s (p95)"
