"""Rerun logging of aresim messages, shared by the live viewer node, replay and ``aresim view``.

Everything is logged on the ``sim_time`` timeline (a duration: the messages' ``t_s`` in seconds).
Scene (feet, the launch-site frame ``site_frame.SiteFrame``: east, north, up at the pad, turning
with the Earth; geometry in ``vehicle_scene``):

- ``/world/vehicle``: Transform3D (position and attitude) of the body frame and, in the same rows
  at ``GEOMETRY_HZ``, LineStrips3D in body axes: the bent centre line and the instrument unit's
  slope (bending exaggerated), the nozzle turned by the achieved gimbal angles (exaggerated) with
  its thrust arrow (length to scale), the commanded nozzle and the commanded attitude's outline in
  ghost colours beside the vehicle; under it the vehicle model ``body`` and its body axes ``axes``;
- ``/world/trajectory``: three strips, the path flown and its ground track (growing lines) and the
  marker of the vehicle in the whole-trajectory view; ``/world/earth`` (the surface around the
  pad), ``/world/pad``.

Scalar series (``SERIES``: one Scalars instance per series, names with units, on ``/world/vehicle``):
attitude, rates, gimbal, bending, aero, trajectory, mass, and the mode series (guidance phase, the
controller's held flag, gimbal saturation, the age of its IU sample). Text lanes:
``/phases/<phase>`` where each guidance phase begins, ``/events/<event>`` at lift-off, tower clear,
max-Q, burnout (``flight_events``) and when the controller holds; ``/faults/<node>/<fault>``
(``fault_lane``): each fault injected into the run, each loss the recorder counted, and a node's
first overruns or rejected messages, where it begins.

Each topic is logged at most ``hz`` times per second of sim time (30 by default; the flight
condition, the aero, trajectory and mass series, at its own 5 Hz); geometry at
``GEOMETRY_HZ``, the trajectory strips at ``TRACK_HZ``. A live sink (``live=True``) logs the
vehicle's transform and the series row only in the rows of its geometry. The blueprint is
``rerun_blueprint``'s.

Rerun's analytics are switched off (``rerun analytics disable``) before any Rerun code runs.
Nothing listens beyond loopback: the served and spawned viewers are ``rerun`` CLI processes bound to
127.0.0.1 by an explicit ``--bind`` (before Rerun 0.47 the SDK's own ``serve_grpc``/``serve_web_viewer``
bound 0.0.0.0).
"""
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np

from .fault_lane import FaultLane, recorded_gaps, recorded_plan
from .flight_events import FlightEvents
from .rerun_blueprint import default_blueprint
from .site_frame import SiteFrame, geodetic
from .rerun_series import ENTITY as SERIES_ENTITY
from .rerun_series import INDEX as SERIES_INDEX
from .rerun_series import NAMES as SERIES_NAMES
from .rerun_series import FAULT_SERIES, SERIES
from .vehicle_scene import (CG_STATION_FT, GHOST_RGBA, GIMBAL_EXAGGERATION, LENGTH_FT, THRUST_FT_PER_LBF, BentShape,
                            body_of_revolution, earth_patch, ghost_strips, ground_point, nozzle_strips, quat_matrix,
                            thrust_direction, vehicle_drawing, vehicle_flex, vehicle_numbers)

# --- Rerun analytics off, the rerun CLI ----------------------------------------------------------

_ANALYTICS_DONE = False


def rerun_cli():
    """Path of the ``rerun`` executable shipped with rerun-sdk (or on PATH)."""
    try:
        import rerun_cli as _rc
        exe = Path(_rc.__file__).parent / "rerun"
        if exe.is_file():
            return str(exe)
    except ImportError:
        pass
    exe = Path(sys.executable).parent / "rerun"
    if exe.is_file():
        return str(exe)
    found = shutil.which("rerun")
    if not found:
        raise FileNotFoundError("the rerun CLI (rerun-sdk) is not installed")
    return found


