"""The Rerun scene's numbers: the vehicle's position in the launch-site frame, the trajectory, the
nozzle turned by the achieved gimbal, the bent centre line, the mode lanes and the flight events,
checked on what the logger hands to Rerun (a recording stream that keeps every call)."""
import math

import numpy as np
import pytest

from aresim.recording.flight_events import TOWER_CLEAR_FT, FlightEvents
from aresim.recording.foxglove import M_PER_FT
from aresim.recording.reader import read_messages
from aresim.recording.rerun_log import GEOMETRY_HZ, RerunLogger, _import_rerun
from aresim.recording.rerun_series import ENTITY as SERIES_ENTITY
from aresim.recording.rerun_series import INDEX, NAMES, visible
from aresim.recording.vehicle_scene import (GIMBAL_EXAGGERATION, BentShape, gimbal_quat, ground_point, quat_matrix,
                                            thrust_direction, vehicle_flex)
from test_recorder import flight_mcap  # noqa: F401

rr = _import_rerun()  # after the analytics are switched off


class KeepingStream:
    """A RecordingStream stand-in: every log call as (sim time, entity, archetype)."""

    def __init__(self):
        self.t, self.calls = None, []

    def set_time(self, timeline, duration):
        self.t = duration

    def log(self, path, obj, *more, static=False):
        for o in (obj, *more):  # archetypes logged together share a row (the same time)
            self.calls.append((None if static else self.t, path, o))

    def of(self, path, kind=None):
        """(time, archetype) of an entity's calls, of one archetype class if given."""
        return [(t, o) for t, p, o in self.calls if p == path and (kind is None or isinstance(o, kind))]


@pytest.fixture(scope="module")
def logged(flight_mcap):  # noqa: F811  (the fixture imported above)
    from aresim.messages.types import decode, type_for_key
    rec = KeepingStream()
    logger = RerunLogger(rec, hz=30.0)
    states, conditions = {}, {}
    for m in read_messages(flight_mcap):
        if m.topic == "ares/vehicle/state":
            states[round(m.publish_time / 1e7)] = m.decode()
        elif m.topic == "ares/vehicle/condition":
            conditions[round(m.publish_time / 1e7)] = m.decode()
        if logger.wants(m.topic, m.publish_time / 1e9):
            logger.log(m.topic, decode(type_for_key(m.topic), m.data, m.topic))
    logger.finish()
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
    transforms = {round(m.publish_time / 1e7): FrameTransform.FromString(m.data)
                  for m in read_messages(flight_mcap, topics=["ares/vehicle/transform"])}
    return rec, logger, states, transforms, conditions


def _arr(batch):
    return batch.as_arrow_array().to_pylist()


def test_the_vehicle_flies_in_the_site_frame(logged):
    """/world/vehicle's translation is the cg in the site frame: zero at lift-off, and at every
    logged time that has one (the transform is at 25 Hz, the view at 30) the Foxglove transform of the
    same recording (metres) to 1e-6 ft."""
    rec, _, _, transforms, conditions = logged
    tfs = rec.of("/world/vehicle", rr.Transform3D)
    assert len(tfs) == 601
    t0, o0 = tfs[0]
    assert t0 == 0.0 and np.allclose(_arr(o0.translation)[0], 0.0)
    compared = 0
    for t, o in tfs:
        if round(t * 100) not in transforms:
            continue
        fox = transforms[round(t * 100)].translation
        p = np.array(_arr(o.translation)[0])
        assert np.allclose(p, np.array([fox.x, fox.y, fox.z]) / M_PER_FT, atol=1e-6 * max(1.0, np.abs(p).max()))
        compared += 1
    assert compared >= 100
    z_end = _arr(tfs[-1][1].translation)[0][2]
    assert z_end == pytest.approx(conditions[2000]["altitude_ft"] - conditions[0]["altitude_ft"], rel=0.01)


