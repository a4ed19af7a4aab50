"""The aft-skirt rate gyros are fitted with the blended controller only: with the paper's controller
their field of sensors/imu is empty, live and recorded, in Python and in C, and the controller
never reads it; the blended controller holds its command without them."""
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from aresim import vehicle
from aresim.flight import simulate
from aresim.fsw.controller import controller_step, initial_state, reads_aft_gyros
from aresim.messages import from_model
from aresim.messages.types import IMU, MessageError, decode, encode
from aresim.models import layout as lo
from aresim.recording.flight_log import write_flight
from aresim.recording.reader import read_messages

ROOT = Path(__file__).resolve().parent.parent
AFT = from_model.AFT_GYROS


@pytest.fixture(scope="module")
def blended():
    return vehicle.load(controller="blended")


def test_fitted_with_the_blended_controller_only(veh, blended):
    assert not veh.aft_gyros_fitted and not reads_aft_gyros(veh.controller)
    assert blended.aft_gyros_fitted and reads_aft_gyros(blended.controller)
    assert [f.name for f in IMU.fields if f.fitted] == [AFT]


@pytest.mark.parametrize("option", ["paper", "blended"])
def test_recorded_imu_holds_the_aft_rates_when_fitted(tmp_path, option):
    veh = vehicle.load(controller=option)
    flight = simulate(veh, 1.0)
    path = tmp_path / "f.mcap"
    write_flight(veh, flight, path)
    msgs = [decode(IMU, m.data) for m in read_messages(path, topics=[IMU.key])]
    assert len(msgs) == flight.n_frames == 100
    for k, m in enumerate(msgs):
        want = flight.imu[k, lo.IMU_OMEGA_AFT_MEAS_B_RAD_S].tolist() if option == "blended" else []
        assert m[AFT] == want
        assert m["omega_meas_b_rad_s"] == flight.imu[k, lo.IMU_OMEGA_MEAS_B_RAD_S].tolist()


def test_the_validator_takes_an_empty_fitted_field_and_nothing_between():
    hdr = from_model.header(0.5, 50, 3, 7)
    m = from_model.imu(hdr, np.arange(1.0, 11.0), aft_fitted=False)
    assert m[AFT] == [] and decode(IMU, encode(IMU, m)) == m
    assert len(encode(IMU, m)) == len(encode(IMU, from_model.imu(hdr, np.arange(1.0, 11.0)))) - 26
    for bad in ([1.0], [1.0, 2.0], [1.0] * 4):
        with pytest.raises(MessageError, match=f"'{AFT}' must be an array of 3 numbers \\(or empty without the aft-skirt"):
            encode(IMU, dict(m, **{AFT: bad}))
    with pytest.raises(MessageError, match="must be an array of 3 numbers$"):
        encode(IMU, dict(m, omega_meas_b_rad_s=[]))


def test_an_empty_field_reads_as_nan():
    m = from_model.imu(from_model.header(0.0, 0, 0, 0), np.arange(1.0, 11.0), aft_fitted=False)
    v = from_model.imu_vector(m)
    assert v[:lo.N_IMU_IU].tolist() == list(np.arange(1.0, 8.0)) and np.isnan(v[lo.IMU_OMEGA_AFT_MEAS_B_RAD_S]).all()


def test_the_paper_controller_never_reads_the_aft_rates(veh, blended, nominal_flight):
    """NaN for the aft rates: the paper's controller gives the same bits over 3 s, the blended one holds."""
    imu_nan = nominal_flight.imu.copy()
    imu_nan[:, lo.IMU_OMEGA_AFT_MEAS_B_RAD_S] = math.nan
    for cp, expect_same in ((veh.controller, True), (blended.controller, False)):
        sa, sb = initial_state(cp), initial_state(cp)
        for k in range(300):
            t = k * veh.dt_frame_s
            q_cmd = nominal_flight.q_cmd[k]
            sa, oa = controller_step(cp, sa, t, nominal_flight.imu[k], q_cmd)
            sb, ob = controller_step(cp, sb, t, imu_nan[k], q_cmd)
            if expect_same:
                assert oa.tobytes() == ob.tobytes() and sa.tobytes() == sb.tobytes()
            else:
                assert oa[lo.CMD_HELD] == 0.0 and ob[lo.CMD_HELD] == 1.0


C_SRC = r"""
#include <stdio.h>
#include "aresim_msgs.h"
int main(int argc, char **argv) {
    uint8_t in[512], out[512];
    aresim_Imu m;
    FILE *f;
    if (argc != 3) return 2;
    f = fopen(argv[1], "rb");
    size_t n = fread(in, 1, sizeof in, f);
    int rc, k;
    fclose(f);
    rc = aresim_Imu_decode(&m, in, n);
    if (rc != ARESIM_OK) { printf("error %d\n", rc); return 1; }
    printf("has %d\naft %.17g %.17g %.17g\n", m.has_omega_aft_meas_b_rad_s, m.omega_aft_meas_b_rad_s[0],
           m.omega_aft_meas_b_rad_s[1], m.omega_aft_meas_b_rad_s[2]);
    k = aresim_Imu_encode(&m, out, sizeof out);
    f = fopen(argv[2], "wb");
    fwrite(out, 1, (size_t)k, f);
    fclose(f);
    return 0;
}
"""


def test_c_reads_and_writes_both_forms(tmp_path):
    cc = shutil.which("cc")
    assert cc, "a C compiler (cc) is needed"
    src, exe = tmp_path / "imu.c", tmp_path / "imu"
    src.write_text(C_SRC)
    p = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off",
                        "-I", str(ROOT / "messages" / "c"), "-o", str(exe), str(src), "-lm"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    hdr = from_model.header(0.25, 25, 4, 1_734_155_555_123_456_789)
    meas = np.r_[0.1, 0.2, 0.3, 0.9, 0.01, -0.02, 0.03, 0.04, -0.05, 0.06]
    for fitted in (False, True):
        payload = encode(IMU, from_model.imu(hdr, meas, fitted))
        (tmp_path / "in.bin").write_bytes(payload)
        p = subprocess.run([str(exe), str(tmp_path / "in.bin"), str(tmp_path / "out.bin")], capture_output=True,
                           text=True, timeout=30)
        assert p.returncode == 0, p.stdout + p.stderr
        got = dict(line.split(" ", 1) for line in p.stdout.strip().splitlines())
        assert got["has"] == str(int(fitted))
        if fitted:
            assert [float(v) for v in got["aft"].split()] == [0.04, -0.05, 0.06]
        assert (tmp_path / "out.bin").read_bytes() == payload


def test_verify_names_a_recording_without_the_gyros_different_in_strict_json(tmp_path, veh):
    """A paper-controller recording checked against the blended controller: every IMU sample lacks
    the aft rates the reference has; the report says so (null, no Infinity) and exits 1."""
    import json
    import sys

    path = tmp_path / "paper.mcap"
    write_flight(veh, simulate(veh, 0.5), path, {"wind": "none", "controller": "paper"})
    p = subprocess.run([sys.executable, "-m", "aresim.launch.verify", str(path), "--controller", "blended"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 1, p.stderr

    def refuse(name):
        raise AssertionError(f"not JSON: {name}")
    res = json.loads(p.stdout, parse_constant=refuse)
    imu = res[IMU.key]
    assert imu["compared"] == 50 and imu["max_abs_diff"] is None and imu["worst_frame"] == 0 and not imu["identical"]
    p = subprocess.run([sys.executable, "-m", "aresim.launch.verify", str(path)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0 and all(r["identical"] for r in json.loads(p.stdout).values())
