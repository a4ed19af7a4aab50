"""launch/hil.toml: the node set with the C flight computer in the controller's place, on the UDP link.
In lockstep its flight equals the in-process run (``aresim run``) bit for bit, with and without an
impaired link; in realtime ``aresim timing`` reports the link. Built with cc (skipped without it)."""
import json
import re

import pytest

from aresim.launch.verify import compare, recorded_messages, reference_messages

from fsw_c_util import need_cc
from hil_util import ROOT
from test_launch import Launch

FULL_ASCENT_S = 128.0


def hil_file(tmp_path, fc=None, extra=()):
    """launch/hil.toml, its bridge's args extended (and pointed at the computer built for the test)."""
    text = (ROOT / "launch" / "hil.toml").read_text()
    args = ["--input-wait-ms", "5", "--reply-timeout-ms", "3", *extra] + (["--fc-program", str(fc)] if fc else [])
    text, n = re.subn(r'args = \["--input-wait-ms", "5", "--reply-timeout-ms", "3"\]', "args = " + json.dumps(args), text)
    assert n == 1
    path = tmp_path / "hil.toml"
    path.write_text(text)
    return path


def fly(tmp_path, duration_s, veh, ref, extra=(), launch_args=()):
    need_cc()
    from aresim.build_c import build_program
    fc = build_program(tmp_path / "aresim_fc")
    rec = tmp_path / "hil.mcap"
    la = Launch(tmp_path, "--config", str(hil_file(tmp_path, fc, extra)), "--clock", "lockstep",
                "--duration", str(duration_s), "--record", str(rec), *launch_args)
    rc = la.wait()
    assert rc == 0, la.text()
    res = compare(recorded_messages(rec), reference_messages(veh, ref))
    return res, la.summary_json()


def test_lockstep_with_the_c_computer_equals_aresim_run(tmp_path, design_wind_flight):
    """The full ascent (12,800 cycles through the C computer), in the design wind as hil.toml and
    aresim run fly it: every message of the four data topics equals the in-process run's, the
    commands included (max difference 0)."""
    from aresim import vehicle
    res, s = fly(tmp_path, FULL_ASCENT_S, vehicle.load(wind="design"), design_wind_flight)
    n = round(FULL_ASCENT_S * 100)
    for key, r in res.items():
        assert r["identical"] and r["max_abs_diff"] == 0.0 and r["missing"] == 0, (key, r)
    assert res["ares/control/command"]["compared"] == n
    link = s["nodes"]["fc_bridge"]["fc_link"]
    # (a reply slower than --resend-ms in a machine stall makes a resend: counted, harmless)
    assert (link["cycles"], link["replies"], link["lost"], link["corrupt"]) == (n, n, 0, 0)


def test_lockstep_through_an_impaired_link_is_still_the_same_flight(tmp_path):
    """In gusts with sensor noise, 5 % of the datagrams lost, 5 % corrupted, 5 % duplicated, both
    ways: the bridge resends, the computer answers a repeated cycle with its reply, every fault is
    counted, and the flight is the in-process one."""
    from aresim import vehicle
    from aresim.flight import simulate
    from aresim.vehicle import sensor_dispersion
    veh = vehicle.load(wind="gust")
    res, s = fly(tmp_path, 5.0, veh, simulate(veh, 5.0, sensor_dispersion(veh, 7)),
                 ("--link-drop", "0.05", "--link-corrupt", "0.05", "--link-duplicate", "0.05", "--resend-ms", "5"),
                 ("--wind", "gust", "--sensor-noise", "--noise-seed", "7"))
    assert all(r["identical"] and r["missing"] == 0 for r in res.values()), res
    link = s["nodes"]["fc_bridge"]["fc_link"]
    inj = link["injected"]
    assert min(inj.values()) > 10, inj
    assert link["resent"] > 0 and link["fc_repeats"] > 0 and link["duplicate"] > 0
    assert link["fc_rejected"] + link["corrupt"] == inj["corrupted"] and link["lost"] == 0
    assert link["replies"] == link["cycles"] == 500


