"""The node set as separate OS processes over Zenoh, started by ``aresim launch``.

Each test starts the launcher as a subprocess (its own port range) and checks what it promises:
lockstep bit-identical to the in-process run, realtime rates, failure detection within 2 s with
every process gone, no orphans when the launcher itself is killed, clean Ctrl-C, malformed messages
rejected and counted without harm.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil_util import Proc, processes_of_run, run_id_of, running
from aresim import vehicle
from aresim.launch.recording_report import recording_counts
from aresim.launch.ports import free_port_base
from aresim.launch.verify import compare, recorded_messages, reference_messages

ROOT = Path(__file__).resolve().parent.parent

INJECT = r"""
import json, sys, time
sys.path.insert(0, %(root)r)
from aresim.nodes.common import zenoh_open
base, n, count = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
s = zenoh_open({"mode": "peer", "listen": [],
                "connect": ["tcp/127.0.0.1:%%d" %% (base + i) for i in range(n)]})
time.sleep(0.5)
# not protobuf, a header alone, a float where the frame goes, a quaternion of 2 elements
bad = [b"\xff\xffgarbage", bytes.fromhex("09000000000000f03f"), bytes.fromhex("09000000000000f03f11"),
       bytes.fromhex("09000000000000f03f1003180020002a100000000000000000000000000000f03f")]
for i in range(count):
    for key in ("ares/vehicle/state", "ares/sensors/imu", "ares/control/command", "ares/guidance/command"):
        s.put(key, bad[i %% len(bad)])
    time.sleep(0.01)
