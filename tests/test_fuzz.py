"""Bad input: malformed payloads on every topic during a real-time run, and bad launch files,
vehicle data and ports before anything starts.

``ARESIM_FUZZ_COUNT`` (default 2000) sets how many payloads are published; ``ARESIM_FUZZ_COUNT=10000``
is the full campaign (docs/hil.md).
"""
import json
import math
import os
import socket
import subprocess
import sys
import time

import pytest

from hil_util import ROOT, launch, processes_of_run, run_id_of, running

COUNT = int(os.environ.get("ARESIM_FUZZ_COUNT", "2000"))
NODES = ("dynamics", "sensors", "guidance", "controller")


def _recorded(path):
    from mcap.reader import make_reader
    out = {}
    with open(path, "rb") as f:
        for _s, ch, msg in make_reader(f).iter_messages():
            out.setdefault(ch.topic, []).append(msg.data)
    return out


@pytest.mark.hil
def test_malformed_payloads_on_every_topic_are_rejected_and_counted(tmp_path):
    from aresim.messages.types import CONTROL_COMMAND, STATUS, VEHICLE_STATE, decode
    seconds = max(6.0, COUNT / 1500.0)
    duration = seconds + 5.0
    rec = tmp_path / "fuzz.mcap"
    la = launch(tmp_path, "--clock", "realtime", "--duration", f"{duration:g}", "--record", str(rec))
    la.wait_for("starting the realtime clock")
    time.sleep(0.8)
    kids = la.children()
    run_id = run_id_of(kids.values())
    inj = subprocess.run([sys.executable, str(ROOT / "tests" / "fuzz_inject.py"), str(la.base), str(len(kids) + 1), str(COUNT),
                          f"{seconds:g}", "1"], capture_output=True, text=True, timeout=duration + 120)
    assert inj.returncode == 0, inj.stderr
    rep = json.loads(inj.stdout.strip().splitlines()[-1])
    rc = la.wait(120)
    log = la.text()
    # no node crashed: the flight completed, every process exited cleanly
    assert rc == 0, log[-5000:]
    assert "Traceback" not in log, log[-5000:]
    assert not [p for p in kids.values() if running(p)] and not processes_of_run(run_id)
    sent = rep["sent"]
    assert sum(sent.values()) == COUNT and all(v > 0 for v in rep["kinds"].values())
    s = la.summary()
    rej = {n: s["nodes"][n]["rejected"] for n in NODES}
    print(f"\nsent {COUNT} malformed payloads in {rep['seconds']:.1f} s: {sent}\nrejected: {rej}")
    # every malformed payload that reached a node's subscriber was rejected and counted, per topic.
    # The injector publishes reliably with blocking congestion control, but Zenoh's low-latency
    # transport loses some payloads over 64 KiB (and at times a neighbour): allow twice the
    # oversized count of the topic; without oversized payloads the counts are exact
    def close(node, topic):
        got = rej[node].get(topic, 0)
        assert sent[topic] - 2 * over[topic] <= got <= sent[topic], (node, topic, got, sent[topic], rej)
        return sent[topic] - got
    over = rep["oversized"]
    lost = {t: close(n, t) for n, t in (("sensors", "ares/vehicle/state"), ("dynamics", "ares/control/command"),
                                         ("controller", "ares/sensors/imu"), ("controller", "ares/guidance/command"))}
    print(f"not delivered (oversized on the low-latency transport): {lost} of oversized {over}")
    # the controller sees only what a flight computer sees: it never subscribes to the true state
    assert "ares/vehicle/state" not in rej["controller"], rej
    # the recorder applies the same contract: what it refused is counted, nothing invalid is written
    from aresim.recording.reader import info
    rec_rej = json.loads(info(rec)["metadata"]["aresim.recorder"]["rejected"])
    assert all(sent[t] - 2 * over[t] <= rec_rej.get(t, 0) <= sent[t] for t in sent), (rec_rej, sent)
    msgs = _recorded(rec)
    # the status heartbeat carries the counts: they rise during the run
    for node, topic in (("sensors", "ares/vehicle/state"), ("dynamics", "ares/control/command")):
        sts = []
        for data in msgs[f"ares/{node}/status"]:
            try:
                m = decode(STATUS, data)
            except ValueError:
                continue
            if m["node"] == node and m["pid"] > 0 and m["frame"] >= 0:
                sts.append(m["rejected"])
        assert sts[0] < sts[-1] and sts[-1] == rej[node][topic], (node, sts[0], sts[-1])
    # nothing malformed reached the recording: every recorded message meets the contract (finite
    # numbers included), and every one is a real one (the injected ones carry frame -1)
    n = round(duration * 100)
    cmds = [decode(CONTROL_COMMAND, d) for d in msgs["ares/control/command"]]
    assert len(cmds) >= 0.99 * n and all(m["frame"] >= 0 for m in cmds), (len(cmds), n)
    assert all(math.isfinite(m[k]) for m in cmds for k in ("delta_y_cmd_rad", "delta_z_cmd_rad", "t_rcs_cmd_ftlbf"))
    states = [decode(VEHICLE_STATE, d) for d in msgs["ares/vehicle/state"]]
    assert len(states) >= 0.99 * n and all(m["frame"] >= 0 for m in states)
    print(f"recorder rejected: {rec_rej}")


