"""Faults from the launch file's [[fault]] tables and --fault, and the restart policy (realtime clock).

Each test flies a short realtime run and checks the documented behaviour (docs/hil.md, "Fault
behaviours"): a killed or frozen node is detected within a bounded time and named; with restart
never (the default) the run stops with exit 1 and the recorder keeps everything up to the fault;
with restart on-failure the node comes back and the flight completes with exit 0.
"""
import json

import pytest

from hil_util import Proc, launch
from aresim.recording.reader import read_messages

pytestmark = [pytest.mark.hil, pytest.mark.slow]


def _launch_file(tmp_path, extra):
    from hil_util import ROOT
    text = (ROOT / "launch" / "reference.toml").read_text().replace('clock = "lockstep"', 'clock = "realtime"', 1)
    cfg = tmp_path / "faulted.toml"
    cfg.write_text(text + "\n" + extra)
    return cfg


def test_killed_node_with_restart_never_stops_the_run_and_the_recording_keeps_everything(tmp_path):
    """[[fault]] kill_at_s from the launch file: exit 1 naming the node within 2 s of the kill; the
    MCAP file is finished and holds every state message up to the failure, without a gap."""
    cfg = _launch_file(tmp_path, '[[fault]]\nnode = "sensors"\nkill_at_s = 3.0\n')
    rec = tmp_path / "run.mcap"
    la = launch(tmp_path, "--config", str(cfg), "--duration", "20", "--record", str(rec))
    rc = la.wait(400)
    log = la.text()
    assert rc == 1, log
    assert "fault: SIGKILL to node 'sensors'" in log and "FAILED: node 'sensors'" in log and "SIGKILL" in log, log
    s = la.summary()
    inj = s["faults_injected"]
    assert len(inj) == 1 and inj[0]["node"] == "sensors" and 3.0 <= inj[0]["at_flight_s"] < 3.2, inj
    detect = s["failed_at_flight_s"] - inj[0]["at_flight_s"]
    assert 0 <= detect < 2.0, detect
    assert s["restarts"] == []
    assert s["recording"]["finished"], "the recording was not finished"
    msgs = [m.decode() for m in read_messages(rec, topics=["ares/vehicle/state"])]
    frames, seqs = [m["frame"] for m in msgs], [m["seq"] for m in msgs]
    assert seqs == list(range(len(seqs))), "a state message is missing from the recording"
    assert frames[0] == 0 and frames[-1] >= 300, (frames[0], frames[-1])  # >= 3 s of flight at 100 Hz
    print(f"\nSIGKILL sensors at {inj[0]['at_flight_s']:.2f} s: detected {detect:.3f} s later; "
          f"{len(frames)} state messages recorded (frames 0..{frames[-1]})")


def test_killed_controller_is_restarted_and_the_flight_completes(tmp_path):
    """--fault controller:kill_at_s=2 --restart on-failure: the controller comes back (a new pid),
    publishes again from the next tick and the launch exits 0."""
    la = launch(tmp_path, "--clock", "realtime", "--duration", "8", "--fault", "controller:kill_at_s=2",
                "--restart", "on-failure")
    rc = la.wait(400)
    log = la.text()
    assert rc == 0, log
    s = la.summary()
    (r,) = s["restarts"]
    assert r["node"] == "controller" and "SIGKILL" in r["reason"] and r["new_pid"] != r["old_pid"], r
    assert 2.0 <= r["at_flight_s"] < 2.5 and r["down_s"] < 20.0, r
    c = s["nodes"]["controller"]
    assert c["pid"] == r["new_pid"]
    first = c["first_tick"]
    assert 200 < first <= round(r["back_at_flight_s"] * 100) + 20, (first, r)
    assert c["cycles"] >= 800 - first - 2, c  # every tick after it came back
    print(f"\ncontroller killed at {r['at_flight_s']:.2f} s, back after {r['down_s']:.2f} s "
          f"(first tick {first}); flight completed")