print("injected", flush=True)
time.sleep(0.5)
"""


class Launch(Proc):
    """``aresim launch`` in a subprocess, its output in a file (see ``hil_util.Proc``)."""

    def __init__(self, tmp_path, *args, port_base=None, env=None):
        self.base = port_base or free_port_base(8)
        self.summary = tmp_path / "summary.json"
        super().__init__(tmp_path, "launch", "--port-base", str(self.base), "--summary", str(self.summary), *args,
                         env=env)

    def summary_json(self):
        return json.loads(self.summary.read_text())


def inject(base, n, count=20):
    code = INJECT % {"root": str(ROOT)}
    return subprocess.Popen([sys.executable, "-c", code, str(base), str(n), str(count)], stdout=subprocess.PIPE,
                            text=True)


def status_pids(path, frame_s=0.01):
    """{node: its pids} of the status messages of a recording, whose headers must hold t_s = k dt
    (the recorder's own, which says the newest sample it wrote, included)."""
    from mcap.reader import make_reader

    from aresim.messages.types import STATUS, decode
    pids = {}
    with open(path, "rb") as f:
        for _s, ch, msg in make_reader(f).iter_messages():
            if ch.topic.endswith("/status"):
                m = decode(STATUS, msg.data)
                assert abs(m["t_s"] - m["frame"] * frame_s) < 1e-9, (ch.topic, m["t_s"], m["frame"])
                pids.setdefault(m["node"], set()).add(m["pid"])
    return pids


# --- lockstep ---------------------------------------------------------------------------------------------

def test_lockstep_full_ascent_is_bit_identical_to_the_in_process_run(tmp_path, design_wind_flight):
    """128 s in lockstep, recorded, with malformed messages injected mid-flight: every message of the
    four data topics equals the in-process run's (max difference 0), the malformed ones are rejected
    and counted by the nodes, and >= 4 distinct pids publish status."""
    rec = tmp_path / "lockstep.mcap"
    la = Launch(tmp_path, "--clock", "lockstep", "--record", str(rec))
    la.wait_for("starting the lockstep clock")
    inj = inject(la.base, 6)
    rc = la.wait()
    inj.wait(30)
    log = la.text()
    assert rc == 0, log
    s = la.summary_json()
    assert s["frames"] == 12800 and s["sim_s"] == pytest.approx(128.0)
    print(f"lockstep: 128 s in {s['wall_s']:.2f} s wall = {s['real_time_factor']:.1f}x real time")
    assert s["real_time_factor"] > 2.0
    # reference.toml flies the design wind
    res = compare(recorded_messages(rec), reference_messages(vehicle.load(wind="design"), design_wind_flight))
    for key, r in res.items():
        assert r["identical"] and r["max_abs_diff"] == 0.0 and r["missing"] == 0, (key, r)
    assert res["ares/vehicle/state"]["compared"] == 12801 and res["ares/vehicle/condition"]["compared"] == 641
    pids = status_pids(rec)
    assert {"dynamics", "sensors", "guidance", "controller", "recorder"} <= set(pids)
    assert len({p for ps in pids.values() for p in ps}) >= 4
    assert s["distinct_pids"] >= 4
    # the injected payloads reached the nodes (before or during the flight) and were rejected, counted
    rejected = {n: sum(r["rejected"].values()) for n, r in s["nodes"].items()}
    if "injected" in inj.stdout.read():
        assert rejected["sensors"] > 0 and rejected["dynamics"] > 0 and rejected["controller"] > 0, rejected
        assert "rejected a message on ares/vehicle/state" in log
    assert s["recording"]["complete"], s["recording"]
    assert not s["left_running"]


def test_lockstep_with_wind_and_sensor_noise_is_bit_identical(tmp_path):
    """The wind profile and the sensor noise reach every node: gust wind, noise seed 7."""
    from aresim import vehicle
    from aresim.flight import simulate
    from aresim.vehicle import sensor_dispersion
    rec = tmp_path / "gust.mcap"
    la = Launch(tmp_path, "--duration", "4", "--wind", "gust", "--sensor-noise", "--noise-seed", "7",
                "--record", str(rec))
    assert la.wait() == 0, la.text()
    # the guidance runs ahead of the plant in lockstep: its commands wait in the controller's queue,
    # counted as queued, not as hop latency; its work (done in the start handler) is in its CPU time
    s = la.summary_json()
    g = s["nodes"]["controller"]["hop_latency_us"]["ares/guidance/command"]
    assert g.get("queued", 0) >= 30 and g["n"] + g["queued"] == 40 and (g["n"] == 0 or g["p99"] < 100_000), g
    assert s["nodes"]["guidance"]["cpu_s"] > 1e-3 and s["nodes"]["guidance"]["wall_s"] > 1e-3, s["nodes"]["guidance"]
    veh = vehicle.load(wind="gust")
    ref = simulate(veh, 4.0, sensor_dispersion(veh, 7))
    res = compare(recorded_messages(rec), reference_messages(veh, ref))
    assert all(r["identical"] for r in res.values()), res
    nominal = simulate(vehicle.load(), 4.0)  # and it is not the nominal flight
    assert (ref.imu[:400] != nominal.imu[:400]).any()


def test_lockstep_blended_controller_through_its_filter_switch_is_bit_identical(tmp_path):
    """The beyond-paper controller in the node set, 70 s: past the switch to its second filter set
    (coefficients interpolated over 60-65 s), the same bits as in process."""
    from aresim import vehicle
    from aresim.flight import simulate
    rec = tmp_path / "blended.mcap"
    la = Launch(tmp_path, "--duration", "70", "--controller", "blended", "--record", str(rec))
    assert la.wait() == 0, la.text()
    veh = vehicle.load(wind="design", controller="blended")
    assert list(veh.controller.filter_t_s) == [60.0, 65.0]
    res = compare(recorded_messages(rec), reference_messages(veh, simulate(veh, 70.0)))
    assert all(r["identical"] and r["compared"] > 0 for r in res.values()), res


def test_lockstep_without_transport_delay_is_bit_identical(tmp_path):
    """A vehicle with no actuator transport delay: the dynamics then waits for the command of the
    frame before (no slot to fill later), and the flight is still the in-process one."""
    from aresim import vehicle
    from aresim.flight import simulate
    text = (ROOT / "aresim" / "data" / "ares_i.toml").read_text()
    assert "transport_delay_s = { value = 0.01," in text
    vf = tmp_path / "no_delay.toml"
    vf.write_text(text.replace("transport_delay_s = { value = 0.01,", "transport_delay_s = { value = 0.0,", 1))
    rec = tmp_path / "d0.mcap"
    la = Launch(tmp_path, "--duration", "3", "--vehicle", str(vf), "--record", str(rec))
    assert la.wait() == 0, la.text()
    veh = vehicle.load(vf)
    assert veh.delay_frames == 0
    res = compare(recorded_messages(rec), reference_messages(veh, simulate(veh, 3.0)))
    assert all(r["identical"] and r["compared"] > 0 for r in res.values()), res


# --- realtime ---------------------------------------------------------------------------------------------

def _check_rates(s, tol=0.01):
    ch = s["channels"]
    nominal = {"ares/vehicle/state": 100.0, "ares/sensors/imu": 100.0, "ares/control/command": 100.0,
               "ares/guidance/command": 10.0}
    for key, rate in nominal.items():
        c = ch[key]
        assert c["nominal_hz"] == rate
        assert abs(c["rate_hz"] / rate - 1.0) < tol, (key, c)
        for k in ("jitter_std_us", "jitter_p99_us", "jitter_max_us"):
            assert c[k] >= 0.0
        # nothing lost on the way: the launcher heard every message its publisher put
        published = [r["published"][key] for r in s["nodes"].values() if key in r.get("published", {})]
        assert published == [c["n"]], (key, c, published)
        # frames due over the whole flight that were never published: the sensors' first tick, 2 ms
        # after the clock's start, can come before state_0 has arrived (then frame 0 has no sample and
        # the controller counts it stale), and a host stall at the start can cost the next tick too;
        # a node more than 10 frames behind skips ahead. Beyond those, 1 % of the flight's frames.
        allowed = (1 if key == "ares/sensors/imu" else 0) + int(0.01 * (c["n"] + c["missing_frames"]))
        assert c["missing_frames"] <= allowed, (key, c)
        print(f"{key}: {c['rate_hz']:.3f} Hz, period jitter std {c['jitter_std_us']:.0f} us, "
              f"p99 {c['jitter_p99_us']:.0f} us, max {c['jitter_max_us']:.0f} us")


def _check_schedule(s, rec, veh, duration):
    """With every input fresh (no stale one) realtime follows the lockstep schedule: same bits."""
    from aresim.flight import simulate
    stale = {n: r.get("stale_inputs", 0) for n, r in s["nodes"].items()}
    print(f"stale inputs: {stale}")
    if not any(stale.values()):
        res = compare(recorded_messages(rec), reference_messages(veh, simulate(veh, duration)))
        assert all(r["identical"] for r in res.values()), res


def test_realtime_short_run_holds_the_rates(tmp_path):
    rec = tmp_path / "rt.mcap"
    la = Launch(tmp_path, "--clock", "realtime", "--duration", "6", "--record", str(rec))
    la.wait_for("starting the realtime clock")
    inj = inject(la.base, 6, count=10)
    rc = la.wait()
    inj.wait(30)
    assert rc == 0, la.text()
    s = la.summary_json()
    _check_rates(s)
    assert s["real_time_factor"] == pytest.approx(1.0, abs=0.02)
    assert s["nodes"]["dynamics"]["wake_late_us"]["n"] == 601
    assert s["recording"]["complete"]
    if "injected" in inj.stdout.read():
        assert sum(sum(r["rejected"].values()) for r in s["nodes"].values()) > 0
    _check_schedule(s, rec, vehicle.load(wind="design"), 6.0)


@pytest.mark.slow
def test_realtime_30s_rates_within_one_percent(tmp_path):
    rec = tmp_path / "rt.mcap"
    la = Launch(tmp_path, "--clock", "realtime", "--duration", "30", "--record", str(rec))
    rc = la.wait()
    assert rc == 0, la.text()
    s = la.summary_json()
    _check_rates(s)
    assert s["recording"]["complete"]
    _check_schedule(s, rec, vehicle.load(wind="design"), 30.0)


# --- failures ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("module", ["aresim.nodes.dynamics", "aresim.nodes.sensors", "aresim.nodes.guidance",
                                    "aresim.nodes.controller", "recorder"])
