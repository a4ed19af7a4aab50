"""The C flight software (fsw_c/) against the Python controller: the same commands over the full
ascent, bit for bit where the arithmetic is the same; its parameter block refused when damaged."""
import struct
import subprocess
import zlib

import numpy as np
import pytest

from aresim.fsw.controller import controller_step, initial_state
from aresim.fsw.export_c import param_block
from aresim.models import layout as lo

from fsw_c_util import library, program, run_sequence


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return library(tmp_path_factory)


@pytest.fixture(scope="module")
def fc(tmp_path_factory):
    return program(tmp_path_factory)


def python_sequence(cp, t_s, imu, q_cmd):
    cs = initial_state(cp)
    out = np.zeros((t_s.size, lo.N_CMD_OUT))
    for k in range(t_s.size):
        cs, out[k] = controller_step(cp, cs, t_s[k], imu[k], q_cmd[k])
    return out


def rel_err(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300), initial=0.0))


def flight_inputs(f):
    n = f.n_frames
    return f.t_s[:n], f.imu[:n], f.q_cmd[:n]


def test_c_step_equals_python_over_the_full_ascent(lib, veh, nominal_flight):
    t, imu, qc = flight_inputs(nominal_flight)
    c = run_sequence(lib, veh.controller, t, imu, qc)
    py = nominal_flight.cmd[:nominal_flight.n_frames]
    assert t.size == 12800
    assert rel_err(c, py) <= 1e-12
    assert np.array_equal(c, py)  # the same operations in the same order: the same bits


def test_c_step_equals_python_with_the_integral_and_the_limits(lib, veh, design_wind_flight):
    # the reference has ki = 0 and stays inside its limits: switch the integral on, tighten the limits,
    # and hand it invalid samples, so that every branch of the step is compared
    cp = veh.controller._replace(ki=veh.controller.ki + np.array([0.0, 0.3, 0.0]), int_limit_rad_s=2e-3,
                                 delta_max_rad=0.01, rcs_max_ftlbf=2e5)
    t, imu, qc = (a.copy() for a in flight_inputs(design_wind_flight))
    imu[500:503, 2] = np.nan
    qc[900, 0] = np.inf
    t[7000] = 140.0  # past the last breakpoint (clamped) and on one exactly
    t[7001] = 60.0
    py = python_sequence(cp, t, imu, qc)
    c = run_sequence(lib, cp, t, imu, qc)
    assert py[500:503, lo.CMD_HELD].tolist() == [1.0] * 3 and py[900, lo.CMD_HELD] == 1.0
    assert py[500:503, lo.CMD_Q_ERR].tolist() == [[0.0, 0.0, 0.0, 1.0]] * 3  # held: the identity, a quaternion
    assert np.any(np.abs(py[:, lo.CMD_DELTA_Y_RAD]) == 0.01)
    assert np.array_equal(c, py)


def test_c_step_equals_python_with_a_filter_schedule(lib, veh, design_wind_flight):
    # three filter sets (the data's, then its coefficients scaled), crossed during the flight and hit
    # exactly on a breakpoint: the interpolated coefficients must agree to the bit as well
    cp = veh.controller
    base = cp.sos_pitch[0]
    tab = np.stack([base, base * 0.97, base * 1.02])
    tab[:, :, 3] = 1.0
    cp = cp._replace(filter_t_s=np.array([20.0, 50.0, 90.0]), sos_pitch=tab, sos_yaw=tab[::-1].copy())
    t, imu, qc = (a.copy() for a in flight_inputs(design_wind_flight))
    t[3000] = 50.0
    py = python_sequence(cp, t, imu, qc)
    c = run_sequence(lib, cp, t, imu, qc)
    assert not np.array_equal(py, design_wind_flight.cmd[:t.size])  # the schedule changed the commands
    assert np.array_equal(c, py)


def test_param_block_layout(veh):
    b = param_block(veh.controller)
    magic, version, zero, ng, npi, nya, nf, nb, payload = struct.unpack_from("<4sHHIIIIII", b)
    cp = veh.controller
    assert (magic, version, zero, ng, npi, nya, nf, nb) == (b"AFSW", 4, 0, 27, 5, 5, cp.filter_t_s.size, 1)
    assert len(b) == 32 + payload + 4 and struct.unpack_from("<I", b, len(b) - 4)[0] == zlib.crc32(b[:-4])
    assert payload == 8 * (4 + 27 * 16 + nf + nf * 10 * 6 + 1 + 6)
    assert struct.unpack_from("<d", b, 32)[0] == cp.dt_s


