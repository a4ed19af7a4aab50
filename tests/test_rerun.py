"""Rerun logging: the .rrd of a flight (checked with the rerun CLI), attitude maths, the live viewer
node (save mode, downsampling). The served web viewer in headless Chromium: tests/test_rerun_web.py."""
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aresim.recording.rerun_log import disable_analytics, log_mcap_to_rrd, parse_mode, rerun_cli, rerun_env
from aresim.recording.rerun_series import ENTITY as SERIES_ENTITY
from aresim.recording.site_frame import dcm_bi, launch_frame, quat_xyzw
from aresim.recording.reader import read_messages
from test_recorder import ROOT, aresim, bench, flight_mcap  # noqa: F401


def rrd_entities(path, column=None):
    """{entity path: (rows, set of columns)} of the data store of an .rrd, from `rerun rrd print`;
    with ``column``, the rows of the chunks that hold that column only."""
    r = subprocess.run([rerun_cli(), "rrd", "print", str(path)], capture_output=True, text=True, env=rerun_env(),
                       timeout=120)
    assert r.returncode == 0, r.stderr
    out = {}
    for m in re.finditer(r"with (\d+) rows \([^)]*\) - (\S+) - data columns: \[([^\]]*)\]", r.stdout):
        rows, ent, cols = int(m.group(1)), m.group(2), set(m.group(3).split())
        n, c = out.get(ent, (0, set()))
        out[ent] = (n + (rows if column is None or column in cols else 0), c | cols)
    return out