def test_sigkill_of_any_node_fails_the_launch_within_2s(tmp_path, module):
    la = Launch(tmp_path, "--clock", "lockstep", "--record", str(tmp_path / "k.mcap"))
    la.wait_for("starting the lockstep clock")
    time.sleep(0.5)
    kids = la.children()
    rec = next(m for m in kids if "recorder" in m)
    mod = rec if module == "recorder" else module
    pids = list(kids.values())
    run_id = run_id_of(la.children().values())
    t0 = time.monotonic()
    os.kill(kids[mod], signal.SIGKILL)
    rc = la.wait(10)
    dt = la.t_exit - t0
    log = la.text()
    name = "recorder" if module == "recorder" else module.rsplit(".", 1)[1]
    assert rc != 0
    assert dt < 2.0, (dt, log)
    assert f"FAILED: node '{name}'" in log and "SIGKILL" in log, log
    assert not [p for p in pids if running(p)], log
    assert not processes_of_run(run_id)
    print(f"SIGKILL {name}: launch exited {rc} after {dt:.2f} s")


def test_sigstopped_node_is_named_and_killed_within_2s(tmp_path):
    la = Launch(tmp_path, "--clock", "lockstep")
    la.wait_for("starting the lockstep clock")
    time.sleep(0.3)
    kids = la.children()
    t0 = time.monotonic()
    os.kill(kids["aresim.nodes.controller"], signal.SIGSTOP)
    rc = la.wait(10)
    dt = la.t_exit - t0
    log = la.text()
    assert rc != 0 and dt < 2.0, (dt, log)
    assert "FAILED: node 'controller'" in log and "stopped answering" in log, log
    assert not [p for p in kids.values() if running(p)]
    print(f"SIGSTOP controller: launch exited {rc} after {dt:.2f} s")