def _analytics_config_path():
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(base) / "rerun" / "analytics.json"


def disable_analytics():
    """Make sure Rerun sends no usage data: its config file must say analytics_enabled false
    (what ``rerun analytics disable`` writes; the SDK and the viewer both read it). Idempotent."""
    global _ANALYTICS_DONE
    if _ANALYTICS_DONE:
        return
    os.environ.pop("FORCE_RERUN_ANALYTICS", None)
    path = _analytics_config_path()
    try:
        enabled = json.loads(path.read_text()).get("analytics_enabled", True)
    except (OSError, ValueError):
        enabled = True
    if enabled:
        try:
            subprocess.run([rerun_cli(), "analytics", "disable"], capture_output=True, timeout=30,
                           env=rerun_env())
        except (OSError, subprocess.SubprocessError):
            pass
        try:
            enabled = json.loads(path.read_text()).get("analytics_enabled", True)
        except (OSError, ValueError):
            enabled = True
        if enabled:  # no CLI: write the setting the way the CLI does
            try:
                cfg = json.loads(path.read_text()) if path.exists() else {}
            except (OSError, ValueError):
                cfg = {}
            cfg["analytics_enabled"] = False
            cfg.setdefault("analytics_id", uuid.uuid4().hex)
            cfg.setdefault("metadata", {})
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(cfg))
    _ANALYTICS_DONE = True


def rerun_env():
    """Environment for rerun CLI child processes."""
    env = dict(os.environ)
    env.pop("FORCE_RERUN_ANALYTICS", None)
    return env


def _import_rerun():
    disable_analytics()
    import rerun as rr
    return rr


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port, timeout_s, proc=None):
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if proc is not None and proc.poll() is not None:
            return False
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.1)
    return False


# --- modes: spawn | serve | save:PATH | off ----------------------------------------------------------

def parse_mode(mode):
    """("spawn"|"serve"|"save"|"off", path or None); ValueError for anything else."""
    if mode in ("spawn", "serve", "off"):
        return mode, None
    if mode.startswith("save:") and len(mode) > 5:
        return "save", mode[5:]
    raise ValueError(f"--rerun must be spawn, serve, save:PATH or off, not {mode!r}")


class Viewer:
    """An open Rerun sink: ``rec`` (a RecordingStream or None), ``url`` of a served web viewer, the
    rerun CLI process we started, if any, and for ``save:PATH`` the memory sink and the path."""

    def __init__(self, rec, proc=None, url=None, grpc_url=None, memory=None, path=None):
        self.rec, self.proc, self.url, self.grpc_url = rec, proc, url, grpc_url
        self.memory, self.path = memory, path

    def close(self, keep_serving=False):
        """Flush and leave; a saved view is written here, whole or not at all (OSError: a full disk)."""
        if self.rec is not None:
            try:
                self.rec.flush()
            except Exception:  # noqa: BLE001
                pass
            memory, self.memory = self.memory, None
            if memory is not None:
                from aresim.outfile import write_whole
                write_whole(self.path, memory.drain_as_bytes())
            try:
                self.rec.disconnect()
            except Exception:  # noqa: BLE001
                pass
        if self.proc is not None and not keep_serving:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.proc = None


LIVE_FLUSH_S = 0.5


