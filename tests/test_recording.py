"""aresim run: MCAP channels, schemas, exact float round trip, CLI behaviour."""
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

from aresim.messages.types import ALL, VEHICLE_STATE, decode, file_descriptor_set, type_for_key
from aresim.recording.flight_log import write_flight
from aresim.models import layout as lo


@pytest.fixture(scope="module")
def short_recording(tmp_path_factory, veh):
    from aresim.flight import simulate
    f = simulate(veh, 3.0)
    path = tmp_path_factory.mktemp("rec") / "short.mcap"
    counts = write_flight(veh, f, str(path), {"command": "test"})
    return path, f, counts


def test_channels_rates_and_schemas(short_recording):
    path, f, counts = short_recording
    assert counts == {"ares/vehicle/state": 301, "ares/vehicle/condition": 16, "ares/sensors/imu": 300,
                      "ares/guidance/command": 30, "ares/control/command": 300, "ares/vehicle/transform": 76}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert {s.name for s in summary.schemas.values()} == {m.name for m in ALL} | {"foxglove.FrameTransform"}
        assert all(s.encoding == "protobuf" for s in summary.schemas.values())
        n = 0
        for schema, channel, message in reader.iter_messages(topics=[mt.key for mt in ALL]):
            mt = type_for_key(channel.topic)
            assert schema.data == file_descriptor_set()
            assert schema.name == mt.name and channel.message_encoding == "protobuf"
            d = decode(mt, message.data, channel.topic)
            # in process the clock is the sim clock: log time and publish time are both sim time
            assert message.publish_time == message.log_time == round(d["t_s"] * 1e9)
            n += 1
        assert n == sum(counts.values()) - counts["ares/vehicle/transform"]
        meta = list(reader.iter_metadata())
        assert meta and "vehicle_sha256" in meta[0].metadata
        assert [a.name for a in reader.iter_attachments()] == ["ares_i.toml"]


def test_floats_round_trip_exactly(short_recording):
    path, f, _ = short_recording
    with open(path, "rb") as fh:
        states = [decode(VEHICLE_STATE, m.data) for _s, _c, m in make_reader(fh).iter_messages(topics=["ares/vehicle/state"])]
    r = np.array([s["r_eci_ft"] for s in states])
    assert np.array_equal(r, f.x[:, lo.X_R_ECI_FT])
    eta = np.array([s["eta"] for s in states])
    assert np.array_equal(eta, f.x[:, lo.X_ETA])