def test_killing_the_launcher_leaves_no_orphans(tmp_path):
    la = Launch(tmp_path, "--clock", "lockstep", "--record", str(tmp_path / "o.mcap"))
    la.wait_for("starting the lockstep clock")
    kids = la.children()
    run_id = run_id_of(la.children().values())
    la.proc.kill()
    la.proc.wait()
    end = time.monotonic() + 3.0
    while time.monotonic() < end and processes_of_run(run_id):
        time.sleep(0.05)
    assert not processes_of_run(run_id), kids
    assert not [p for p in kids.values() if running(p)]


def test_ctrl_c_stops_everything_cleanly(tmp_path):
    rec = tmp_path / "c.mcap"
    la = Launch(tmp_path, "--clock", "realtime", "--duration", "60", "--record", str(rec))
    la.wait_for("starting the realtime clock")
    time.sleep(2.0)
    kids = la.children()
    la.proc.send_signal(signal.SIGINT)
    rc = la.wait(60)
    assert rc == 130, la.text()
    assert "interrupted" in la.text()
    assert not [p for p in kids.values() if running(p)]
    counts = recording_counts(rec)  # the recorder finished its file
    assert counts is not None and counts.get("ares/vehicle/state", 0) > 100


def test_a_bad_node_option_is_named_before_anything_starts(tmp_path):
    """A node option its own parser refuses is named from the launch file, no process started."""
    cfg = tmp_path / "broken.toml"
    text = (ROOT / "launch" / "reference.toml").read_text()
    assert 'args = ["--input-wait-ms", "5"]' in text
    cfg.write_text(text.replace('args = ["--input-wait-ms", "5"]', 'args = ["--stale-limit", "0"]'))
    la = Launch(tmp_path, "--config", str(cfg))
    rc = la.wait(120)
    assert rc == 2, la.text()
    assert la.text().strip() == ("aresim launch: error: broken.toml: node 'controller': args: argument "
                                 "--stale-limit: must be in [1, 2**63), got '0'"), la.text()
    # --help would print and end the node at once (the launch then flew nothing and said 0); the rate
    # and phase are the node's own fields, which a repeat in args would silently lose to
    for args, words in (('args = ["--help"]', "args: --help is not an argument of a run"),
                        ('args = ["--rate-hz", "50"]', "args: --rate-hz is not an argument of a run")):
        cfg.write_text(text.replace('args = ["--input-wait-ms", "5"]', args))
        la = Launch(tmp_path, "--config", str(cfg), "--check")
        assert la.wait(120) == 2 and f"node 'controller': {words}" in la.text(), la.text()
    # waits that would hang a node: the controller's input wait, the bridge's link timeout and spin
    hil = (ROOT / "launch" / "hil.toml").read_text()
    bridge = 'args = ["--input-wait-ms", "5", "--reply-timeout-ms", "3"]'
    assert bridge in hil
    for args, words in (('args = ["--input-wait-ms", "1e9"]', "argument --input-wait-ms: must be at most 1000"),
                        ('args = ["--link-timeout-s", "1e300"]', "argument --link-timeout-s: must be at most 3600 s"),
                        ('args = ["--spin-us", "1e12"]', "argument --spin-us: must be at most 10000 us")):
        cfg.write_text(hil.replace(bridge, args))
        la = Launch(tmp_path, "--config", str(cfg), "--check")
        assert la.wait(120) == 2 and f"node 'fc_bridge': args: {words}" in la.text(), la.text()