def test_frozen_dynamics_is_restarted_and_resumes_the_flight(tmp_path):
    """A [[fault]] stop_at_s and restart = "on-failure" in the node's table: the heartbeat catches
    the frozen node, the launcher kills it and starts it again; the new dynamics resumes from the
    newest state the launcher saw and flies to the end."""
    text = (_launch_file(tmp_path, "").read_text()
            .replace('name = "dynamics"\n', 'name = "dynamics"\nrestart = "on-failure"\nmax_restarts = 1\n', 1))
    cfg = tmp_path / "frozen.toml"
    cfg.write_text(text + '\n[[fault]]\nnode = "dynamics"\nstop_at_s = 2.0\n')
    la = launch(tmp_path, "--config", str(cfg), "--duration", "8", "--record", str(tmp_path / "r.mcap"))
    rc = la.wait(400)
    log = la.text()
    assert rc == 0, log
    s = la.summary()
    # the restarted publisher's own count covers its new process only: no false "MISSING"
    assert s["recording"]["finished"] and "MISSING" not in log, log
    (r,) = s["restarts"]
    (inj,) = s["faults_injected"]
    t_stop = inj["at_flight_s"]  # 2.0 s, later when the launcher's own loop was held up
    assert r["node"] == "dynamics" and "stopped answering" in r["reason"], r
    assert t_stop + 0.5 < r["at_flight_s"] < t_stop + 2.0, (r, inj)  # heartbeat timeout 0.6 s after the SIGSTOP
    d = s["nodes"]["dynamics"]
    # the last state published before the freeze
    assert round(t_stop * 100) - 10 <= d["resumed_from_frame"] <= round(t_stop * 100) + 1, (d, inj)
    assert d["frames"] == 800 and s["frames"] == 800, d
    print(f"\ndynamics frozen at 2.0 s, restarted at {r['at_flight_s']:.2f} s, back after {r['down_s']:.2f} s, "
          f"resumed from frame {d['resumed_from_frame']}")


def test_a_frozen_recorder_is_named_and_the_losses_reported_per_channel(tmp_path):
    """SIGSTOP of the recorder halfway: the launcher names the frozen recorder instead of waiting for
    it (exit 1), says the file is not finished and how to recover it, and per channel how many
    messages are missing; the recovered file keeps every message up to the freeze."""
    rec = tmp_path / "run.mcap"
    la = launch(tmp_path, "--config", str(_launch_file(tmp_path, "")), "--duration", "6", "--record", str(rec),
                "--fault", "recorder:stop_at_s=3")
    rc = la.wait(120)
    log = la.text()
    assert rc == 1, log
    assert "FAILED: node 'recorder'" in log and "froze while finishing" in log, log
    assert f"aresim recover {rec} --out" in log and "is not finished" in log, log
    s = la.summary()
    ch = s["recording"]["channels"]["ares/vehicle/state"]
    assert ch["published"] == 601 and 250 <= ch["missing"] <= 350 and ch["recorded"] + ch["missing"] == 601, ch
    assert "MISSING on ares/vehicle/state" in log and not s["recording"]["finished"]
    from aresim.recording.recover import recover
    rep = recover(rec, tmp_path / "fixed.mcap")
    seqs = [m.decode()["seq"] for m in read_messages(tmp_path / "fixed.mcap", topics=["ares/vehicle/state"])]
    assert seqs == list(range(ch["recorded"])) and rep["messages"] > 0


def test_max_restarts_bounds_the_policy(tmp_path):
    """max_restarts = 0: the policy is on, but no restart is left: the failure stands (exit 1)."""
    cfg = _launch_file(tmp_path, '[[fault]]\nnode = "guidance"\nkill_at_s = 1.0\n')
    text = cfg.read_text().replace('restart = "never"', 'restart = "on-failure"', 1)
    cfg.write_text(text.replace("max_restarts = 3", "max_restarts = 0", 1))
    la = launch(tmp_path, "--config", str(cfg), "--duration", "10")
    rc = la.wait(400)
    log = la.text()
    assert rc == 1, log
    assert "max_restarts 0 reached" in log and "FAILED: node 'guidance'" in log, log


def test_fault_options_reach_the_nodes(tmp_path):
    """--fault keys of the node kind travel in ARESIM_FAULTS and show in the run: 30 % loss on the
    guidance publisher appears as sequence gaps of ares/guidance/command."""
    out = tmp_path / "t.json"
    p = Proc(tmp_path, "timing", "--duration", "4", "--json", str(out), "--no-floor", "--fault",
             "guidance:drop=0.3", "--fault", "guidance:seed=7", name="timing")
    assert p.wait(400) == 0, p.text()
    g = json.loads(out.read_text())["links"]["ares/guidance/command"]
    assert 0.1 * g["published"] <= g["dropped"] <= 0.5 * g["published"], g