def rrd_verify(path):
    r = subprocess.run([rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True, env=rerun_env(),
                       timeout=120)
    return r.returncode, r.stdout + r.stderr


@pytest.fixture(scope="module")
def flight_rrd(tmp_path_factory, flight_mcap):
    path = tmp_path_factory.mktemp("rrd") / "flight20.rrd"
    n, refused = log_mcap_to_rrd(flight_mcap, path)
    assert not refused
    return path, n


def test_rrd_verifies_and_holds_the_scene_series_and_lanes(flight_rrd):
    path, n = flight_rrd
    rc, text = rrd_verify(path)
    assert rc == 0, text
    ents = rrd_entities(path)
    rows, cols = rrd_entities(path, "Transform3D:translation")["/world/vehicle"]
    assert {"Transform3D:quaternion", "Transform3D:translation"} <= cols and 590 <= rows <= 610  # 30 Hz of 20 s
    assert "Mesh3D:vertex_positions" in ents["/world/vehicle/body"][1]
    rows, cols = rrd_entities(path, "LineStrips3D:strips")["/world/vehicle"]
    assert "LineStrips3D:strips" in cols and 195 <= rows <= 205  # 10 Hz
    rows, cols = ents["/world/trajectory"]
    assert "LineStrips3D:strips" in cols and 19 <= rows <= 22  # 1 Hz
    assert "Mesh3D:vertex_positions" in ents["/world/earth"][1]
    rows, cols = rrd_entities(path, "Scalars:scalars")[SERIES_ENTITY]
    assert "Scalars:scalars" in cols and "SeriesLines:names" in cols
    assert 595 <= rows <= 606  # a row per logged control message (30 Hz): it follows its frame's state
    for lane in ("/events/liftoff", "/events/tower_clear", "/phases/vertical_rise", "/phases/roll",
                 "/phases/pitch_program"):
        assert "TextLog:text" in ents[lane][1], lane
    assert n == 601 + 600 + 200 + 101  # states and commands at 30 Hz, guidance at 10 Hz, conditions at 5 Hz


def _iso_s(text):
    m = re.fullmatch(r"P(?:0D)?(?:T(?:(\d+)H)?(?:(\d+)M)?(?:([\d.]+)S)?)?", text)
    h, mi, sec = (float(g) if g else 0.0 for g in m.groups())
    return 3600 * h + 60 * mi + sec


def test_gimbal_series_match_the_recording(flight_rrd, flight_mcap):
    """The logged series are the recorded values, in degrees (read back with `rerun rrd print -vvv`)."""
    from aresim.recording.rerun_series import INDEX
    path, _ = flight_rrd
    r = subprocess.run([rerun_cli(), "rrd", "print", str(path), "-vvv", "--entity", SERIES_ENTITY],
                       capture_output=True, text=True, env=rerun_env(), timeout=120)
    assert r.returncode == 0
    assert (INDEX["pitch achieved [deg]"], INDEX["yaw achieved [deg]"]) == (0, 1)  # shown before the cut
    num = r"[-+0-9.eE]+"
    logged = {round(_iso_s(t) * 100): (float(a), float(b))
              for t, a, b in re.findall(rf"(P[0-9DTHMS.]+)\s+┆\s+\[({num}), ({num}),", r.stdout)}
    truth = {round(m.publish_time / 1e7): tuple(np.degrees([m.decode()["delta_y_achieved_rad"],
                                                              m.decode()["delta_z_achieved_rad"]]))
             for m in read_messages(flight_mcap, topics=["ares/vehicle/state"])}
    assert len(logged) > 590
    assert max(abs(v[0]) for v in logged.values()) > 0.01
    for k, (a, b) in logged.items():
        assert abs(a - truth[k][0]) <= 1e-12 * max(1.0, abs(a)) and abs(b - truth[k][1]) <= 1e-12 * max(1.0, abs(b))


def test_attitude_in_the_launch_frame(flight_mcap):
    """At lift-off the nose (body x) points up in the launch frame; quaternions are unit and match."""
    state = [m.decode() for m in read_messages(flight_mcap, topics=["ares/vehicle/state"])]
    frame = launch_frame(state[0]["r_eci_ft"])
    assert np.allclose(frame @ frame.T, np.eye(3), atol=1e-12)
    c_lb = frame @ dcm_bi(state[0]["q_bi"]).T
    assert c_lb[2, 0] > 0.9999  # body x along up
    for s in state[::200]:
        m = frame @ dcm_bi(s["q_bi"]).T
        q = quat_xyzw(m)
        x, y, z, w = q
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        assert np.allclose(r, m, atol=1e-9)
    # after the pitch programme starts the nose has tilted away from up
    assert (frame @ dcm_bi(state[-1]["q_bi"]).T)[2, 0] < np.cos(np.radians(1.0))


def test_modes_and_analytics():
    assert parse_mode("save:/tmp/a.rrd") == ("save", "/tmp/a.rrd") and parse_mode("serve") == ("serve", None)
    for bad in ("save:", "web", ""):
        with pytest.raises(ValueError):
            parse_mode(bad)
    from aresim.nodes.viewer import viewer_node_args
    assert viewer_node_args("serve") == ["--rerun", "serve", "--hz", "30"]
    disable_analytics()
    cfg = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config") / "rerun" / "analytics.json"
    assert json.loads(cfg.read_text())["analytics_enabled"] is False


def test_viewer_node_save_mode_downsamples_and_never_slows_replay(tmp_path, flight_mcap):
    """The viewer node in save mode behind a 5x replay: the replay takes its nominal time, the .rrd
    verifies, holds <= 30 Hz of sim time per series."""
    rrd = tmp_path / "live.rrd"
    port = bench.free_port()
    v = subprocess.Popen([sys.executable, "-m", "aresim.nodes.viewer", "--rerun", f"save:{rrd}", "--listen",
                          f"tcp/127.0.0.1:{port}"], cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    assert v.stdout.readline().strip() == "ready"
    t0 = time.monotonic()
    r = aresim("replay", str(flight_mcap), "--rate", "5", "--connect", f"tcp/127.0.0.1:{port}")
    wall = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    time.sleep(0.5)
    v.send_signal(2)
    assert v.wait(timeout=30) == 0
    stats = re.search(r"received (\d+), logged (\d+), dropped (\d+)", v.stderr.read())
    received, logged, dropped = map(int, stats.groups())
    print(f"viewer: received {received}, logged {logged}, dropped {dropped}; replay wall {wall:.2f} s")
    assert received == 6302  # it saw everything ...
    assert wall < 4.0 + 3.0  # ... and the 4 s replay ran on time (plus process start)
    rc, text = rrd_verify(rrd)
    assert rc == 0, text
    ents = rrd_entities(rrd, "Transform3D:translation")
    rows, cols = ents["/world/vehicle"]
    assert "Transform3D:quaternion" in cols and rows <= 610  # 30 Hz of sim time at most
    assert rows + dropped >= 590  # what it did not log it dropped (queue full), never waited for
    assert rrd_entities(rrd, "Scalars:scalars")[SERIES_ENTITY][0] <= 610


def test_replay_to_rerun_save(tmp_path, flight_mcap):
    rrd = tmp_path / "replay.rrd"
    r = aresim("replay", str(flight_mcap), "--max", "--no-publish", "--end", "5", "--rerun", f"save:{rrd}")
    assert r.returncode == 0, r.stderr
    assert rrd_verify(rrd)[0] == 0
    rows, cols = rrd_entities(rrd, "Transform3D:translation")["/world/vehicle"]
    assert "Transform3D:quaternion" in cols and 145 <= rows <= 155


def test_a_launch_with_faults_shows_them_as_lanes(tmp_path):
    """A lockstep launch with --fault records its fault plan; its .rrd has a lane per fault with the
    fault's name, at the first frame (read back with `rerun rrd print`)."""
    mcap, rrd = tmp_path / "faulted.mcap", tmp_path / "faulted.rrd"
    r = aresim("launch", "--clock", "lockstep", "--duration", "3", "--port-base", "auto", "--record", str(mcap),
               "--fault", "sensors:delay_ms=1", "--fault", "guidance:delay_ms=2", timeout=180)
    assert r.returncode == 0, r.stderr
    log_mcap_to_rrd(mcap, rrd)
    ents = rrd_entities(rrd)
    lanes = {e for e in ents if e.startswith("/faults/")}
    injected = {"/faults/sensors/delay_ms", "/faults/guidance/delay_ms"}
    # beside them only what the recorder found missing (best-effort status messages of a busy machine)
    assert injected <= lanes and all(e.endswith("/loss") for e in lanes - injected), lanes
    for node, ms in (("sensors", 1), ("guidance", 2)):
        out = subprocess.run([rerun_cli(), "rrd", "print", str(rrd), "-vvv", "--entity", f"/faults/{node}/delay_ms"],
                             capture_output=True, text=True, env=rerun_env(), timeout=120).stdout
        rows = re.findall(r"(P[0-9DTHMS.]+)\s+┆\s+\[WARN\]\s+┆\s+\[([^\]]*)\]", out)
        assert rows == [("P0D", f"t = 0.00 s: {node}: delay_ms = {ms} ({ms} ms of sleep before every data publish)")]