def test_trajectory_ends_at_the_vehicle(logged):
    rec, _, _, _, _ = logged
    tr = rec.of("/world/trajectory")
    assert len(tr) == 21  # 1 Hz of 20 s
    vehicle = {t: np.array(_arr(o.translation)[0]) for t, o in rec.of("/world/vehicle", rr.Transform3D)}
    for t, o in tr:
        strips = _arr(o.strips)
        track, ground, marker = (np.array(s) for s in strips)
        assert np.allclose(track[-1], vehicle[t], atol=1e-2) and np.allclose(marker[0], vehicle[t], atol=1e-2)
        assert len(track) == len(ground)
        assert ground[-1][2] < track[-1][2] - 0.99 * (track[-1][2] + 200.0)  # on the ground, below the vehicle
    assert len(np.array(_arr(tr[-1][1].strips)[0])) == 21


def test_nozzle_turns_by_the_achieved_gimbal_and_the_body_bends(logged):
    """The nozzle axis strip (gimbal point to exit) points along minus the thrust direction of the
    achieved angles times the stated exaggeration; the thrust strip is its length to scale; the bent
    line is the vehicle file's mode shapes times eta."""
    rec, _, states, _, conditions = logged
    geo = [(t, o) for t, o in rec.of("/world/vehicle", rr.LineStrips3D) if t is not None]
    assert 195 <= len(geo) <= 205 and GEOMETRY_HZ == 10.0
    # each row of strips shares its time with a transform of the vehicle (one row of one entity)
    assert {t for t, _ in geo} <= {t for t, _ in rec.of("/world/vehicle", rr.Transform3D)}
    # the colours and widths are static, one per strip of a full row (the ghost drawn)
    style = [o for t, o in rec.of("/world/vehicle", rr.LineStrips3D) if t is None]
    assert len(style) == 1 and style[0].strips is None and style[0].labels is None
    assert len(_arr(style[0].colors)) == len(_arr(style[0].radii)) == len(_arr(geo[-1][1].strips)) == 24
    assert all(o.colors is None and o.radii is None for _, o in geo)
    bent = BentShape(*vehicle_flex())
    k = GIMBAL_EXAGGERATION
    moved = 0
    for t, o in geo:
        s = states[round(t * 100)]
        strips = [np.array(x) for x in _arr(o.strips)]
        line, thrust, axis = strips[0], strips[2], strips[3]
        d = (axis[1] - axis[0]) / np.linalg.norm(axis[1] - axis[0])
        dy, dz = s["delta_y_achieved_rad"], s["delta_z_achieved_rad"]
        assert np.allclose(-d, thrust_direction(k * dy, k * dz), atol=1e-6)
        assert math.asin(-d[2]) / k == pytest.approx(dy, abs=1e-6)
        assert np.linalg.norm(thrust[1] - thrust[0]) == pytest.approx(
            conditions[max(j for j in conditions if j <= round(t * 100))]["thrust_lbf"] / 25_000.0, rel=1e-5)
        assert np.allclose(line, bent.line(s["eta"]), atol=1e-4)
        moved += abs(dy) > 1e-4
    assert moved > 100


def test_a_live_sink_sends_what_moves_in_one_row(flight_mcap):  # noqa: F811
    """Live, the vehicle's transform, its strips and the series row share one row of one entity at
    GEOMETRY_HZ (one chunk a flush), each row's values those of its state."""
    from aresim.messages.types import decode, type_for_key
    rec = KeepingStream()
    logger = RerunLogger(rec, hz=30.0, live=True)
    states = {}
    for m in read_messages(flight_mcap):
        if m.topic == "ares/vehicle/state":
            states[round(m.publish_time / 1e7)] = m.decode()
        if logger.wants(m.topic, m.publish_time / 1e9):
            logger.log(m.topic, decode(type_for_key(m.topic), m.data, m.topic))
    moving = {p for t, p, _ in rec.calls if t is not None and not p.startswith(("/events/", "/phases/", "/faults/"))}
    assert moving == {"/world/vehicle", "/world/trajectory"}
    by_time = {}
    for t, p, o in rec.calls:
        if t is not None and p == "/world/vehicle":
            by_time.setdefault(t, []).append(type(o))
    assert 199 <= len(by_time) <= 202  # 10 Hz of 20 s
    assert all(kinds == [rr.Transform3D, rr.LineStrips3D, rr.Scalars] for kinds in by_time.values())
    for t, o in rec.of("/world/vehicle", rr.Scalars):
        if t is not None:
            row = np.array(_arr(o.scalars))
            assert row[INDEX["pitch achieved [deg]"]] == pytest.approx(
                math.degrees(states[round(t * 100)]["delta_y_achieved_rad"]), abs=1e-12)