def test_startup_failure_is_named(tmp_path):
    """A node that exits while starting (here: a module of the lab's that passes the checks, declaring
    no topics, and exits with status 3 at once) is named with its exit status."""
    (tmp_path / "dies_at_start.py").write_text("INPUTS = ()\nOUTPUTS = ()\n\n\ndef main():\n    raise SystemExit(3)\n\n\n"
                                               "if __name__ == '__main__':\n    main()\n")
    cfg = tmp_path / "late.toml"
    cfg.write_text((ROOT / "launch" / "reference.toml").read_text() + '\n[[node]]\nname = "doomed"\nmodule = "dies_at_start"\n')
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(tmp_path), os.environ.get("PYTHONPATH")) if p))
    la = Launch(tmp_path, "--config", str(cfg), env=env)
    rc = la.wait(120)
    assert rc == 1, la.text()
    assert "FAILED: node 'doomed'" in la.text() and "exited with status 3" in la.text(), la.text()


def test_a_node_may_not_fly_its_own_vehicle_or_wind(tmp_path):
    """The nodes of one run fly one vehicle in one wind: a node's --vehicle or --wind other than the
    run's is refused before anything starts (the controller would fly another vehicle than the plant)."""
    text = (ROOT / "launch" / "reference.toml").read_text()
    assert 'args = ["--input-wait-ms", "5"]' in text
    dyn = 'module = "aresim.nodes.dynamics"\n'
    assert dyn in text
    for old, new, words in (('args = ["--input-wait-ms", "5"]', 'args = ["--input-wait-ms", "5", "--vehicle", "gone.toml"]',
                             "node 'controller': args: --vehicle gone.toml differs from the run's"),
                            (dyn, dyn + 'args = ["--wind", "gust"]\n', "node 'dynamics': args: --wind gust differs from the run's (design)")):
        cfg = tmp_path / "own.toml"
        cfg.write_text(text.replace(old, new, 1))
        la = Launch(tmp_path, "--config", str(cfg), "--check")
        assert la.wait(120) == 2 and words in la.text(), la.text()


def test_a_missing_module_is_refused_before_anything_starts(tmp_path):
    cfg = tmp_path / "broken.toml"
    cfg.write_text((ROOT / "launch" / "reference.toml").read_text() +
                   '\n[[node]]\nname = "ghost"\nmodule = "aresim.nodes.does_not_exist"\n')
    la = Launch(tmp_path, "--config", str(cfg))
    assert la.wait(120) == 2
    assert "broken.toml: node 'ghost': module 'aresim.nodes.does_not_exist' not found" in la.text()
    assert "alive" not in la.text()
    for module, words in (("os", "module 'os' is not a node: it declares no INPUTS and OUTPUTS and no main()"),
                          ("aresim.nodes", "module 'aresim.nodes' is a package without __main__")):
        cfg.write_text((ROOT / "launch" / "reference.toml").read_text() + f'\n[[node]]\nname = "ghost"\nmodule = "{module}"\n')
        la = Launch(tmp_path, "--config", str(cfg), "--check")
        assert la.wait(120) == 2 and words in la.text(), la.text()


