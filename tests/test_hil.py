"""Hardware-in-the-loop-style tests: the node set on the realtime clock at its default rates, as
separate processes over Zenoh, and what happens when a node dies or hangs. ``pytest -m hil``.

Bounds are generous (a shared 2-core machine): they catch a regression (a node that cannot keep its
rate, a latency in the tens of ms, a lost message) without flaking on load; the real figures come
from ``aresim timing`` / ``bench/bench_timing.py`` (docs/hil.md).
"""
import json
import os
import signal
import time

import pytest

from hil_util import LOOPBACK, Proc, launch, processes_of_run, run_id_of, running, sockets_of

pytestmark = pytest.mark.hil

NODES = ("dynamics", "sensors", "guidance", "controller")
DURATION = float(os.environ.get("ARESIM_HIL_DURATION", "12"))


@pytest.fixture(scope="module")
def timing_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("timing")
    out = tmp / "timing.json"
    p = Proc(tmp, "timing", "--duration", f"{DURATION:g}", "--json", str(out), name="timing")
    rc = p.wait(600)
    return rc, (json.loads(out.read_text()) if out.exists() else None), p.text()


def test_realtime_run_meets_every_deadline(timing_run):
    """A real-time run at the default rates: every node at its rate, no missed deadline, no message
    lost, jitter and latencies within bounds a loaded 2-core machine keeps."""
    rc, rep, log = timing_run
    assert rc == 0 and rep is not None, log
    print("\n" + log.split("aresim launch:")[0][-4000:])
    assert rep["duration_s"] == pytest.approx(DURATION)
    fl = rep["floor"]
    # the tails (p99) are judged against the machine's own floor, measured in the same run: a host that
    # takes the vCPUs away (its steal 11-17 % under this load, some days) gives the floor's Zenoh
    # round trip and sleep loop p99s of 10-17 ms, and every node's tails follow
    tail_ms = max(20.0, 2.0 * max(fl["zenoh_rtt_p99_ms"], fl["sleep_late_p99_ms"]))
    stolen = fl.get("cpu_steal_pct", 0.0) / 100.0  # the host's share of the CPU (/proc/stat: absent only off Linux)
    for name in NODES:
        n = rep["nodes"][name]
        assert n["rate_hz"] == pytest.approx(n["nominal_hz"], rel=0.005), (name, n)
        # the sensors skip a tick that has no vehicle state yet: the first one, and the second too
        # when a stall of the machine delays the dynamics' first state (seen 1 in 5 runs)
        assert n["cycles"] >= round(DURATION * n["nominal_hz"]) - 2, (name, n)
        # a missed deadline = a tick that ended after the next one was due (10 ms at 100 Hz): none on
        # a quiet machine. A shared one stalls every process now and then for 20-60 ms (the floor's
        # sleep loop wakes late at the same moments), which costs 2-5 overruns each: those are not
        # counted. The host also takes the vCPUs for shorter spells that the floor's 100 Hz loop
        # cannot see; they cost a node in proportion to the CPU time stolen (15-18 % stolen: 11-45
        # overruns of 1,200 outside the floor's stalls). So 2 % plus the stolen share; a regression
        # (compute near the period, a blocking call in the loop) makes tens of percent more
        outside = n["overruns"] - n["overruns_in_machine_stalls"]
        assert outside <= max(2, (0.02 + stolen) * n["cycles"]), (name, n, stolen)
        # wake-up lateness: p50 ~0.08 ms; p99 0.3-9.5 ms depending on the machine's load (the 10 Hz
        # guidance has few samples: its p99 is nearly its max)
        assert n["jitter_p50_ms"] < 1.0 and n["jitter_p99_ms"] < tail_ms and n["jitter_max_ms"] < 200.0, (name, n)
        assert n["compute_p99_ms"] < 5.0, (name, n)
        assert n["rejected"] == 0
    for topic, li in rep["links"].items():
        assert li["dropped"] == 0 and li["late"] == 0 and li["not_received"] == 0, (topic, li)
        assert li["latency_p50_ms"] < 2.0 and li["latency_p99_ms"] < tail_ms, (topic, li)
        # the 10 Hz guidance command has ~100 periods: its p99 is its worst stall (seen 40 ms)
        assert li["period_jitter_p99_ms"] < (tail_ms if li["nominal_hz"] >= 50 else 150.0), (topic, li)
    e = rep["e2e_latency_ms"]
    # the controller waits for the imu sample of its frame: two hops and its compute (~0.9 ms)
    # every sample pairs with the first command computed from it; a stall that makes the controller
    # skip a sample (two arrive between its ticks) leaves that one unpaired
    assert e["n"] >= (0.97 - stolen) * round(DURATION * 100), (e, fl)
    assert 0.2 < e["p50"] < 4.0 and e["p99"] < tail_ms + 5.0, e
    assert rep["nodes"]["controller"]["input_wait_p50_ms"] < 5.0
    assert fl["zenoh_rtt_n"] > 50 and 0 < fl["zenoh_rtt_p50_ms"] < 2.0 and fl["zenoh_rtt_p99_ms"] < 50.0, fl
    assert fl["sleep_n"] > 100 and fl["sleep_late_p50_ms"] < 1.0 and fl["sleep_late_p99_ms"] < 20.0, fl