def test_link_delay_on_the_controller_links(tmp_path):
    """--fault controller:link_delay_ms=20: every Zenoh link of the controller runs through a relay
    (launch/linkem.py) that holds each chunk 20 +- 2 ms. The controller receives its inputs 20 ms
    late, the dynamics its commands 20 ms late, while the links that bypass the controller keep
    their sub-millisecond latency; the flight completes."""
    out = tmp_path / "t.json"
    p = Proc(tmp_path, "timing", "--duration", "5", "--json", str(out), "--no-floor", "--fault",
             "controller:link_delay_ms=20", "--fault", "controller:link_jitter_ms=2", name="timing")
    assert p.wait(400) == 0, p.text()
    assert "through a relay adding 20 +- 2 ms" in p.text()
    rep = json.loads(out.read_text())
    lk = rep["links"]
    to_ctl = lk["ares/sensors/imu"]["receivers"]["controller"]
    to_dyn = lk["ares/control/command"]["receivers"]["dynamics"]
    bypass = lk["ares/vehicle/state"]["receivers"]["sensors"]
    assert 19.0 <= to_ctl["latency_p50_ms"] < 26.0, to_ctl
    assert 19.0 <= to_dyn["latency_p50_ms"] < 26.0, to_dyn
    assert bypass["latency_p50_ms"] < 5.0, bypass
    assert all(li["dropped"] == 0 for li in lk.values())
    st = rep["link_faults"]["controller"]
    assert st["chunks"] > 500 and 19.0 <= st["added_delay_ms"]["p50"] <= 21.5, st
    # the command of frame k leaves ~20 ms after imu k and reaches the dynamics ~20 ms later still
    assert rep["e2e_latency_ms"]["p50"] > 35.0, rep["e2e_latency_ms"]
    print(f"\nlink +20 ms on the controller: imu -> controller p50 {to_ctl['latency_p50_ms']:.2f} ms, "
          f"command -> dynamics p50 {to_dyn['latency_p50_ms']:.2f} ms, e2e p50 {rep['e2e_latency_ms']['p50']:.1f} ms, "
          f"state -> sensors p50 {bypass['latency_p50_ms']:.2f} ms")


def test_sensor_outage_triggers_the_controllers_stale_policy(tmp_path):
    """The sensors killed at 2 s and restarted: while no imu sample comes the controller, past its
    stale limit (3 cycles), zeroes the gimbal command (policy zero), flags it held and says so; once
    the sensors are back it flies on fresh samples. Checked in the recording."""
    text = (_launch_file(tmp_path, '[[fault]]\nnode = "sensors"\nkill_at_s = 2.0\n').read_text()
            .replace('args = ["--input-wait-ms", "5"]',
                     'args = ["--input-wait-ms", "5", "--stale-limit", "3", "--stale-policy", "zero"]', 1))
    cfg = tmp_path / "outage.toml"
    cfg.write_text(text)
    rec = tmp_path / "run.mcap"
    la = launch(tmp_path, "--config", str(cfg), "--duration", "8", "--record", str(rec), "--restart", "on-failure")
    rc = la.wait(400)
    log = la.text()
    assert rc == 0, log
    assert "zeroing the gimbal command" in log, log
    s = la.summary()
    (r,) = s["restarts"]
    c = s["nodes"]["controller"]
    assert r["node"] == "sensors" and c["stale_policy"] == "zero", (r, c)
    cmds = [m.decode() for m in read_messages(rec, topics=["ares/control/command"])]
    out = [m for m in cmds if r["at_flight_s"] + 0.1 < m["t_s"] < r["back_at_flight_s"] - 0.1]
    assert len(out) > 20 and all(m["held"] == 1 and m["delta_y_cmd_rad"] == 0.0 and m["delta_z_cmd_rad"] == 0.0
                                 for m in out), out[:3]
    assert c["stale_policy_cycles"] >= len(out)
    late = [m for m in cmds if m["t_s"] > r["back_at_flight_s"] + 0.5]
    # fresh samples again; a stall of this VM's host (10-140 ms, both vCPUs) can make a few commands
    # in a row use an older sample or hold, as on any real-time host that stalls: 12 of 320 (each a
    # sample one frame late) with 14 % of the CPU stolen by the host; at most 5 %
    stale = [(m["frame"], m["imu_frame"], m["held"]) for m in late if m["held"] or m["imu_frame"] < m["frame"] - 1]
    assert len(late) > 300 and len(stale) <= 0.05 * len(late), stale
    print(f"\nsensors down {r['down_s']:.2f} s: {c['stale_policy_cycles']} zeroed commands, fresh after")