def test_a_diverging_flight_stops_the_node_set_in_plain_words(tmp_path):
    """Vehicle data that pass every check but diverge (a cg 1,000 ft off the axis): the dynamics node's
    first non-finite state is refused by the contract, and the node says so in a line, no traceback."""
    from aresim.vehicle import DEFAULT_VEHICLE
    text = DEFAULT_VEHICLE.read_text()
    old = "cg_liftoff_ft = { value = [220.31, 0.02,"
    assert old in text
    vf = tmp_path / "cg.toml"
    vf.write_text(text.replace(old, "cg_liftoff_ft = { value = [220.31, 1000.0,", 1))
    la = Launch(tmp_path, "--duration", "5", "--vehicle", str(vf))
    assert la.wait(120) == 1, la.text()
    assert ("[dynamics] stopped: it made a message the contract refuses (ares/vehicle/state: field 'r_eci_ft' holds "
            "a non-finite number)") in la.text() and "Traceback" not in la.text(), la.text()
    assert "FAILED: node 'dynamics'" in la.text()


def test_a_prefix_that_is_no_program_is_refused_before_anything_starts(tmp_path):
    """A prefix whose program this machine does not have (it runs here, whatever it starts elsewhere):
    --check says so in one line, exit 2, and so does a launch, before any node starts; the same
    --fault twice is refused, not one of them kept."""
    text = (ROOT / "launch" / "reference.toml").read_text()
    cfg = tmp_path / "noprefix.toml"
    for prog, words in (("/nonexistent/wrap", "is no executable file of this machine"),
                        ("no-such-wrapper-program", "is no program on the PATH of this machine")):
        cfg.write_text(text.replace('module = "aresim.nodes.sensors"',
                                    f'module = "aresim.nodes.sensors"\nprefix = ["{prog}"]', 1))
        for extra in (("--check",), ("--duration", "1")):
            la = Launch(tmp_path, "--config", str(cfg), *extra)
            assert la.wait(60) == 2, la.text()
            assert la.text().strip() == (f"aresim launch: error: noprefix.toml: node 'sensors': 'prefix' {prog!r} "
                                         f"{words}"), la.text()
    la = Launch(tmp_path, "--check", "--fault", "sensors:drop=0.1", "--fault", "sensors:drop=0.9")
    assert la.wait(60) == 2 and "sensors:drop is given twice" in la.text(), la.text()


# --- checks of the whole run before it starts --------------------------------------------------------------

REFERENCE = (ROOT / "launch" / "reference.toml").read_text()