# --- bad input before anything starts --------------------------------------------------------------------

def _cli(*args, timeout=120):
    t = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "aresim.cli", *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=timeout)
    return p, time.monotonic() - t


def _one_line_error(p, *words):
    err = p.stderr.strip()
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr and "Traceback" not in p.stdout, p.stderr
    assert len(err.splitlines()) == 1, err
    assert "started" not in err and "alive" not in err
    for w in words:
        assert w in err, (w, err)
    return err


BAD_LAUNCH = [
    ('[launch]\nclock = "fast"\n', ["clock", "fast"]),
    ('[launch]\nduration_s = "ten"\n', ["duration_s", "wrong type"]),
    ('[launch]\nheartbeat_timeout_s = -1.0\n', ["heartbeat_timeout_s", "positive"]),
    ('[launch\nclock = "realtime"\n', ["not valid TOML"]),
    ('[lunch]\n', ["unknown field 'lunch'", "did you mean 'launch'?"]),
    ('[launch]\nclok = "lockstep"\n', ["[launch]: unknown field 'clok'", "did you mean 'clock'?"]),
    ('[launch]\nstall_timeout_s = nan\n', ["stall_timeout_s", "finite"]),
    ('[record]\nmodul = "x"\n', ["[record]: unknown field 'modul'"]),
    ('[zenoh]\nhost = "0.0.0.0"\n', ["tcp/0.0.0.0:0 is not on loopback", "allow_network = true"]),
    ('[[node]]\nname = "a"\nmodule = "aresim.nodes.sensors"\nrate = 100\n', ["unknown field", "rate"]),
    ('[[node]]\nname = "a b"\nmodule = "aresim.nodes.sensors"\n', ["name"]),
    ('[[node]]\nname = "a"\n', ["module"]),
    ('[[node]]\nname = "a"\nmodule = "aresim.nodes.sensors"\nrate_hz = "fast"\n', ["rate_hz"]),
    ('[zenoh]\nbase_port = 70000\n[[node]]\nname = "a"\nmodule = "aresim.nodes.sensors"\n', ["base_port", "70000"]),
    ('[zenoh]\nmode = "router"\n[[node]]\nname = "a"\nmodule = "aresim.nodes.sensors"\n', ["mode", "router"]),
    ('[launch]\nrestart = "always"\n', ["restart", "always"]),
    ('[launch]\nrestart = "on-failure"\n', ["on-failure", "realtime"]),
    ('[[fault]]\nnode = "zz"\ndelay_ms = 1.0\n', ["unknown node", "zz"]),
    ('[[fault]]\nnode = "a"\nwarp = 1\n', ["unknown field", "warp"]),
    ('[[fault]]\nnode = "a"\ndrop = 0.1\n', ["drop", "realtime"]),
    ('[[fault]]\nnode = "a"\ndrop = 2.0\n', ["drop", "probability"]),
    ('[[fault]]\nnode = "a"\nkill_at_s = -1\n', ["kill_at_s", ">= 0"]),
    ('[[fault]]\ndrop = 0.1\n', ["node"]),
    ('[[fault]]\nnode = "a"\ndelay_ms = 1.0\n[[fault]]\nnode = "a"\ndelay_ms = 2.0\n',
     ["fault 'delay_ms' of node 'a' is given twice"]),
    ('[[fault]]\nnode = "a"\nseed = 1.5\n', ["'seed' must be a whole number, got 1.5"]),
    ('[[node]]\nname = "a"\nmodule = "aresim.nodes.sensors"\nenv = { ARESIM_FAULTS = "{bad" }\n', ["ARESIM_FAULTS", "not JSON"]),
    ('[[node]]\nname = "a"\nmodule = "aresim.nodes.sensors"\nmax_restarts = -2\n', ["max_restarts"]),
]