def start_rerun(mode, app_id="aresim", recording_id=None, grpc_port=None, web_port=None, blueprint=True):
    """Open the sink of a mode. ``serve`` starts ``rerun --serve-web --bind 127.0.0.1`` (a gRPC proxy
    and the web viewer over HTTP) and streams to it; ``spawn`` starts a native viewer bound to
    127.0.0.1 (it needs a display); ``save:PATH`` writes an .rrd; ``off`` gives a Viewer with rec None."""
    kind, path = parse_mode(mode)
    if kind == "off":
        return Viewer(None)
    rr = _import_rerun()
    # a live viewer pays per chunk received: one chunk per entity and flush, so a longer tick than
    # the SDK's default keeps it in step (the tick is also the most a row waits)
    batcher = None if kind == "save" else rr.ChunkBatcherConfig(flush_tick=LIVE_FLUSH_S)
    rec = rr.RecordingStream(app_id, recording_id=recording_id or str(uuid.uuid4()), batcher_config=batcher)
    bp = default_blueprint() if blueprint else None
    if kind == "save":
        # into memory, then written by close(): Rerun's own file sink retries a full disk forever
        # and reports a file cut short by a size limit as written
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        memory = rec.memory_recording()
        if bp is not None:
            rec.send_blueprint(bp, make_active=False, make_default=True)
        return Viewer(rec, memory=memory, path=Path(path))
    grpc_port = grpc_port or _free_port()
    cmd = [rerun_cli(), "--bind", "127.0.0.1", "--port", str(grpc_port)]
    url = None
    if kind == "serve":
        web_port = web_port or _free_port()
        cmd += ["--serve-web", "--web-viewer-port", str(web_port)]
    else:
        cmd += ["--expect-data-soon"]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=rerun_env())
    if not _wait_port(grpc_port, 20, proc):
        proc.kill()
        proc.wait()
        raise RuntimeError(f"rerun viewer ({' '.join(cmd[1:])}) did not start"
                           + (" (spawn needs a display)" if kind == "spawn" else ""))
    grpc_url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    if kind == "serve":
        _wait_port(web_port, 20, proc)
        url = f"http://127.0.0.1:{web_port}/?url={grpc_url.replace('+', '%2B')}"
    rec.connect_grpc(grpc_url, default_blueprint=bp)
    return Viewer(rec, proc, url, grpc_url)


# --- the logger ------------------------------------------------------------------------------------------

def error_angles_deg(q_err):
    """Small-angle roll, pitch, yaw errors (deg) of an error quaternion (scalar last): 2 v sign(w)."""
    v = np.asarray(q_err[:3], float)
    w = q_err[3]
    return np.degrees(2.0 * v * (1.0 if w >= 0 else -1.0))


def recorded_run(mcap_path):
    """What the Rerun view of a recording needs besides its messages, as RerunLogger keywords: the
    attached vehicle data file (named by the ``vehicle_file`` metadata, or None), the fault plan
    of the run and the recorder's sequence gaps."""
    from mcap.records import Attachment, Metadata

    from .reader import iter_records
    run, stats, files = {}, {}, {}
    for rec in iter_records(mcap_path):
        if isinstance(rec, Metadata) and rec.name == "aresim.run":
            run = dict(rec.metadata)
        elif isinstance(rec, Metadata) and rec.name == "aresim.recorder":
            stats = dict(rec.metadata)
        elif isinstance(rec, Attachment):
            files[rec.name] = rec.data
    return {"vehicle_toml": files.get(run.get("vehicle_file")), "faults": recorded_plan(run),
            "gaps": recorded_gaps(stats)}


def recorded_vehicle(mcap_path):
    """The vehicle data file attached to a recording (named by its ``vehicle_file`` metadata), or None."""
    return recorded_run(mcap_path)["vehicle_toml"]


