"""The timing analysis of ``aresim timing`` (launch/timing.py): pure functions on arrays."""
import numpy as np
import pytest

from aresim.launch import timing
from aresim.models import layout as lo


def test_rate_and_period_jitter():
    st = np.arange(101, dtype=np.int64) * 10_000_000 + 1_700_000_000_000_000_000
    assert timing.rate_hz(st) == pytest.approx(100.0)
    assert np.allclose(timing.period_jitter_ms(st, 100.0), 0.0)
    st2 = st.copy()
    st2[50] += 300_000  # one tick 0.3 ms late: two periods off by 0.3 ms
    j = timing.period_jitter_ms(st2, 100.0)
    assert j.max() == pytest.approx(0.3) and np.sum(j > 1e-9) == 2
    assert timing.rate_hz(st[:1]) == 0.0 and timing.period_jitter_ms(st[:1], 100.0).size == 0


def test_latency_and_percentiles():
    st = np.arange(1000, dtype=np.int64) * 10_000_000
    rx = st + 250_000
    rx[-1] += 5_000_000
    s = timing.pct(timing.latency_ms(st, rx))
    assert s["p50"] == pytest.approx(0.25) and s["max"] == pytest.approx(5.25) and s["n"] == 1000
    assert timing.pct([])["n"] == 0 and timing.pct([])["p99"] is None


def test_seq_gaps_dropped_and_late():
    assert timing.seq_gaps([0, 1, 2, 3]) == (0, 0)
    assert timing.seq_gaps([0, 1, 4, 5]) == (2, 0)
    assert timing.seq_gaps([0, 2, 1, 3]) == (0, 1)
    assert timing.seq_gaps([0, 1, 1, 2]) == (0, 1)  # a duplicate is "late", not a drop
    assert timing.seq_gaps([]) == (0, 0)


def test_e2e_matches_frames():
    fi = np.array([0, 1, 2, 3, 5])
    si = fi * 10_000_000
    fc = np.array([1, 0, 2, 3, 4])  # out of order; frame 4 has no imu, frame 5 no command
    rc = fc * 10_000_000 + 3_000_000 + fc * 1000
    f, ms = timing.e2e_ms(fi, si, fc, rc)
    assert list(f) == [0, 1, 2, 3]
    assert np.allclose(ms, 3.0 + np.array([0, 1, 2, 3]) * 1e-3)


def test_peek_header():
    from aresim.messages import from_model
    from aresim.messages.types import IMU, encode
    m = from_model.imu(from_model.header(12.340000000000001, 1234, 77, 1_734_155_555_123_456_789), [0.0] * lo.N_IMU)
    assert timing.peek_header(IMU.key, encode(IMU, m))[:3] == (1234, 77, 1_734_155_555_123_456_789)
    assert timing.peek_header(IMU.key, b"garbage") is None
    assert timing.peek_header(IMU.key, encode(IMU, m)[:-2]) is None
    assert timing.peek_header("ares/no/such", encode(IMU, m)) is None


def test_sleep_lateness_with_a_fake_clock():
    t = [0]

    def clock():
        return t[0]

    def sleep(s):
        t[0] += round(s * 1e9) + 100_000  # wakes 100 us late
    late = timing.sleep_lateness_us(0.01, 5, clock, sleep)
    assert np.allclose(late, 100.0)


