"""A C program reads and writes the contract: built with cc from the generated header, it decodes a
recorded vehicle/state message bit for bit and encodes a control/command that Python accepts."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from aresim.messages.types import CONTROL_COMMAND, VEHICLE_STATE, decode, encode
from aresim.recording.reader import read_messages

ROOT = Path(__file__).resolve().parent.parent
C_DIR = ROOT / "messages" / "c"


def test_header_is_generated_from_the_proto():
    p = subprocess.run([sys.executable, "-m", "aresim.messages.generate_c", "--check"], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr


@pytest.fixture(scope="module")
def program(tmp_path_factory):
    cc = shutil.which("cc")
    assert cc, "a C compiler (cc) is needed"
    exe = tmp_path_factory.mktemp("c") / "contract_test"
    p = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-ffp-contract=off",
                        "-o", str(exe), str(C_DIR / "contract_test.c"), "-lm"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    return exe


@pytest.fixture(scope="module")
def recorded_state(tmp_path_factory, veh):
    from aresim.flight import simulate
    from aresim.recording.flight_log import write_flight
    path = tmp_path_factory.mktemp("rec") / "short.mcap"
    write_flight(veh, simulate(veh, 2.0), str(path))
    return [m.data for m in read_messages(path, topics=["ares/vehicle/state"])][150]


def test_c_decodes_a_recorded_state_and_writes_a_command_python_accepts(program, recorded_state, tmp_path):
    src, out = tmp_path / "state.bin", tmp_path / "cmd.bin"
    src.write_bytes(recorded_state)
    p = subprocess.run([str(program), str(src), str(out)], capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stdout + p.stderr
    got = dict(line.split(" ", 1) for line in p.stdout.strip().splitlines())
    m = decode(VEHICLE_STATE, recorded_state)
    assert int(got["frame"]) == m["frame"] == 150 and int(got["stamp_ns"]) == m["stamp_ns"]
    assert float(got["t_s"]) == m["t_s"] and float(got["delta_y"]) == m["delta_y_achieved_rad"] and float(got["eta1"]) == m["eta"][0]
    assert [float(v) for v in got["r_eci_ft"].split()] == m["r_eci_ft"]
    assert [float(v) for v in got["q_bi"].split()] == m["q_bi"]
    assert got["reencoded"] == "identical"
    c = decode(CONTROL_COMMAND, out.read_bytes())
    w = m["omega_b_rad_s"]
    assert c["frame"] == c["imu_frame"] == 150 and c["seq"] == 7 and c["held"] == 0
    assert (c["delta_y_cmd_rad"], c["delta_z_cmd_rad"], c["t_rcs_cmd_ftlbf"]) == (-0.5 * w[1], 0.25 * w[2], -1.0e3 * w[0])
    assert c["q_err"] == [0.0, 0.0, 0.0, 1.0]
    assert encode(CONTROL_COMMAND, c) == out.read_bytes()  # the same bytes as Python's protobuf


def test_c_refuses_what_python_refuses(program, recorded_state, tmp_path):
    import math
    m = decode(VEHICLE_STATE, recorded_state)
    pb = VEHICLE_STATE.cls(**m)
    pb.delta_y_achieved_rad = math.nan
    nan = pb.SerializeToString()
    pb = VEHICLE_STATE.cls(**m)
    pb.ClearField("delta_z_achieved_rad")
    missing = pb.SerializeToString()
    pb = VEHICLE_STATE.cls(**m)
    pb.eta.append(1.0)
    long_array = pb.SerializeToString()
    cases = {"truncated": (recorded_state[:-5], -1), "missing": (missing, -3), "array": (long_array, -4),
             "nan": (nan, -5)}
    for what, (payload, code) in cases.items():
        f = tmp_path / f"{what}.bin"
        f.write_bytes(payload)
        p = subprocess.run([str(program), str(f), str(tmp_path / "x.bin")], capture_output=True, text=True, timeout=30)
        assert (p.returncode, p.stdout.strip()) == (3, f"decode {code}"), what