PHASES = ("vertical_rise", "roll", "pitch_program", "hold")
# What the scene needs per second of sim time: the vehicle's transform at the logger's hz, the
# geometry that moves on the vehicle (bent line, nozzle, thrust, IU slope, commanded ghost) at
# GEOMETRY_HZ, the trajectory and ground track (whole strips) at TRACK_HZ.
GEOMETRY_HZ = 10.0
TRACK_HZ = 1.0
# one row of the series per frame that has a control command (it follows the state of its frame):
# without commands for this long, the states carry the rows
CONTROL_GAP_S = 0.2
# A live viewer's plots show 40 s in about 300 px: 7.5 px a second resolve nothing above 3.75 Hz, so
# rows at 10 Hz (Nyquist 5 Hz, above the 4.3 Hz third bending mode) draw the same lines as 30 Hz at a
# third of the viewer's work a frame (12 panels query the one series entity). A live sink logs them
# in the rows of the geometry; a saved .rrd keeps every row, for zooming in.
LIVE_SERIES_HZ = GEOMETRY_HZ
# The vehicle's strips (bent line, nozzle, thrust, ghost) in the order _geometry draws them, with
# their colours and widths: constant, so logged once (static) and not with every row
NOZZLE_STRIPS = 8    # vehicle_scene.nozzle_strips(segments=12): two rims and six generatrices
GHOST_STRIPS = 11    # vehicle_scene.ghost_strips(lines=6): six profile lines, four rims, the nose
STRIP_COLORS = ([(255, 200, 0), (255, 60, 200), (255, 110, 30), (90, 90, 100), GHOST_RGBA]
                + [(80, 80, 90)] * NOZZLE_STRIPS + [GHOST_RGBA] * GHOST_STRIPS)
STRIP_RADII = [0.8, 0.7, 1.4, 0.5, 0.7] + [0.4] * NOZZLE_STRIPS + [0.6] * GHOST_STRIPS
FOLLOW_OFFSET_FT = (0.0, 80.0, 0.0)   # the commanded-attitude ghost beside the vehicle (north)
MARKER_RGB = (255, 0, 255)   # the vehicle in the whole-trajectory view: a colour nothing else there has
FLEX_STRIPS = ("bent centre line", "IU slope", "thrust", "nozzle axis", "commanded nozzle")


def status_topic(topic):
    return topic.startswith("ares/") and topic.endswith("/status")