def test_gimbal_frame_and_ground_point():
    for dy, dz in ((0.0, 0.0), (0.01, -0.02), (-0.15, 0.1)):
        r = quat_matrix(gimbal_quat(dy, dz))
        assert np.allclose(r @ [1.0, 0.0, 0.0], thrust_direction(dy, dz), atol=1e-12)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)
    small = thrust_direction(1e-4, 2e-4)
    assert np.allclose(small, [1.0, -2e-4, 1e-4], atol=1e-7)  # eq. 43: (T, -T dz, T dy)
    assert np.allclose(ground_point((0.0, 0.0, 5000.0), 5300.0, 2.1e7), (0.0, 0.0, -300.0))
    g = ground_point((3e5, 0.0, 1e5), 1e5, 2.1e7)
    assert np.linalg.norm(g - (0.0, 0.0, -2.1e7)) == pytest.approx(np.linalg.norm((3e5, 0.0, 1e5 + 2.1e7)) - 1e5)


def test_mode_lanes_and_series_masks(logged):
    rec, _, _, _, _ = logged
    rows = [(t, np.array(_arr(o.scalars))) for t, o in rec.of(SERIES_ENTITY, rr.Scalars) if t is not None]
    # one row per frame logged (30 Hz of sim time), the first and the last state's included: no row
    # before the first command (it held no command), the last state's once the messages end
    times = [t for t, _ in rows]
    assert len(rows) == 601 and times == sorted(set(times)) and times[0] == 0.0 and times[-1] == 20.0, times[-3:]
    assert not np.isnan(rows[0][1][INDEX["pitch cmd [deg]"]]) and all(len(r) == len(NAMES) for _, r in rows)
    phase = {t: r[INDEX["phase (0 rise, 1 roll, 2 pitch, 3 hold)"]] for t, r in rows}
    assert phase[2.0] == 0 and phase[5.0] == 1 and phase[15.0] == 2
    assert {r[INDEX["held (1)"]] for _, r in rows[1:]} == {0.0}
    assert {r[INDEX["gimbal cmd at limit (1)"]] for _, r in rows[1:]} == {0.0}
    texts = {p: [str(_arr(o.text)[0]) for _, o in rec.of(p)] for p in ("/phases/roll", "/events/tower_clear")}
    assert texts["/phases/roll"] == ["t = 4.00 s: guidance phase roll"]
    assert "tower clear" in texts["/events/tower_clear"][0]
    for group in ("attitude", "gimbal", "modes"):
        assert 2 <= sum(visible(group)) <= 6


def test_flight_events_each_once_at_their_time():
    ev = FlightEvents()
    found = []
    for k in range(2001):
        t = k * 0.1
        q = 600.0 * math.exp(-((t - 70.0) / 25.0) ** 2)
        thrust = 2.6e6 if t < 120 else 2.6e6 * max(0.0, 1 - (t - 120) / 10)
        found += ev.update({"t_s": t, "altitude_ft": 300.0 + 0.5 * 20 * t * t, "qbar_psf": q, "thrust_lbf": thrust})
    names = [f[0] for f in found]
    assert names == ["liftoff", "tower_clear", "max_q", "burnout"]
    times = dict((n, t) for n, t, _ in found)
    assert times["liftoff"] == 0.0
    # interpolated between the 0.1 s samples: the chord of h = 10 t^2 over 0.1 s, within 2 ms
    assert times["tower_clear"] == pytest.approx(math.sqrt(TOWER_CLEAR_FT / 10.0), abs=2e-3)
    assert times["max_q"] == pytest.approx(70.0, abs=1e-9)
    assert times["burnout"] == pytest.approx(129.5, abs=0.11)