def test_analyse_report_keys():
    n = 200
    st = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 10_000_000
    imu = np.stack([st + 2_000_000, np.arange(n), np.arange(n), st + 2_300_000], axis=1)
    ctl = np.stack([st + 5_000_000, np.arange(n), np.arange(n), st + 5_250_000], axis=1)
    ctl = np.delete(ctl, [10, 11], axis=0)  # two commands lost
    rep = {"sensors": {"rate_hz": 100.0, "published": {"ares/sensors/imu": n}, "cycles": n, "overruns": 0,
                       "wake_late_us": {"n": n, "p50": 80.0, "p99": 400.0, "max": 900.0},
                       "busy_us": {"n": n, "p50": 200.0, "p99": 500.0, "max": 700.0}, "rejected": {}},
           "controller": {"rate_hz": 100.0, "published": {"ares/control/command": n}, "cycles": n, "overruns": 1,
                          "rejected": {"ares/sensors/imu": 3},
                          "hop_latency_us": {"ares/sensors/imu": {"n": n, "p50": 150.0, "p99": 300.0, "max": 400.0}}}}
    r = timing.analyse({"ares/sensors/imu": imu, "ares/control/command": ctl}, rep, 2.0,
                       {"rtt_us": [200.0, 250.0, 600.0], "sleep_late_us": [100.0, 300.0]})
    assert r["duration_s"] == 2.0
    s = r["nodes"]["sensors"]
    assert s["rate_hz"] == pytest.approx(100.0) and s["jitter_p99_ms"] == pytest.approx(0.4)
    assert s["compute_p99_ms"] == pytest.approx(0.5) and s["overruns"] == 0
    assert r["nodes"]["controller"]["rejected"] == 3 and r["nodes"]["controller"]["overruns"] == 1
    li = r["links"]["ares/control/command"]
    assert li["dropped"] == 2 and li["not_received"] == 2 and li["latency_p50_ms"] == pytest.approx(0.25)
    assert r["links"]["ares/sensors/imu"]["receivers"]["controller"]["latency_p99_ms"] == pytest.approx(0.3)
    assert r["e2e_latency_ms"]["n"] == n - 2 and r["e2e_latency_ms"]["p99"] == pytest.approx(3.25)
    assert r["e2e_latency_ms"]["unused_samples"] == 2  # the samples of the two lost commands: no latency
    assert set(r["floor"]) >= {"zenoh_rtt_p50_ms", "zenoh_rtt_p99_ms", "sleep_late_p99_ms"}
    assert "end to end" in timing.table(r)