class RerunLogger:
    """Log decoded aresim messages (dicts of ``aresim.messages.types.decode``) to a RecordingStream.

    ``calls`` counts the log calls (entity updates) and ``stats`` them per entity, so that the
    amount logged per second of sim time can be measured."""

    TOPICS = frozenset(("ares/vehicle/state", "ares/vehicle/condition", "ares/guidance/command",
                        "ares/control/command"))

    def __init__(self, rec, hz=30.0, vehicle_toml=None, batch=0, faults=None, gaps=(), series_hz=None, live=False):
        self.rec = rec
        # a live viewer shows each entity at the newest row of each flush (LIVE_FLUSH_S) and pays per
        # chunk: the vehicle's transform and the series row go out only with its geometry, one row
        # of one entity
        self.live = bool(live)
        # batch = N > 0: buffer series and transforms, send them as columns every N messages (offline)
        self.batch = int(batch)
        self._cols = {}
        self._rr = _import_rerun() if rec is not None else None
        self.period = 1.0 / hz if hz and hz > 0 else 0.0
        self.series_hz = series_hz  # series rows per sim second (None: one per logged frame; live: GEOMETRY_HZ)
        self._last = {}
        self._slots = {}
        self._site = None
        self._c_lb = None            # C^{L/B} of the last state
        self._q_cmd_site = None
        self._cmd = (0.0, 0.0)       # the last gimbal command (rad)
        self._phase = None
        self._held = 0
        self._setup_done = False
        self._vehicle_toml = vehicle_toml
        self._num = vehicle_numbers(vehicle_toml)
        self._bent = None
        self._track, self._ground = [], []
        self._centre_depth = None
        self._thrust_lbf = 0.0       # of the last flight condition
        self._events = FlightEvents()
        self._faults = FaultLane(faults, gaps)
        self.row = np.full(len(SERIES_NAMES), np.nan)
        self._t_control = None
        self._withheld = None        # sim time of a state whose row waits for its frame's control command
        self._rows = 0               # series rows sent
        self.logged = 0
        self.calls = 0
        self.stats = {}

    def handles(self, topic):
        return topic in self.TOPICS or status_topic(topic)

    def wants(self, topic, t_s):
        """Whether a message of this topic at sim time t_s is due (the per-topic rate limit).
        Guidance messages (phase changes), flight conditions (5 Hz: the events are found in them) and
        node status (faults) are always wanted."""
        if self.rec is None or not self.handles(topic):
            return False
        if topic in ("ares/guidance/command", "ares/vehicle/condition") or status_topic(topic) or self.period == 0.0:
            return True
        slot = math.floor(t_s / self.period + 1e-6)
        last = self._last.get(topic)
        if last is not None and slot == last:
            return False
        self._last[topic] = slot
        return True

    def _due(self, key, t_s, hz):
        slot = math.floor(t_s * hz + 1e-6)
        if self._slots.get(key) == slot:
            return False
        self._slots[key] = slot
        return True

    def setup(self, cg_station_ft=CG_STATION_FT):
        """Static entities: view coordinates, the vehicle model and axes, the pad, the series styles."""
        if self.rec is None or self._setup_done:
            return
        rr = _import_rerun()
        log = self._log
        log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        pos, tri, col = body_of_revolution(cg_station_ft)
        log("/world/vehicle/body", rr.Mesh3D(vertex_positions=pos, triangle_indices=tri, vertex_colors=col),
            static=True)
        log("/world/vehicle/axes", rr.Arrows3D(vectors=[(60, 0, 0), (0, 40, 0), (0, 0, 40)],
                                               colors=[(255, 40, 40), (40, 220, 40), (60, 90, 255)],
                                               labels=["x", "y", "z"], radii=1.0), static=True)
        log("/world/pad", rr.Boxes3D(centers=[(0, 0, cg_station_ft - LENGTH_FT - 1.0)],
                                     half_sizes=[(60, 60, 1)], colors=[(110, 120, 110, 160)]), static=True)
        log(SERIES_ENTITY, rr.SeriesLines(names=list(SERIES_NAMES), colors=[s[2] for s in SERIES],
                                          widths=[s[3] for s in SERIES]), static=True)
        log("/world/vehicle", rr.LineStrips3D.from_fields(colors=STRIP_COLORS, radii=STRIP_RADII), static=True)
        self._bent = BentShape(*vehicle_flex(self._vehicle_toml), cg_station_ft=cg_station_ft,
                               iu_station_ft=vehicle_drawing(self._vehicle_toml)["iu_station_ft"])
        self._setup_done = True

    def _log(self, path, *a, **kw):
        self.calls += 1
        self.stats[path] = self.stats.get(path, 0) + 1
        self.rec.log(path, *a, **kw)

    def _time(self, t_s):
        self.rec.set_time("sim_time", duration=float(t_s))

    def _set(self, name, value):
        self.row[SERIES_INDEX[name]] = value

    # the series row and the vehicle transform go through these: logged at once, or (batch)
    # buffered as columns
    def _series(self, t_s):
        self._rows += 1
        if self.batch:
            self.calls += 1
            self.stats[SERIES_ENTITY] = self.stats.get(SERIES_ENTITY, 0) + 1
            self._cols.setdefault((SERIES_ENTITY, "series"), []).append((t_s, self.row.copy()))
        else:
            self._log(SERIES_ENTITY, self._rr.Scalars(self.row.copy()))

    def _transform(self, path, t_s, q_xyzw, translation):
        if self.batch:
            self.calls += 1
            self.stats[path] = self.stats.get(path, 0) + 1
            self._cols.setdefault((path, "transform"), []).append((t_s, q_xyzw, translation))
        else:
            rr = self._rr
            self._log(path, rr.Transform3D(translation=translation, quaternion=rr.Quaternion(xyzw=q_xyzw)))

    def finish(self):
        """The end of the messages: the row of a last state that no command followed, then ``flush``."""
        if self.rec is not None and self._withheld is not None and not self.live:
            self._time(self._withheld)
            self._series(self._withheld)
            self._withheld = None
        self.flush()

    def flush(self):
        """Send the buffered columns (batch mode)."""
        if self.rec is None:
            return
        rr = self._rr
        for (path, kind), rows in self._cols.items():
            if not rows:
                continue
            idx = [rr.TimeColumn("sim_time", duration=np.asarray([r[0] for r in rows]))]
            if kind == "series":
                cols = rr.Scalars.columns(scalars=np.asarray([r[1] for r in rows], float))
            else:
                cols = rr.Transform3D.columns(quaternion=np.asarray([r[1] for r in rows], np.float32),
                                              translation=np.asarray([r[2] for r in rows], np.float32))
            self.rec.send_columns(path, indexes=idx, columns=cols)
        self._cols = {}

    def log(self, topic, m):
        """Log one decoded message (no rate limit here: see ``wants``)."""
        if self.rec is None:
            return
        if not self._setup_done:
            self.setup()
        t = float(m["t_s"])
        self._time(t)
        self._fault_lines(t)
        if topic == "ares/vehicle/state":
            self._state(m)
            # the row goes out with the control command of the same frame, which follows (the first
            # state's too: a row before the first command would hold no command at all)
            if (self._t_control is None and not self._rows) or (
                    self._t_control is not None and t - self._t_control < CONTROL_GAP_S):
                self._withheld = t
                self.logged += 1
                return
        elif topic == "ares/vehicle/condition":
            self._condition(m)  # its values go out with the next row, as the guidance phase
            self.logged += 1
            return
        elif topic == "ares/guidance/command":
            self._guidance(m)  # its phase goes out with the next row: the lane moves at most a frame late
            self.logged += 1
            return
        elif topic == "ares/control/command":
            self._control(m)
            self._t_control = t
            self._withheld = None
        elif status_topic(topic):
            self._status(m)
            return
        else:
            return
        if not self.live and (self.series_hz is None or self._due("series", t, self.series_hz)):
            self._series(t)
        self.logged += 1
        if self.batch and self.logged % self.batch == 0:
            self.flush()

    def _state(self, m):
        rr, log, put = self._rr, self._log, self._set
        t = float(m["t_s"])
        if self._site is None:
            self._site = SiteFrame.at(self._num, m["r_eci_ft"], t)
            h0 = self._altitude_ft(m)
            self._centre_depth = self._num["re_ft"] + h0
            epos, etri = earth_patch(self._num["re_ft"], h0)
            log("/world/earth", rr.Mesh3D(vertex_positions=epos, triangle_indices=etri,
                                          albedo_factor=(70, 110, 70, 200)), static=True)
        p, q = self._site.pose(t, m["r_eci_ft"], m["q_bi"])
        self._c_lb = quat_matrix(q)
        geometry = self._due("geometry", t, GEOMETRY_HZ)
        if not geometry and not self.live:
            self._transform("/world/vehicle", t, q, p)
        dy, dz = m["delta_y_achieved_rad"], m["delta_z_achieved_rad"]
        for name, v in zip(("p [deg/s]", "q [deg/s]", "r [deg/s]"), np.degrees(m["omega_b_rad_s"])):
            put(name, v)
        put("pitch achieved [deg]", math.degrees(dy))
        put("yaw achieved [deg]", math.degrees(dz))
        for i in range(6):
            put(f"eta{i + 1} [in]", m["eta"][i])
            put(f"eta_dot{i + 1} [in/s]", m["eta_dot"][i])
        slope = self._bent.iu_slope(m["eta"])
        put("IU slope about y [deg]", math.degrees(slope[1]))
        put("IU slope about z [deg]", math.degrees(slope[2]))
        put("downrange [kft]", math.hypot(p[0], p[1]) / 1000.0)
        if geometry:
            self._geometry(m, slope, t, q, p)
        if self._due("track", t, TRACK_HZ):
            self._track.append(p)
            self._ground.append(ground_point(p, self._altitude_ft(m), self._centre_depth))
            log("/world/trajectory", rr.LineStrips3D(
                [np.asarray(self._track, np.float32), np.asarray(self._ground, np.float32),
                 np.asarray([p, (p[0], p[1], p[2] + 1.0)], np.float32)],
                colors=[(255, 140, 30), (250, 250, 120), MARKER_RGB],
                radii=[rr.Radius.ui_points(2.0), rr.Radius.ui_points(1.5), rr.Radius.ui_points(7.0)],
                labels=["", "", f"t = {t:.0f} s"]))

    def _geometry(self, m, slope, t, q, p):
        """The vehicle's transform and the moving parts on it, in body axes, as one row of line
        strips (colours and widths: the static STRIP_COLORS, STRIP_RADII)."""
        rr = self._rr
        xg = self._num["gimbal_station_ft"]
        k = GIMBAL_EXAGGERATION
        dy, dz = m["delta_y_achieved_rad"], m["delta_z_achieved_rad"]
        nozzle, axis = nozzle_strips(xg, k * dy, k * dz)
        _, cmd_axis = nozzle_strips(xg, k * self._cmd[0], k * self._cmd[1])
        exit_ = axis[1]
        length = self._thrust_lbf * THRUST_FT_PER_LBF
        thrust_dir = thrust_direction(k * dy, k * dz)
        o, v = self._bent.iu_arrow(m["eta"])
        cmd_ext = cmd_axis[1] + (cmd_axis[1] - cmd_axis[0]) * 0.6
        strips = [self._bent.line(m["eta"]), np.vstack([o, o + v]), np.vstack([exit_ - length * thrust_dir, exit_]),
                  axis, np.vstack([cmd_axis[0], cmd_ext])]
        labels = ["", f"IU slope {math.degrees(slope[1]):+.3f}/{math.degrees(slope[2]):+.3f} deg",
                  f"thrust {self._thrust_lbf / 1e6:.2f} Mlbf, gimbal {math.degrees(dy):+.2f}/{math.degrees(dz):+.2f} deg",
                  "", "commanded"]
        strips += nozzle
        labels += [""] * len(nozzle)
        if self._q_cmd_site is not None:
            rel = self._c_lb.T @ quat_matrix(self._q_cmd_site)
            ghost = ghost_strips(rel, self._c_lb.T @ np.asarray(FOLLOW_OFFSET_FT))
            strips += ghost
            labels += ["commanded attitude"] + [""] * (len(ghost) - 1)
        lines = rr.LineStrips3D.from_fields(strips=[np.asarray(s, np.float32) for s in strips], labels=labels)
        if self.batch:  # the transforms go out as columns
            self._transform("/world/vehicle", t, q, p)
            self._log("/world/vehicle", lines)
        elif self.live:  # the series row too: one chunk a flush for all that moves at 10 Hz
            self._log("/world/vehicle", rr.Transform3D(translation=p, quaternion=rr.Quaternion(xyzw=q)), lines,
                      rr.Scalars(self.row.copy()))
        else:
            self._log("/world/vehicle", rr.Transform3D(translation=p, quaternion=rr.Quaternion(xyzw=q)), lines)

    def _altitude_ft(self, m):
        """The geodetic altitude of a state's position (the condition's, at its 5 Hz, lags the state)."""
        return geodetic(self._num["re_ft"], self._num["flattening"], m["r_eci_ft"])[1]

    def _condition(self, m):
        rr, t, put = self._rr, float(m["t_s"]), self._set
        put("altitude [kft]", m["altitude_ft"] / 1000.0)
        put("Mach [-]", m["mach"])
        put("qbar [psf]", m["qbar_psf"])
        put("alpha [deg]", math.degrees(m["alpha_rad"]))
        put("beta [deg]", math.degrees(m["beta_rad"]))
        put("weight [klbf]", m["weight_lbf"] / 1000.0)
        put("thrust [klbf]", m["thrust_lbf"] / 1000.0)
        self._thrust_lbf = m["thrust_lbf"]
        for name, te, text in self._events.update(m):
            self._time(te)
            self._log(f"/events/{name}", rr.TextLog(text, level="INFO"))
            self._time(t)

    def _guidance(self, m):
        rr, t = self._rr, float(m["t_s"])
        if self._site is not None:
            self._q_cmd_site = self._site.pose(t, (0.0, 0.0, 0.0), m["q_cmd"])[1]
        phase = m["phase"]
        self._set("phase (0 rise, 1 roll, 2 pitch, 3 hold)", PHASES.index(phase) if phase in PHASES else -1)
        if phase != self._phase:
            self._log(f"/phases/{phase}", rr.TextLog(f"t = {t:.2f} s: guidance phase {phase}", level="INFO"))
            self._phase = phase

    def _control(self, m):
        t, put = float(m["t_s"]), self._set
        dyc, dzc = m["delta_y_cmd_rad"], m["delta_z_cmd_rad"]
        self._cmd = (dyc, dzc)
        for name, v in zip(("roll error [deg]", "pitch error [deg]", "yaw error [deg]"), error_angles_deg(m["q_err"])):
            put(name, v)
        put("pitch cmd [deg]", math.degrees(dyc))
        put("yaw cmd [deg]", math.degrees(dzc))
        put("held (1)", int(m["held"]))
        put("gimbal cmd at limit (1)", int(max(abs(dyc), abs(dzc)) >= self._num["gimbal_limit_rad"] * (1.0 - 1e-9)))
        put("IU sample age [frames]", m["frame"] - m["imu_frame"] if m["imu_frame"] >= 0 else -1)
        if int(m["held"]) != self._held:
            self._log("/events/controller_held", self._rr.TextLog(
                f"t = {t:.2f} s: controller {'holds its last command' if m['held'] else 'computing again'}",
                level="WARN" if m["held"] else "INFO"))
            self._held = int(m["held"])

    def _status(self, m):
        """Node health: a line on the node's fault lane when its overruns or rejected messages grow."""
        for path, text in self._faults.status(m):
            self._log(path, self._rr.TextLog(text, level="WARN"))
        self._set(FAULT_SERIES, self._faults.count)

    def _fault_lines(self, t):
        """The faults that begin by sim time t, each on its lane at its own time."""
        for te, path, text in self._faults.due(t):
            self._time(te)
            self._log(path, self._rr.TextLog(text, level="WARN"))
            self._time(t)
        self._set(FAULT_SERIES, self._faults.count)