def _damaged(b):
    wrong_version = bytearray(b)
    wrong_version[4] = 5
    flipped = bytearray(b)
    flipped[100] ^= 0x10
    return {"version": (bytes(wrong_version), "version 5, this program reads version 4"),
            "checksum": (bytes(flipped), "checksum 0x"),
            "length": (b[:-8], "length"),
            "magic": (b"XXXX" + b[4:], "not a parameter block")}


def test_damaged_param_block_is_one_line_exit_2(fc, veh, tmp_path):
    for what, (data, said) in _damaged(param_block(veh.controller)).items():
        f = tmp_path / f"{what}.bin"
        f.write_bytes(data)
        p = subprocess.run([str(fc), "--params", str(f)], capture_output=True, text=True, timeout=10)
        assert p.returncode == 2, what
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"aresim_fc: --params {f}: ") and said in lines[0], p.stderr
        assert p.stdout == ""


def test_bad_options_are_one_line_exit_2(fc, tmp_path):
    for args, said in ((["--params", str(tmp_path / "none.bin")], "cannot read"),
                       (["--listen", "127.0.0.1:1", "--bogus", "1"], "unknown option --bogus"),
                       ([], "--params FILE is required"),
                       (["--params", "x", "--listen", "10.1.2.3:5000"], "not on loopback"),
                       (["--params", "x", "--stale-policy", "drift"], "hold or zero")):
        p = subprocess.run([str(fc), *args], capture_output=True, text=True, timeout=10)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and said in p.stderr, (args, p.stderr)


def test_library_refuses_a_damaged_block_too(lib, veh):
    data, said = _damaged(param_block(veh.controller))["checksum"]
    with pytest.raises(ValueError, match="checksum"):
        run_sequence(lib, veh.controller, np.zeros(1), np.zeros((1, 7)), np.zeros((1, 4)), block=data)


def test_the_program_is_out_of_date_when_a_source_is_newer(tmp_path):
    import os
    from aresim.build_c import SOURCES, out_of_date
    exe = tmp_path / "aresim_fc"
    assert out_of_date(exe)
    exe.write_bytes(b"")
    newest = max(p.stat().st_mtime for p in [*SOURCES.glob("*.[ch]"), SOURCES.parent / "messages" / "c" / "aresim_msgs.h"])
    os.utime(exe, (newest + 10, newest + 10))
    assert not out_of_date(exe)
    os.utime(exe, (newest - 10, newest - 10))
    assert out_of_date(exe)


def test_export_fsw_writes_the_block_of_the_vehicle_file(veh, tmp_path):
    import sys
    out = tmp_path / "ares_i.fswp"

    def export(*args):
        return subprocess.run([sys.executable, "-m", "aresim.cli", "export-fsw", *args], capture_output=True,
                              text=True, timeout=120)
    p = export("--out", str(out))
    assert p.returncode == 0 and out.read_bytes() == param_block(veh.controller), p.stderr
    bad_vehicle = tmp_path / "v.toml"
    bad_vehicle.write_text("[meta]\nname = 'x'\n")
    for args, said in ((["--out", str(out / "f.fswp")], "ares_i.fswp is a file, not a directory"),
                       (["--out", str(out), "--vehicle", str(bad_vehicle)], "v.toml")):
        p = export(*args)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and said in p.stderr, p.stderr
    p = export("--out", str(tmp_path / "new" / "f.fswp"))  # a missing folder is made, as by every command
    assert p.returncode == 0 and (tmp_path / "new" / "f.fswp").read_bytes() == out.read_bytes(), p.stderr


def test_c_step_equals_python_with_the_blended_controller(lib):
    # the beyond-paper option: the aft-skirt gyros blended in (a rate-difference filter section added
    # so that every part of the blend is compared)
    from aresim import vehicle
    from aresim.flight import simulate
    veh = vehicle.load(wind="design", controller="blended")
    f = simulate(veh, 30.0)
    cp = veh.controller._replace(sos_blend=np.array([[[0.9, 0.1, 0.0, 1.0, -0.05, 0.0]]]))
    t, imu, qc = flight_inputs(f)
    py = python_sequence(cp, t, imu, qc)
    c = run_sequence(lib, cp, t, imu, qc)
    assert np.array_equal(c, py)
    # the commands of the flight itself (no section on the difference)
    assert np.array_equal(run_sequence(lib, veh.controller, t, imu, qc), f.cmd[:f.n_frames])