def test_faults_are_lanes_where_they_begin(flight_mcap):  # noqa: F811
    """Each fault of the run is a lane /faults/<node>/<fault> with one line naming it at the sim time
    it begins: the injected ones (from the first frame, or at their own time of flight), the
    recorder's losses and a node's first overruns; the modes panel counts them as a step series."""
    from aresim.messages.types import decode, type_for_key
    from aresim.recording.fault_lane import plan_from_launch_text
    launch = ('[[fault]]\nnode = "controller"\ncompute_ms = 4.0\n'
              '[[fault]]\nnode = "sensors"\nkill_at_s = 7.5\nseed = 3\n')
    plan = plan_from_launch_text(launch)
    assert plan == {"controller": {"compute_ms": 4.0}, "sensors": {"kill_at_s": 7.5}}  # seed is no fault
    rec = KeepingStream()
    logger = RerunLogger(rec, hz=30.0, faults=plan, gaps=[(12.0, "ares/sensors/imu", 3)])
    for m in read_messages(flight_mcap):
        if logger.wants(m.topic, m.publish_time / 1e9):
            logger.log(m.topic, decode(type_for_key(m.topic), m.data, m.topic))
        if m.topic == "ares/vehicle/state" and round(m.publish_time / 1e7) in (1500, 1600):
            t = m.publish_time / 1e9  # the controller's status: overruns appear at 15 s, grow at 16 s
            logger.log("ares/controller/status", {"t_s": t, "node": "controller", "overruns": int(t) - 14,
                                                  "rejected": 0})
    lanes = {p: [(t, str(_arr(o.text)[0])) for t, o in rec.of(p)] for p in
             ("/faults/controller/compute_ms", "/faults/sensors/kill_at_s", "/faults/ares.sensors.imu/loss",
              "/faults/controller/overruns")}
    assert lanes["/faults/controller/compute_ms"] == [
        (0.0, "t = 0.00 s: controller: compute_ms = 4 (4 ms of busy time added to every realtime tick)")]
    assert lanes["/faults/sensors/kill_at_s"] == [(7.5, "t = 7.50 s: sensors: kill_at_s = 7.5 (SIGKILL at 7.5 s of flight)")]
    assert lanes["/faults/ares.sensors.imu/loss"] == [
        (12.0, "t = 12.00 s: ares/sensors/imu: 3 messages missing after t = 12.00 s (recorder, by sequence number)")]
    assert [(round(t, 2), x) for t, x in lanes["/faults/controller/overruns"]] == [
        (15.0, "t = 15.00 s: controller: 1 overruns"), (16.0, "t = 16.00 s: controller: 2 overruns")]
    rows = [(t, np.array(_arr(o.scalars))) for t, o in rec.of(SERIES_ENTITY, rr.Scalars) if t is not None]
    count = {round(t * 100): r[INDEX["faults begun [count]"]] for t, r in rows}
    assert count[0] == 1 and count[700] == 1 and count[760] == 2 and count[1190] == 2
    assert count[1210] == 3 and count[1490] == 3 and count[1510] == 4 and count[1990] == 4
    # an injected fault or a loss is one line
    assert all(len(v) == 1 for k, v in lanes.items() if not k.endswith("overruns"))


def test_each_legend_names_its_panel_and_has_room_past_the_cursor():
    """A panel's legend lists its own series by short names (the others are one blank row) and its
    time axis runs past the cursor far enough for the legend's width at 1280 px."""
    from aresim.recording.rerun_blueprint import LEGEND_PX_PAD, LEGEND_PX_PER_CHAR, PANEL_PX, PLOT_WINDOW_S, legend_room_s
    from aresim.recording.rerun_series import GROUPS, legend_names
    rooms = {}
    for group, _ in GROUPS:
        shown = [n for n, v in zip(legend_names(group), visible(group)) if v]
        assert all(shown) and set(legend_names(group)) - set(shown) == {""}
        assert max(map(len, shown)) <= 10, shown
        rooms[group] = legend_room_s(group)
        w = LEGEND_PX_PAD + LEGEND_PX_PER_CHAR * max(map(len, shown))
        # the room past the cursor is the legend's share of the panel width
        assert rooms[group] / (PLOT_WINDOW_S + rooms[group]) == pytest.approx(w / PANEL_PX, rel=1e-12)
    assert rooms["rates"] == pytest.approx(40.0 * 40.2 / 309.8) and max(rooms.values()) < 14.0