def log_recording(logger, mcap_path):
    """Log the messages of an MCAP recording that ``logger`` wants; returns a Counter of the messages
    skipped per topic because the contract refuses their payload (the caller says so)."""
    import collections

    from aresim.messages.types import MessageError, decode, parse, type_for_key

    from .reader import read_messages
    refused = collections.Counter()
    for m in read_messages(mcap_path):
        mt = type_for_key(m.topic)
        if mt is None:
            continue
        try:  # every message, the ones the view's rate thins out too: the count is the file's
            parse(mt, m.data, m.topic)
        except MessageError:
            refused[m.topic] += 1
            continue
        if logger.wants(m.topic, m.publish_time / 1e9):
            logger.log(m.topic, decode(mt, m.data, m.topic))
    logger.finish()
    return refused


def log_mcap_to_rrd(mcap_path, rrd_path, hz=30.0, app_id="aresim"):
    """Write an .rrd with the Rerun view of an MCAP recording (sim_time timeline, default
    blueprint). Returns (messages logged, Counter of refused payloads per topic)."""
    viewer = start_rerun(f"save:{rrd_path}", app_id=app_id)
    logger = RerunLogger(viewer.rec, hz=hz, batch=2000, **recorded_run(mcap_path))
    logger.setup()
    refused = log_recording(logger, mcap_path)
    viewer.close()
    return logger.logged, refused