def test_cli_run_and_plot(tmp_path):
    out = tmp_path / "r.mcap"
    r = subprocess.run([sys.executable, "-m", "aresim.cli", "run", "--duration", "2", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "altitude_ft=" in r.stdout
    r = subprocess.run([sys.executable, "-m", "aresim.cli", "plot", str(out), "--out", str(tmp_path / "figs")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "figs").glob("fig*.png"))) == 18


def test_verify_flies_the_recorded_wind_controller_and_noise_and_refuses_a_torn_file(tmp_path):
    # 30 s: past the calm layer of the design wind, so still air would not compare equal
    out = tmp_path / "w.mcap"
    r = subprocess.run([sys.executable, "-m", "aresim.cli", "run", "--duration", "30", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "wind design" in r.stderr, r.stderr

    def verify(*args):
        return subprocess.run([sys.executable, "-m", "aresim.launch.verify", *args], capture_output=True, text=True,
                              timeout=300)
    r = verify(str(out))
    assert r.returncode == 0 and r.stdout.count('"identical": true') == 5, r.stdout + r.stderr
    assert verify(str(out), "--wind", "none").returncode == 1
    # the recording's controller option and sensor noise as well
    other = tmp_path / "b.mcap"
    r = subprocess.run([sys.executable, "-m", "aresim.cli", "run", "--duration", "30", "--controller", "blended",
                        "--sensor-noise", "--noise-seed", "4", "--out", str(other)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    r = verify(str(other))
    assert r.returncode == 0 and r.stdout.count('"identical": true') == 5, r.stdout + r.stderr
    assert verify(str(other), "--controller", "paper").returncode == 1
    assert verify(str(other), "--controller", "pid").returncode == 2
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(out.read_bytes()[:5000])
    r = verify(str(torn))
    assert r.returncode == 2 and r.stdout == ""
    from aresim.recording.scan import ScanReport, scan
    rep = ScanReport()
    list(scan(torn, rep))
    assert rep.truncated_at is not None and rep.describe().startswith("cut short at byte ")
    assert r.stderr.strip().splitlines() == [f"verify: {torn}: not a complete recording ({rep.describe()}); aresim "
                                             f"recover writes a complete file of what is readable"]


def test_a_recording_not_kept_is_not_reported_as_written(tmp_path):
    """aresim record with no one else publishing deletes its file: the one line said is the error, not
    a count of messages written to a file that is gone nor a warning before it."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "lonely.mcap"
    r = subprocess.run([sys.executable, "-m", "aresim.cli", "record", "--out", str(out), "--duration", "1",
                        "--listen", f"tcp/127.0.0.1:{port}"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and not out.exists(), r.stderr
    said = [line for line in r.stderr.splitlines() if not line.startswith("aresim record: recording ")]
    assert said == [f"aresim record: error: no other process published in 1.0 s: is a node set running? (aresim topic "
                    f"list shows what is published); {out} not kept"], r.stderr


@pytest.mark.parametrize("args,needle", [
    (["run", "--wind", "breeze"], "--wind must be one of"),
    (["run", "--duration", "-1"], "--duration"),
    (["run", "--vehicle", "/nonexistent.toml", "--duration", "1"], "cannot read vehicle file"),
    (["plot", "/nonexistent.mcap", "--out", "/tmp/x"], "no such file"),
])
def test_cli_bad_input_is_one_line(args, needle):
    r = subprocess.run([sys.executable, "-m", "aresim.cli", *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr


def test_foxglove_transform_channel_is_the_flight_seen_from_the_pad(tmp_path, veh):
    """The vehicle states also go out as foxglove.FrameTransform (launch_site -> body, metres), in
    Foxglove's own schema, at 25 Hz (every fourth state): at lift-off at the origin, nose up; then up
    by the altitude gained (less the Earth's curvature over the ground covered), toward the flight
    azimuth of 45 deg."""
    import math

    from mcap_protobuf.decoder import DecoderFactory

    from aresim.flight import simulate
    path = tmp_path / "tf.mcap"
    counts = write_flight(veh, simulate(veh, 60.0), str(path))
    assert counts["ares/vehicle/state"] == 6001 and counts["ares/vehicle/transform"] == 1501
    states, tfs, conditions = {}, {}, {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, ch, m, d in reader.iter_decoded_messages(
                topics=["ares/vehicle/state", "ares/vehicle/condition", "ares/vehicle/transform"]):
            {"state": states, "condition": conditions, "transform": tfs}[ch.topic.rsplit("/", 1)[1]][m.log_time] = d
            if ch.topic.endswith("transform"):
                assert schema.name == "foxglove.FrameTransform" and schema.encoding == "protobuf"
                assert (d.parent_frame_id, d.child_frame_id) == ("launch_site", "body")
                assert d.timestamp.seconds * 10**9 + d.timestamp.nanos == m.log_time
    assert list(tfs) == [t for t in states if t % 40_000_000 == 0]
    assert list(conditions) == [t for t in states if t % 200_000_000 == 0]
    t0 = tfs[0]
    assert (t0.translation.x, t0.translation.y, t0.translation.z) == (0.0, 0.0, 0.0)
    q = t0.rotation  # the body x axis (nose) in the site frame: straight up at lift-off
    nose_up = 2 * (q.x * q.z - q.w * q.y)  # third row, first column of the rotation matrix
    assert nose_up == pytest.approx(1.0, abs=1e-3)
    alt0_m = conditions[0].altitude_ft * 0.3048
    for t_ns in (20 * 10**9, 40 * 10**9, 60 * 10**9):
        p, s = tfs[t_ns].translation, conditions[t_ns]
        ground = math.hypot(p.x, p.y)
        drop = ground ** 2 / (2 * 6.37e6)  # the curvature under the ground covered
        assert p.z == pytest.approx(s.altitude_ft * 0.3048 - alt0_m - drop, abs=2.0 + 0.1 * drop)
        if ground > 1500:  # the track: 42 deg at 20-40 s, 44 deg at 60 s, 44.9 deg at burnout (measured)
            assert math.degrees(math.atan2(p.x, p.y)) == pytest.approx(45.0, abs=2.0)


def test_site_pose_by_quaternions_equals_the_matrix_product():
    from aresim.recording.site_frame import SiteFrame, quat_xyzw
    rng = np.random.default_rng(7)
    site = SiteFrame(7.2921e-5, 28.6, [1.8e7, 8.0e6, 1.0e7])
    for _ in range(500):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        r, t = rng.normal(size=3) * 2e7, rng.uniform(0.0, 200.0)
        p, qq = site.pose(t, r, q)
        p_ref, m_ref = site.pose_matrix(t, r, q)
        q_ref = quat_xyzw(m_ref)
        assert np.abs(np.array(p) - p_ref).max() < 1e-7  # ft, on 2e7 ft
        assert min(np.abs(np.array(qq) - q_ref).max(), np.abs(np.array(qq) + q_ref).max()) < 1e-14


def test_site_geodetic_is_the_models_latitude_and_altitude(short_recording, veh):
    """The tools that draw frames take the pad's latitude and the ground track's altitude from the
    state's position (site_frame.geodetic, plain floats): the plant outputs' values to the last bits
    (the model takes them from the Earth-fixed position, whose rounding differs)."""
    import math

    from aresim.models import layout as lo
    from aresim.recording.site_frame import geodetic
    _path, f, _ = short_recording
    e = veh.plant.earth
    for k in range(0, f.n_frames + 1, 7):
        lat, alt = geodetic(e.re_ft, e.flattening, f.x[k, lo.X_R_ECI_FT])
        assert lat == pytest.approx(f.y[k, lo.Y_LATITUDE_DEG], abs=1e-12)
        assert alt == pytest.approx(f.y[k, lo.Y_ALTITUDE_FT], abs=1e-6)
    assert geodetic(e.re_ft, 0.0, (e.re_ft + 10.0, 0.0, 0.0)) == (0.0, 10.0)
    assert geodetic(e.re_ft, e.flattening, (0.0, 0.0, 2.1e7))[0] == 90.0
    assert math.isclose(geodetic(e.re_ft, e.flattening, (e.re_ft, 0.0, 0.0))[1], 0.0, abs_tol=1e-6)
    for r in ((0.7, -0.3, 0.1), (0.0, 0.0, 0.0), (1e3, 0.0, -1e3)):  # made-up states near the centre: no error
        lat, alt = geodetic(e.re_ft, e.flattening, r)
        assert math.isfinite(lat) and alt < 0


def test_a_site_first_seen_late_is_the_ground_under_that_state(short_recording, veh):
    """A recording that starts after lift-off (a replay from 5 s, a recorder that joins late) puts
    its launch_site under its first state: the transform starts at 0 and moves as the pad's does
    (a rigid change of frame keeps distances), not 2 km away by the Earth's turn since t = 0."""
    from aresim.models import layout as lo
    from aresim.recording.foxglove import M_PER_FT
    from aresim.recording.site_frame import SiteFrame
    _path, f, _ = short_recording
    e = veh.plant.earth
    earth = {"omega_e_rad_s": e.omega_e_rad_s, "re_ft": e.re_ft, "flattening": e.flattening}
    r, q, t = f.x[:, lo.X_R_ECI_FT], f.x[:, lo.X_Q_BI], f.t_s
    k0 = len(t) // 2
    assert t[k0] > 1.0
    pad, late = SiteFrame.at(earth, r[0]), SiteFrame.at(earth, r[k0], t[k0])
    p0 = np.array(pad.pose(t[k0], r[k0], q[k0])[0])
    assert np.abs(late.pose(t[k0], r[k0], q[k0])[0]).max() * M_PER_FT < 1e-6
    for k in range(k0, len(t), 11):
        d_pad = np.linalg.norm(np.array(pad.pose(t[k], r[k], q[k])[0]) - p0)
        assert np.linalg.norm(late.pose(t[k], r[k], q[k])[0]) == pytest.approx(d_pad, rel=1e-9, abs=1e-6)
    assert SiteFrame.at(earth, r[0], 0.0).p0 == pad.p0  # from lift-off: the pad, as before