def _start_realtime(tmp_path, duration="60"):
    la = launch(tmp_path, "--clock", "realtime", "--duration", duration)
    la.wait_for("starting the realtime clock")
    time.sleep(1.0)  # the realtime clock starts realtime_lead_s after the start message
    kids = la.children()
    assert {f"aresim.nodes.{n}" for n in NODES} <= set(kids), kids
    return la, kids


def test_sigkill_in_realtime_fails_within_2s_naming_the_node(tmp_path):
    la, kids = _start_realtime(tmp_path)
    run_id = run_id_of(kids.values())
    t0 = time.monotonic()
    os.kill(kids["aresim.nodes.sensors"], signal.SIGKILL)
    rc = la.wait(15)
    dt = la.t_exit - t0
    log = la.text()
    assert rc == 1, log
    assert dt < 2.0, (dt, log)
    assert "FAILED: node 'sensors'" in log and "SIGKILL" in log, log
    assert not [p for p in kids.values() if running(p)], log
    assert not processes_of_run(run_id)
    print(f"SIGKILL sensors (realtime): launch exited {rc} after {dt:.2f} s")


def test_sigstop_in_realtime_is_detected_by_the_heartbeat(tmp_path):
    la, kids = _start_realtime(tmp_path)
    run_id = run_id_of(kids.values())
    t0 = time.monotonic()
    os.kill(kids["aresim.nodes.dynamics"], signal.SIGSTOP)
    rc = la.wait(15)
    dt = la.t_exit - t0
    log = la.text()
    assert rc == 1, log
    # heartbeat timeout 0.6 s + the stop (SIGCONT, SIGTERM, SIGKILL after 1 s): bounded by 3 s
    assert dt < 3.0, (dt, log)
    assert "FAILED: node 'dynamics'" in log and "stopped answering" in log, log
    assert not [p for p in kids.values() if running(p)], log
    assert not processes_of_run(run_id)
    print(f"SIGSTOP dynamics (realtime): launch exited {rc} after {dt:.2f} s")


def test_nothing_listens_beyond_loopback(tmp_path):
    """By default (reference.toml) every process of the run listens on 127.0.0.1 only, and no UDP
    socket (scouting) is bound at all."""
    la, kids = _start_realtime(tmp_path, duration="4")
    try:
        pids = {"launcher": la.proc.pid, **kids}
        seen = {}
        for name, pid in pids.items():
            socks = sockets_of(pid)
            seen[name] = socks
            for proto, ip, port, _st in socks:
                assert proto.startswith("tcp"), (name, proto, ip, port)
                assert ip.startswith(LOOPBACK), (name, proto, ip, port)
        assert all(any(s[0].startswith("tcp") for s in v) for v in seen.values()), seen  # each one listens
        print(seen)
    finally:
        rc = la.wait(60)
    assert rc == 0, la.text()


def test_injected_faults_show_in_the_timing(tmp_path):
    """--fault: extra compute time in the controller (every tick overruns) and 10 % loss on the
    sensors' publisher (sequence gaps on ares/sensors/imu); the flight still completes."""
    out = tmp_path / "faults.json"
    p = Proc(tmp_path, "timing", "--duration", "4", "--json", str(out), "--no-floor",
             "--fault", "controller:compute_ms=12", "--fault", "sensors:drop=0.1", name="faults")
    rc = p.wait(600)
    assert rc == 0, p.text()
    rep = json.loads(out.read_text())
    c = rep["nodes"]["controller"]
    assert c["compute_p50_ms"] >= 12.0 and c["overruns"] >= 0.5 * c["cycles"], c
    imu = rep["links"]["ares/sensors/imu"]
    assert 0.03 * imu["published"] <= imu["dropped"] <= 0.25 * imu["published"], imu
    assert imu["dropped"] == imu["not_received"], imu
    assert rep["links"]["ares/vehicle/state"]["dropped"] == 0
    # the faulted controller busy-waits 12 ms of every 10 ms, a whole core of a 2-core machine: the
    # other nodes may then overrun now and then, but far less than the controller does
    assert rep["nodes"]["dynamics"]["overruns"] <= max(2, 0.25 * rep["nodes"]["dynamics"]["cycles"])
    print(f"\ncontroller +12 ms: overruns {c['overruns']}/{c['cycles']}; sensors 10 % loss: "
          f"{imu['dropped']}/{imu['published']} imu lost")


def test_bad_fault_is_one_clear_line(tmp_path):
    p = Proc(tmp_path, "timing", "--duration", "1", "--fault", "controller:warp=1", name="badfault")
    assert p.wait(60) == 2
    err = p.text().strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1 and "warp" in err, err