def test_a_computer_started_by_the_user_on_its_own_address(tmp_path):
    """--fc-address: the bridge talks to a computer it did not start (as a board on the rig's network
    would be, here on loopback), from a block written by aresim export-fsw."""
    import subprocess
    import sys
    from aresim.flight import simulate
    from aresim.build_c import build_program
    need_cc()
    fc = build_program(tmp_path / "aresim_fc")
    block = tmp_path / "ares_i.fswp"
    p = subprocess.run([sys.executable, "-m", "aresim.cli", "export-fsw", "--out", str(block)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    board = subprocess.Popen([str(fc), "--params", str(block)], stdout=subprocess.PIPE, text=True)
    try:
        address = board.stdout.readline().strip().rsplit(" ", 1)[1]
        rec = tmp_path / "ext.mcap"
        la = Launch(tmp_path, "--config", str(hil_file(tmp_path, None, ("--fc-address", address))),
                    "--duration", "2", "--record", str(rec))
        assert la.wait() == 0, la.text()
        from aresim import vehicle
        veh = vehicle.load(wind="design")  # hil.toml's wind
        res = compare(recorded_messages(rec), reference_messages(veh, simulate(veh, 2.0)))
        assert all(r["identical"] and r["missing"] == 0 for r in res.values()), res
        assert board.wait(10) == 0  # told to leave at the end of the flight
    finally:
        if board.poll() is None:
            board.kill()


@pytest.mark.parametrize("args, said", [
    (("--fc-address", "192.168.7.2:5000"), "--fc-address 192.168.7.2:5000 is not on loopback"),
    (("--fc-program", "/nonexistent/aresim_fc"), "--fc-program /nonexistent/aresim_fc: no such program"),
    (("--fc-program", "/tmp"), "--fc-program /tmp: not an executable file"),
    (("--fc-program", __file__), f"--fc-program {__file__}: not an executable file"),
    (("--link-drop", "2"), "argument --link-drop: must be at most 1"),
])
def test_bad_link_options_are_refused_before_any_process_starts(tmp_path, args, said):
    import subprocess
    import sys
    path = hil_file(tmp_path, None, args)
    p = subprocess.run([sys.executable, "-m", "aresim.cli", "launch", "--config", str(path), "--check"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert f"node 'fc_bridge': args: {said}" in p.stderr, p.stderr


def test_an_executable_that_is_no_program_is_refused_before_any_process_starts(tmp_path):
    import subprocess
    import sys
    fake = tmp_path / "aresim_fc"
    fake.write_text("not a program\n")
    fake.chmod(0o755)
    p = subprocess.run([sys.executable, "-m", "aresim.cli", "launch", "--config",
                        str(hil_file(tmp_path, None, ("--fc-program", str(fake)))), "--check"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "not a program (neither an ELF binary nor a #! script)" in p.stderr, p.stderr


@pytest.mark.parametrize("extra, said", [
    ((), "no answer to the start of the flight in 1 s"),
    (("--link-drop", "1"), "no valid reply to cycle 0 in 1 s"),
])
def test_lockstep_without_an_answer_fails_naming_the_link(tmp_path, extra, said):
    """Nothing answers at --fc-address (a port that takes the datagrams and never replies), or every
    cycle is lost: after --link-timeout-s the bridge names the link, and the launch fails naming the node."""
    import socket
    import subprocess
    from aresim.build_c import build_program
    need_cc()
    quiet = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    quiet.bind(("127.0.0.1", 0))
    port = quiet.getsockname()[1]
    board = None
    if extra:  # a computer that answers the start, then sees no cycle
        quiet.close()
        board = subprocess.Popen([str(build_program(tmp_path / "aresim_fc")), "--params", str(_block(tmp_path)),
                                  "--listen", f"127.0.0.1:{port}"], stdout=subprocess.PIPE, text=True)
        board.stdout.readline()
    try:
        la = Launch(tmp_path, "--config", str(hil_file(tmp_path, None, ("--fc-address", f"127.0.0.1:{port}",
                                                                        "--link-timeout-s", "1", *extra))),
                    "--duration", "2")
        assert la.wait(120) == 1
    finally:
        quiet.close()
        if board is not None:
            board.kill()
            board.wait()
    log = la.text()
    assert f"flight-computer link udp 127.0.0.1:{port}: {said}" in log, log
    assert "FAILED: node 'fc_bridge'" in log and "Traceback" not in log


def _block(tmp_path):
    from aresim import vehicle
    from aresim.fsw.export_c import param_block
    path = tmp_path / "ares_i.fswp"
    path.write_bytes(param_block(vehicle.load().controller))
    return path


def _computer_of(la):
    """pid of the flight computer the run's bridge started (a child of the bridge, from /proc)."""
    import time
    from hil_util import processes_of_run, run_id_of
    end = time.monotonic() + 60
    while time.monotonic() < end:
        for pid in processes_of_run(run_id_of(la.children().values())):
            try:
                if open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")[0].endswith(b"aresim_fc"):
                    return pid
            except OSError:
                pass
        time.sleep(0.05)
    raise AssertionError("no flight computer among the run's processes")


@pytest.mark.parametrize("clock", ["lockstep", "realtime"])
def test_a_computer_that_dies_fails_the_run_naming_it(tmp_path, clock):
    """SIGKILL of the C program in mid-flight: the bridge names it and fails (exit 1 of the launch, the
    node named), on either clock, and nothing of the run is left."""
    import os
    import signal
    import time
    from hil_util import processes_of_run, run_id_of
    need_cc()
    from aresim.build_c import build_program
    fc = build_program(tmp_path / "aresim_fc")
    la = Launch(tmp_path, "--config", str(hil_file(tmp_path, fc)), "--clock", clock, "--duration", "60")
    la.wait_for(f"starting the {clock} clock")
    run = run_id_of(la.children().values())
    pid = _computer_of(la)
    time.sleep(0.5)
    os.kill(pid, signal.SIGKILL)
    assert la.wait(60) == 1
    log = la.text()
    assert f"the flight computer (pid {pid}) has left (killed by signal 9)" in log, log
    assert "FAILED: node 'fc_bridge'" in log, log
    assert "Traceback" not in log
    time.sleep(0.5)
    assert processes_of_run(run) == []


def test_with_restart_on_failure_a_fresh_computer_takes_over(tmp_path):
    """realtime, restart = "on-failure": the bridge whose computer died is restarted, starts a new
    computer, and the flight goes on to its end (exit 0)."""
    import os
    import signal
    import time
    need_cc()
    from aresim.build_c import build_program
    fc = build_program(tmp_path / "aresim_fc")
    la = Launch(tmp_path, "--config", str(hil_file(tmp_path, fc)), "--clock", "realtime", "--duration", "6",
                "--restart", "on-failure")
    la.wait_for("starting the realtime clock")
    pid = _computer_of(la)
    time.sleep(1.0)
    os.kill(pid, signal.SIGKILL)
    assert la.wait(120) == 0, la.text()
    log = la.text()
    assert f"the flight computer (pid {pid}) has left (killed by signal 9)" in log
    assert "restarting node 'fc_bridge' (restart 1 of" in log
    s = la.summary_json()
    assert [r["node"] for r in s["restarts"]] == ["fc_bridge"] and s["frames"] == 600