def launch_check(*args, cwd=ROOT):
    """(exit status, stdout, stderr) of ``aresim launch --check ARGS``."""
    p = subprocess.run([sys.executable, "-m", "aresim.cli", "launch", "--check", *args], cwd=str(cwd),
                       capture_output=True, text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr.strip()


def refused(*args):
    """The one line of a --check that must fail with exit 2."""
    rc, out, err = launch_check(*args)
    assert rc == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, (rc, out, err)
    return err


def with_node(tmp_path, *tables, name="extra.toml"):
    path = tmp_path / name
    path.write_text(REFERENCE + "".join(f"\n[[node]]\n{t}\n" for t in tables))
    return path


RECORDER = 'name = "{name}"\nmodule = "aresim.nodes.recorder"\nargs = ["--out", "{out}"]\nready = "stdout"\nsink = true'


def test_two_writers_of_one_file_are_refused_naming_both(tmp_path):
    dup = tmp_path / "dup.mcap"
    cfg = with_node(tmp_path, RECORDER.format(name="rec2", out=dup))
    base = str(free_port_base(8))
    for option, value in (("--record", str(dup)), ("--summary", str(dup)), ("--rerun", f"save:{dup}")):
        err = refused("--config", str(cfg), "--port-base", base, option, value)
        label = "--rerun save:" if option == "--rerun" else option
        assert err == (f"aresim launch: error: extra.toml: {label} {dup} is also the output of node 'rec2' (--out): "
                       "two writers of one file leave it corrupt"), err
    # the same file by another name
    (tmp_path / "sub").mkdir()
    other = tmp_path / "sub" / ".." / "dup.mcap"
    err = refused("--config", str(cfg), "--port-base", base, "--record", str(other))
    assert f"--record {other} is also the output of node 'rec2' (--out)" in err, err
    both = with_node(tmp_path, RECORDER.format(name="rec2", out=dup), RECORDER.format(name="rec3", out=dup),
                     name="both.toml")
    err = refused("--config", str(both), "--port-base", base)
    assert err == (f"aresim launch: error: both.toml: node 'rec3' (--out) {dup} is also the output of node 'rec2' "
                   "(--out): two writers of one file leave it corrupt"), err
    assert not dup.exists()
    rc, out, err = launch_check("--config", str(cfg), "--port-base", base, "--record", str(tmp_path / "own.mcap"),
                                "--summary", str(tmp_path / "s.json"))
    assert rc == 0 and "every check passed" in out, err


def test_a_foxglove_port_of_the_zenoh_mesh_is_refused(tmp_path):
    """The mesh listens on base_port .. base_port + nodes (the --foxglove node included): a Foxglove
    server there would fail to listen, or take a node's port, once the run had started."""
    base = free_port_base(8)
    for port in (base, base + 1, base + 5):  # the launcher's, the first node's, the Foxglove node's own
        err = refused("--port-base", str(base), "--foxglove", str(port))
        assert err == (f"aresim launch: error: reference.toml: --foxglove {port} is a port of the Zenoh mesh "
                       f"({base}..{base + 5} on 127.0.0.1: the launcher's and one per node): choose another port or "
                       "--port-base"), err
    rc, out, err = launch_check("--port-base", str(base + 1), "--foxglove", str(base))
    assert rc == 0 and "foxglove (aresim.nodes.foxglove_bridge, -, sink)" in out, err
    # auto picks a range around the Foxglove port, never over it
    rc, out, err = launch_check("--port-base", "auto", "--foxglove", str(free_port_base(1)))
    assert rc == 0, err


def test_the_default_launch_file_is_an_input_the_outputs_may_not_be():
    """Without --config the run still reads launch/reference.toml: no output may replace it."""
    ref = ROOT / "launch" / "reference.toml"
    before = ref.read_bytes()
    for option, value, label in (("--summary", str(ref), "--summary"), ("--rerun", f"save:{ref}", "--rerun save:"),
                                 ("--record", str(ref), "--record")):
        err = refused(option, value)
        assert err == f"aresim launch: error: {label} {ref} is also the launch file: writing it would destroy that", err
    rel = Path("launch") / "reference.toml"  # the same file, as the default finds it from the repository
    err = refused("--summary", str(rel))
    assert "is also the launch file" in err, err
    assert ref.read_bytes() == before


def test_faults_a_sink_cannot_apply_are_refused(tmp_path):
    rec = str(tmp_path / "r.mcap")
    for fault in ("recorder:drop=0.5", "recorder:compute_ms=2", "recorder:delay_ms=1"):
        key = fault.split(":")[1].split("=")[0]
        err = refused("--clock", "realtime", "--record", rec, "--fault", fault)
        assert err.startswith(f"aresim launch: error: reference.toml: fault '{key}' of node 'recorder' acts in a "
                              "flight node's ticks and data publishes, and 'recorder' is a sink"), err
    err = refused("--clock", "realtime", "--rerun", f"save:{tmp_path / 'v.rrd'}", "--fault", "viewer:drop=0.1")
    assert "fault 'drop' of node 'viewer'" in err and "is a sink" in err, err
    cfg = with_node(tmp_path, RECORDER.format(name="rec2", out=tmp_path / "r2.mcap")
                    + "\nenv = { ARESIM_FAULTS = '{\"drop\": 0.5}' }")
    err = refused("--config", str(cfg), "--clock", "realtime")
    assert "node 'rec2': env ARESIM_FAULTS acts in a flight node's ticks" in err, err
    # what a sink can take: a signal or a link delay
    for fault in ("recorder:stop_at_s=1", "recorder:link_delay_ms=1"):
        rc, _out, err = launch_check("--clock", "realtime", "--record", rec, "--fault", fault,
                                     "--port-base", str(free_port_base(8)))
        assert rc == 0, (fault, err)


def test_a_value_just_past_a_limit_is_printed_as_given(tmp_path):
    """Rounded to 6 digits, 10.0000001 reads as the 10 it is compared with: the message would say
    what passes is refused."""
    err = refused("--duration", "600.0001")
    assert err.endswith("--duration must be at most 600 s, got 600.0001"), err
    cases = ((("rate_hz = 10.0\n", "rate_hz = 10.0000001\n"),
              "node 'guidance': rate_hz 10.0000001 does not match the vehicle data's 10 Hz"),
             (("phase_ms = 2.0\n", "phase_ms = 10.0000001\n"), "it must be in [0, 10) ms, got 10.0000001"),
             (("rate_hz = 10.0\n", "rate_hz = 1000.0000001\n"), "'rate_hz' must be in (0, 1000] Hz, got 1000.0000001"),
             (("stop_timeout_s = 1.0 ", "stop_timeout_s = 3600.000001 "),
              "field 'stop_timeout_s' must be positive and at most 3600 s, got 3600.000001"))
    for (old, new), words in cases:
        assert old in REFERENCE
        cfg = tmp_path / "past.toml"
        cfg.write_text(REFERENCE.replace(old, new, 1))
        err = refused("--config", str(cfg))
        assert err.endswith(words), err
    err = refused("--clock", "realtime", "--duration", "2", "--fault", "sensors:kill_at_s=2.0000001")
    assert "fault 'kill_at_s' = 2.0000001 s of node 'sensors' is not within the 2 s flight" in err, err


def test_check_prints_the_rate_a_node_runs_at(tmp_path):
    """A node without rate_hz runs at its module's nominal rate for the vehicle: --check prints that."""
    cfg = tmp_path / "norate.toml"
    assert REFERENCE.count("rate_hz = 10.0\n") == 1
    cfg.write_text(REFERENCE.replace("rate_hz = 10.0\n", "", 1).replace("rate_hz = 100.0\n", "", 1))
    rc, out, err = launch_check("--config", str(cfg), "--rerun", f"save:{tmp_path / 'v.rrd'}")
    assert rc == 0, err
    assert "dynamics (aresim.nodes.dynamics, 100 Hz)" in out and "guidance (aresim.nodes.guidance, 10 Hz)" in out, out
    assert "viewer (aresim.nodes.viewer, -, sink)" in out, out


@pytest.mark.parametrize("name, ok", [("sënsors", False), ("s" * 300, False), ("s" * 65, False), ("ﬁ", False),
                                      ("s" * 64, True), ("imu_b-2", True)])
def test_a_node_name_is_ascii_letters_digits_and_dashes(tmp_path, name, ok):
    from aresim.launch.spec import LaunchError, load_spec
    cfg = tmp_path / "name.toml"
    cfg.write_text(REFERENCE.replace('name = "sensors"', f'name = "{name}"', 1))
    if ok:
        assert load_spec(cfg).nodes[1].name == name
        return
    with pytest.raises(LaunchError) as e:
        load_spec(cfg)
    msg = str(e.value)
    assert msg.startswith("name.toml [[node]] #2: 'name' must be a word of 1 to 64 ASCII letters, digits, - and _, "
                          "got "), msg
    assert len(msg) < 200, msg


def test_the_port_probe_says_why_nothing_can_listen():
    """One probe for the launcher's ports and the Foxglove server's: the errno of a taken port, of an
    address the machine does not have, and of IPv6 loopback like IPv4's."""
    import errno
    import socket

    from aresim.launch.ports import bind_error, port_free
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        assert bind_error("127.0.0.1", port).errno == errno.EADDRINUSE and not port_free("127.0.0.1", port)
    assert bind_error("192.0.2.1", port).errno == errno.EADDRNOTAVAIL  # TEST-NET-1: nobody's address
    if socket.has_ipv6 and bind_error("::1", 0) is None:
        with socket.socket(socket.AF_INET6) as held6:
            held6.bind(("::1", 0))
            held6.listen()
            assert bind_error("::1", held6.getsockname()[1]).errno == errno.EADDRINUSE