@pytest.mark.parametrize("text,words", BAD_LAUNCH, ids=[w[0] for _t, w in BAD_LAUNCH])
def test_bad_launch_file_is_one_clear_line(tmp_path, text, words):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text if "[[node]]" in text or "TOML" in words[0] else text + '\n[[node]]\nname = "a"\nmodule = "aresim.nodes.sensors"\n')
    p, dt = _cli("launch", "--config", str(cfg), "--port-base", "auto")
    err = _one_line_error(p, *words)
    assert "bad.toml" in err or "not valid TOML" in err, err


def test_missing_launch_file_and_bad_options(tmp_path):
    p, _dt = _cli("launch", "--config", str(tmp_path / "nope.toml"))
    _one_line_error(p, "nope.toml")
    p, _dt = _cli("launch", "--port-base", "seventy")
    _one_line_error(p, "--port-base", "seventy")
    p, _dt = _cli("timing", "--duration", "-1")
    _one_line_error(p, "--duration")


def test_bad_vehicle_data_is_named_before_anything_starts(tmp_path):
    import re
    src = (ROOT / "aresim" / "data" / "ares_i.toml").read_text()
    bad = tmp_path / "bad_vehicle.toml"
    bad.write_text(re.sub(r"(?m)^j2\s*=", "j2_typo =", src, count=1))
    for cmd in ("launch", "timing"):
        p, _dt = _cli(cmd, "--vehicle" if cmd == "launch" else "--config", str(bad) if cmd == "launch" else
                      str(_launch_with_vehicle(tmp_path, bad)), "--port-base", "auto", "--duration", "1")
        _one_line_error(p, "bad_vehicle.toml [earth]: unknown field 'j2_typo' (did you mean 'j2'?)")
    bad.write_text(src.replace("value = 20925646.0", 'value = "big"', 1))
    p, _dt = _cli("launch", "--vehicle", str(bad), "--port-base", "auto", "--duration", "1")
    _one_line_error(p, "bad_vehicle.toml", "earth.re_ft")
    p, _dt = _cli("launch", "--vehicle", str(tmp_path / "absent.toml"))
    _one_line_error(p, "absent.toml")


def _launch_with_vehicle(tmp_path, vehicle):
    cfg = tmp_path / "with_vehicle.toml"
    text = (ROOT / "launch" / "reference.toml").read_text()
    cfg.write_text(text.replace('vehicle = ""', f"vehicle = {str(vehicle)!r}", 1))
    return cfg


def test_port_in_use_is_named_before_anything_starts(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        p, _dt = _cli("launch", "--port-base", str(port), "--duration", "1", "--clock", "lockstep")
        _one_line_error(p, str(port), "in use")
        # the next port of the range (a node's) in use is named too
        p, _dt = _cli("launch", "--port-base", str(port - 2), "--duration", "1", "--clock", "lockstep")
        _one_line_error(p, str(port), "in use")