def test_overruns_are_matched_to_machine_stalls():
    from aresim.launch.timing import in_stalls, sleep_lateness_us
    p = 10_000_000
    stalls = [(1_000 * p, 25 * p // 10)]  # the floor's wake-up due at 10 s came 25 ms late
    # due 1 period before, inside, 1 period after the late wake-up: in; 3 periods before / after: out
    deadlines = [999 * p, 1_001 * p, 1_003 * p, 997 * p, 1_004 * p]
    assert in_stalls(deadlines, stalls, p) == 3
    assert in_stalls([], stalls, p) == 0 and in_stalls(deadlines, [], p) == 0
    # a fake clock: the third sleep overshoots by 3 periods; that wake-up and the next (2 periods
    # late, no sleep) are stalls, the one after (1 period late) is not
    t = [0]
    seen = []

    def clock():
        return t[0]

    def sleep(s):
        t[0] += round(s * 1e9) + (3 * p if len(seen) == 2 else 0)
        seen.append(s)
    got = []
    late = sleep_lateness_us(0.01, 5, clock=clock, sleep=sleep, stalls=got)
    assert late[2] == 3 * p * 1e-3 and got == [(3 * p, 3 * p), (4 * p, 2 * p)], (late, got)


def test_e2e_pairs_each_sample_with_the_first_command_that_used_it():
    from aresim.launch.timing import e2e_ms
    ms = 1_000_000
    imu_f = np.array([0, 1, 2, 3])
    imu_st = imu_f * 10 * ms
    # commands 0..3; command 2 reused sample 1 (stale), command 3 used sample 3, none used sample 2
    ctl_f = np.array([0, 1, 2, 3])
    ctl_rx = ctl_f * 10 * ms + 1 * ms
    used = np.array([0, 1, 1, 3])
    f, lat = e2e_ms(imu_f, imu_st, ctl_f, ctl_rx, used)
    assert f.tolist() == [0, 1, 3] and np.allclose(lat, [1.0, 1.0, 1.0])
    f, lat = e2e_ms(imu_f, imu_st, ctl_f, ctl_rx, np.array([-1, 0, 0, 2]))  # each command a sample behind
    assert f.tolist() == [0, 2] and np.allclose(lat, [11.0, 11.0])
    f, lat = e2e_ms(imu_f, imu_st, ctl_f, ctl_rx)  # default: command k used sample k
    assert f.tolist() == [0, 1, 2, 3] and np.allclose(lat, 1.0)


def test_a_bridge_nodes_link_is_in_the_report_and_its_table():
    from aresim.nodes.fc_link import Link
    link = Link(("127.0.0.1", 9))
    link.counts.update(cycles=3, replies=2, lost=1, corrupt=4)
    link.rtt_ns, link.compute_ns = [100_000, 300_000], [5_000, 7_000]
    fc = dict(link.report(), link_policy_cycles=0)
    link.sock.close()
    assert fc["rtt_p50_ms"] == pytest.approx(0.2) and fc["fc_compute_max_ms"] == pytest.approx(0.007)
    assert fc["transport_max_ms"] == pytest.approx(0.293) and fc["rtt_jitter_max_ms"] == pytest.approx(0.2)
    rep = {"fc_bridge": {"rate_hz": 100.0, "published": {"ares/control/command": 3}, "cycles": 3, "overruns": 0,
                         "fc_link": fc}}
    r = timing.analyse({}, rep, 0.03)
    assert r["nodes"]["fc_bridge"]["fc_link"]["lost"] == 1
    text = timing.table(r)
    assert "flight-computer link of fc_bridge (udp 127.0.0.1:9): 3 cycles, 2 replies, lost 1" in text
    assert "corrupt 4" in text and "computer's compute" in text


@pytest.mark.parametrize("after_s", [0.6, 1.3, 2.5])
def test_ctrl_c_ends_aresim_timing_at_once_whenever_it_comes(tmp_path, after_s):
    """SIGINT while the floor starts, while the nodes start or in flight: exit 130 within seconds,
    the floor process and every node gone (an interrupted floor set-up once left a Zenoh session
    open, and the command never exited)."""
    import os
    import signal
    import subprocess
    import sys
    import time
    env = {**os.environ, "ARESIM_REGISTRY": str(tmp_path / "reg")}
    # as from a terminal: SIGINT at its default (a test run in the background inherits it ignored,
    # which exec keeps and a shell may not undo)
    dfl = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
           "os.execv(sys.executable, [sys.executable, '-m', 'aresim.cli', *sys.argv[1:]])")
    p = subprocess.Popen([sys.executable, "-c", dfl, "timing", "--port-base", "auto", "--duration", "8"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    time.sleep(after_s)
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    try:
        p.wait(timeout=20)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    err = p.stderr.read()
    # 130 from the command's own handler; killed by the signal when it came while the interpreter
    # was still starting (before any aresim code ran): either way at once
    assert p.returncode in (130, -signal.SIGINT) and time.monotonic() - t0 < 15, (p.returncode, err)
    time.sleep(1.0)
    try:
        os.killpg(p.pid, 0)  # anything left of its process group (the floor, a node)?
        left = True
    except ProcessLookupError:
        left = False
    assert not left, err


def test_timing_checks_the_graph_as_launch_check_does(tmp_path):
    """A node whose prefix is no program: aresim timing refuses it in one line before any process
    starts, as aresim launch --check does."""
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    cfg = tmp_path / "pfx.toml"
    text = (root / "launch" / "reference.toml").read_text()
    assert 'name = "sensors"\n' in text
    cfg.write_text(text.replace('name = "sensors"\n', 'name = "sensors"\nprefix = ["/nonexistent_prog"]\n', 1))
    r = subprocess.run([sys.executable, "-m", "aresim.cli", "timing", "--config", str(cfg), "--duration", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.strip().endswith(
        "node 'sensors': 'prefix' '/nonexistent_prog' is no executable file of this machine"), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
