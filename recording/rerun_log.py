"""Rerun logging of aresim messages, shared by the live viewer node and by replay.

Everything is logged on the ``sim_time`` timeline (a duration, the messages' ``t_s``):

- ``/world/vehicle``: a Transform3D (rotation only) of the body frame in a launch frame fixed in
  inertial space at the first vehicle state (X east, Y north, Z up at the pad), under it a body of
  revolution of the Ares-I (about 309 ft long, 18 ft upper stage, nose along body +x, origin at the
  cg), its body axes (x red, y green, z blue) and its bent centre line (``/world/vehicle/bent``,
  deflection exaggerated); ``/world/command``: the commanded attitude, the same model in ghost
  colours 80 ft beside it, and the commanded nose direction as an arrow at the vehicle.
- scalar series, one entity per group with one instance per series (one log call per group):
  ``/attitude_error`` roll, pitch, yaw (deg, from the controller's q_err), ``/rates`` p, q, r
  (deg/s), ``/gimbal/command`` and ``/gimbal/achieved`` pitch, yaw (deg), ``/bending/eta`` and
  ``/bending/eta_dot`` modes 1-6 (in, in/s), ``/flight/altitude_kft``, ``/flight/mach``,
  ``/flight/qbar_psf``, ``/flight/aero_angles`` alpha, beta (deg);
- ``/guidance/phase``: a text log entry at every phase change.

Each topic is logged at most ``hz`` times per second of sim time (30 by default). The default
blueprint has the 3D view beside a grid of time-series panels.

Rerun's analytics are switched off (``rerun analytics disable``) before any Rerun code runs.
Nothing listens beyond loopback: the served and spawned viewers are ``rerun`` CLI processes bound to
127.0.0.1 (the SDK's own ``serve_grpc``/``serve_web_viewer`` would bind 0.0.0.0).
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

from .site_frame import dcm_bi, launch_frame, quat_xyzw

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
    """An open Rerun sink: ``rec`` (a RecordingStream or None), ``url`` of a served web viewer, and
    the rerun CLI process we started, if any."""

    def __init__(self, rec, proc=None, url=None, grpc_url=None):
        self.rec, self.proc, self.url, self.grpc_url = rec, proc, url, grpc_url

    def close(self, keep_serving=False):
        if self.rec is not None:
            try:
                self.rec.flush()
            except Exception:  # noqa: BLE001
                pass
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


def start_rerun(mode, app_id="aresim", recording_id=None, grpc_port=None, web_port=None, blueprint=True):
    """Open the sink of a mode. ``serve`` starts ``rerun --serve-web --bind 127.0.0.1`` (a gRPC proxy
    and the web viewer over HTTP) and streams to it; ``spawn`` starts a native viewer bound to
    127.0.0.1 (it needs a display); ``save:PATH`` writes an .rrd; ``off`` gives a Viewer with rec None."""
    kind, path = parse_mode(mode)
    if kind == "off":
        return Viewer(None)
    rr = _import_rerun()
    rec = rr.RecordingStream(app_id, recording_id=recording_id or str(uuid.uuid4()))
    bp = default_blueprint() if blueprint else None
    if kind == "save":
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        rec.save(path, default_blueprint=bp)
        return Viewer(rec)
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


# --- the vehicle model -------------------------------------------------------------------------------

# (station from the top of the vehicle in ft, radius in ft, RGB): LAS tower, Orion, service module,
# upper stage (18 ft), interstage, five-segment first stage (12.2 ft), aft skirt.
PROFILE = (
    (0.0, 0.0, (200, 60, 40)), (3.0, 1.0, (200, 60, 40)), (38.0, 1.3, (200, 60, 40)),
    (40.0, 3.2, (230, 230, 230)), (46.0, 3.4, (230, 230, 230)), (57.0, 8.25, (200, 200, 205)),
    (59.0, 9.0, (200, 200, 205)), (75.0, 9.0, (235, 235, 235)), (190.0, 9.0, (235, 235, 235)),
    (205.0, 6.1, (90, 90, 95)), (210.0, 6.1, (245, 245, 240)), (300.0, 6.1, (245, 245, 240)),
    (309.0, 7.6, (70, 70, 75)),
)
LENGTH_FT = PROFILE[-1][0]
COMMAND_OFFSET_FT = 80.0
BEND_EXAGGERATION = 100.0
_BEAM_BL = (4.7300408, 7.8532046, 10.9956078)   # free-free beam: first three bending modes


def body_of_revolution(cg_station_ft=220.0, segments=24, ghost=False):
    """Mesh3D arrays (positions, triangles, colours) of the vehicle in body axes: x = cg_station -
    station (nose at +x), origin at the cg."""
    ang = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    pos, col, tri = [], [], []
    for i, (s, r, rgb) in enumerate(PROFILE):
        x = cg_station_ft - s
        for a in ang:
            pos.append((x, r * math.cos(a), r * math.sin(a)))
            c = (120, 200, 255, 110) if ghost else (*rgb, 255)
            col.append(c)
        if i:
            b0, b1 = (i - 1) * segments, i * segments
            for j in range(segments):
                k = (j + 1) % segments
                tri.append((b0 + j, b1 + j, b1 + k))
                tri.append((b0 + j, b1 + k, b0 + k))
    # close the base
    base = len(pos)
    pos.append((cg_station_ft - LENGTH_FT, 0.0, 0.0))
    col.append((120, 200, 255, 110) if ghost else (60, 60, 60, 255))
    b1 = (len(PROFILE) - 1) * segments
    for j in range(segments):
        tri.append((b1 + j, base, b1 + (j + 1) % segments))
    return np.array(pos, np.float32), np.array(tri, np.uint32), np.array(col, np.uint8)


def _beam_shape(bl, xi):
    s = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    return np.cosh(bl * xi) + np.cos(bl * xi) - s * (np.sinh(bl * xi) + np.sin(bl * xi))


class BentShape:
    """An illustrative bent centre line: the six modes (pitch/yaw pairs of the first three bending
    modes) drawn as free-free beam shapes scaled so that each mode's deflection at the gimbal is its
    phi of the vehicle data (eq. 59). Deflection in inches of eta units, drawn in ft times
    BEND_EXAGGERATION."""

    def __init__(self, phi, cg_station_ft, n=40):
        self.phi = np.asarray(phi, float)  # (3, 6)
        self.s = np.linspace(0.0, LENGTH_FT, n)
        # normalised at the aft end (the gimbal of the drawn model; a station inside the beam can sit
        # near a node of a mode shape)
        g = 1.0
        xi = self.s / LENGTH_FT
        self.shapes = np.empty((6, n))
        for i in range(6):
            bl = _BEAM_BL[min(i // 2, 2)]
            self.shapes[i] = _beam_shape(bl, xi) / _beam_shape(bl, np.array([g]))[0]
        self.x = cg_station_ft - self.s

    def line(self, eta):
        eta = np.asarray(eta, float)
        # lateral deflection at station s: sum_i phi[:, i] * eta_i * shape_i(s)  (in) -> ft, exaggerated
        d = (self.phi[:, :, None] * (eta[None, :, None] * self.shapes[None, :, :])).sum(axis=1)
        d = d * (BEND_EXAGGERATION / 12.0)
        return np.stack([self.x + 0 * d[0], d[1], d[2]], axis=1).astype(np.float32)


def _vehicle_flex(vehicle_toml=None):
    """phi (3, 6), the mode shapes at the gimbal, from the vehicle data file's text (eq. 59; default:
    the reference vehicle)."""
    try:
        import tomllib
        if vehicle_toml is None:
            from aresim.vehicle import DEFAULT_VEHICLE
            vehicle_toml = DEFAULT_VEHICLE.read_bytes()
        doc = tomllib.loads(vehicle_toml.decode("utf-8"))
        phi = np.asarray(doc["flex"]["phi"]["value"], float)
        if phi.shape == (3, 6):
            return phi
    except Exception:  # noqa: BLE001
        pass
    phi = np.zeros((3, 6))
    phi[2, 0::2] = (0.00628, -0.00626, 0.00768)
    phi[1, 1::2] = (0.00628, -0.00626, -0.00767)
    return phi


def error_angles_deg(q_err):
    """Small-angle roll, pitch, yaw errors (deg) of an error quaternion (scalar last): 2 v sign(w)."""
    v = np.asarray(q_err[:3], float)
    w = q_err[3]
    return np.degrees(2.0 * v * (1.0 if w >= 0 else -1.0))


# --- blueprint ------------------------------------------------------------------------------------------

SERIES_VIEWS = (
    ("/attitude_error", "Attitude error (deg)"),
    ("/rates", "Body rates (deg/s)"),
    ("/gimbal", "Gimbal: command and achieved (deg)"),
    ("/bending/eta", "Bending modes eta (in)"),
    ("/bending/eta_dot", "Bending mode rates eta_dot (in/s)"),
    ("/flight/altitude_kft", "Altitude (kft)"),
    ("/flight/mach", "Mach"),
    ("/flight/qbar_psf", "Dynamic pressure (psf)"),
    ("/flight/aero_angles", "Alpha and beta (deg)"),
)


def default_blueprint():
    import rerun.blueprint as rrb
    series = [rrb.TimeSeriesView(origin=o, name=n) for o, n in SERIES_VIEWS]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="Vehicle attitude (launch frame: X east, Y north, Z up)",
                                  eye_controls=rrb.EyeControls3D(position=(-340.0, -270.0, 110.0),
                                                                 look_target=(0.0, 40.0, 15.0),
                                                                 eye_up=(0.0, 0.0, 1.0))),
                rrb.TextLogView(origin="/guidance", name="Guidance phase"),
                row_shares=[5, 1]),
            rrb.Grid(*series, grid_columns=3),
            column_shares=[2, 3]),
        rrb.TimePanel(state="collapsed", timeline="sim_time"),
        collapse_panels=True,
    )


def recorded_vehicle(mcap_path):
    """The vehicle data file attached to a recording (named by its ``vehicle_file`` metadata), or None."""
    from mcap.records import Attachment, Metadata

    from .reader import iter_records
    name, files = None, {}
    for rec in iter_records(mcap_path):
        if isinstance(rec, Metadata) and rec.name == "aresim.run":
            name = rec.metadata.get("vehicle_file")
        elif isinstance(rec, Attachment):
            files[rec.name] = rec.data
    return files.get(name)


# --- the logger ------------------------------------------------------------------------------------------

class RerunLogger:
    """Log decoded aresim messages (dicts of ``aresim.messages.types.decode``) to a RecordingStream."""

    TOPICS = frozenset(("ares/vehicle/state", "ares/guidance/command", "ares/control/command"))

    # entity -> (series names, colours or None, line widths or None): one entity per panel group,
    # its series as the instances of one Scalars (one log call per group and message)
    RGB3 = ((230, 80, 80), (80, 200, 80), (80, 120, 240))
    MODES = tuple(f"mode{i}" for i in range(1, 7))
    # pitch-plane modes 1, 3, 5 warm, yaw-plane modes 2, 4, 6 cool
    MODE_RGB = ((230, 60, 60), (60, 120, 230), (240, 150, 40), (60, 190, 220), (180, 60, 170), (60, 170, 90))
    SERIES = {
        "/attitude_error": (("roll", "pitch", "yaw"), RGB3, None),
        "/rates": (("p", "q", "r"), RGB3, None),
        "/gimbal/command": (("pitch_cmd", "yaw_cmd"), ((230, 120, 40), (60, 140, 230)), (1.5, 1.5)),
        "/gimbal/achieved": (("pitch_achieved", "yaw_achieved"), ((150, 60, 10), (20, 60, 140)), (2.5, 2.5)),
        "/bending/eta": (MODES, MODE_RGB, None),
        "/bending/eta_dot": (MODES, MODE_RGB, None),
        "/flight/altitude_kft": (("altitude_kft",), None, None),
        "/flight/mach": (("mach",), None, None),
        "/flight/qbar_psf": (("qbar_psf",), None, None),
        "/flight/aero_angles": (("alpha", "beta"), ((230, 80, 80), (80, 120, 240)), None),
    }

    def __init__(self, rec, hz=30.0, vehicle_toml=None, batch=0):
        self.rec = rec
        # batch = N > 0: buffer scalars and transforms, send them as columns every N messages (offline)
        self.batch = int(batch)
        self._cols = {}
        self._tf = {}
        self._rr = _import_rerun() if rec is not None else None
        self.period = 1.0 / hz if hz and hz > 0 else 0.0
        self._last = {}
        self._frame = None           # C^{L/I}
        self._phase = None
        self._cmd_dir = None
        self._setup_done = False
        self._vehicle_toml = vehicle_toml
        self._bent = None
        self.logged = 0

    def wants(self, topic, t_s):
        """Whether a message of this topic at sim time t_s is due (the per-topic rate limit).
        Guidance messages are always wanted (phase changes)."""
        if self.rec is None or topic not in self.TOPICS:
            return False
        if topic == "ares/guidance/command" or self.period == 0.0:
            return True
        slot = math.floor(t_s / self.period + 1e-6)
        last = self._last.get(topic)
        if last is not None and slot == last:
            return False
        self._last[topic] = slot
        return True

    def setup(self, cg_station_ft=220.0):
        """Static entities: view coordinates, the two vehicle models, axes, series styles."""
        if self.rec is None or self._setup_done:
            return
        rr = _import_rerun()
        log = self.rec.log
        log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        pos, tri, col = body_of_revolution(cg_station_ft)
        log("/world/vehicle/body", rr.Mesh3D(vertex_positions=pos, triangle_indices=tri, vertex_colors=col),
            static=True)
        gpos, gtri, gcol = body_of_revolution(cg_station_ft, ghost=True)
        log("/world/command/body", rr.Mesh3D(vertex_positions=gpos, triangle_indices=gtri, vertex_colors=gcol),
            static=True)
        axes = rr.Arrows3D(vectors=[(60, 0, 0), (0, 40, 0), (0, 0, 40)],
                           colors=[(255, 40, 40), (40, 220, 40), (60, 90, 255)], labels=["x", "y", "z"],
                           radii=1.0)
        log("/world/vehicle/axes", axes, static=True)
        log("/world/command/axes", axes, static=True)
        log("/world/pad", rr.Boxes3D(centers=[(0, 0, cg_station_ft - LENGTH_FT - 1.0)],
                                     half_sizes=[(60, 60, 1)], colors=[(110, 120, 110, 120)]), static=True)
        for path, (names, colors, widths) in self.SERIES.items():
            kw = {"names": list(names)}
            if colors:
                kw["colors"] = list(colors)
            if widths:
                kw["widths"] = list(widths)
            log(path, rr.SeriesLines(**kw), static=True)
        self._bent = BentShape(_vehicle_flex(self._vehicle_toml), cg_station_ft)
        self._setup_done = True

    def _time(self, t_s):
        self.rec.set_time("sim_time", duration=float(t_s))

    # scalars and transforms go through these: logged at once, or (batch) buffered as columns
    def _scalar(self, path, t_s, *v):
        if self.batch:
            col = self._cols.setdefault(path, ([], []))
            col[0].append(t_s)
            col[1].append(v)
        else:
            self.rec.log(path, self._rr.Scalars(np.asarray(v, float)))

    def _rotation(self, path, t_s, q_xyzw, translation=None):
        if self.batch:
            col = self._tf.setdefault(path, ([], [], translation))
            col[0].append(t_s)
            col[1].append(q_xyzw)
        else:
            rr = self._rr
            kw = {} if translation is None else {"translation": translation}
            self.rec.log(path, rr.Transform3D(quaternion=rr.Quaternion(xyzw=q_xyzw), **kw))

    def flush(self):
        """Send the buffered columns (batch mode)."""
        if self.rec is None:
            return
        rr = self._rr
        for path, (t, v) in self._cols.items():
            if t:
                self.rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=np.asarray(t))],
                                      columns=rr.Scalars.columns(scalars=np.asarray(v, float)))
        for path, (t, q, tr) in self._tf.items():
            if t:
                kw = {"quaternion": np.asarray(q, np.float32)}
                if tr is not None:
                    kw["translation"] = np.tile(np.asarray(tr, np.float32), (len(t), 1))
                self.rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=np.asarray(t))],
                                      columns=rr.Transform3D.columns(**kw))
        self._cols = {}
        self._tf = {}

    def log(self, topic, m):
        """Log one decoded message (no rate limit here: see ``wants``)."""
        if self.rec is None:
            return
        if not self._setup_done:
            self.setup()
        rr = self._rr
        t = float(m["t_s"])
        self._time(t)
        log = self.rec.log
        sc = self._scalar
        if topic == "ares/vehicle/state":
            if self._frame is None:
                self._frame = launch_frame(m["r_eci_ft"])
            c_lb = self._frame @ dcm_bi(m["q_bi"]).T
            self._rotation("/world/vehicle", t, quat_xyzw(c_lb))
            sc("/rates", t, *np.degrees(m["omega_b_rad_s"]))
            sc("/gimbal/achieved", t, math.degrees(m["delta_y_achieved_rad"]), math.degrees(m["delta_z_achieved_rad"]))
            sc("/bending/eta", t, *m["eta"])
            sc("/bending/eta_dot", t, *m["eta_dot"])
            if self._bent is not None:
                log("/world/vehicle/bent", rr.LineStrips3D([self._bent.line(m["eta"])], colors=[(255, 200, 0)],
                                                           radii=0.8))
            sc("/flight/altitude_kft", t, m["altitude_ft"] / 1000.0)
            sc("/flight/mach", t, m["mach"])
            sc("/flight/qbar_psf", t, m["qbar_psf"])
            sc("/flight/aero_angles", t, math.degrees(m["alpha_rad"]), math.degrees(m["beta_rad"]))
        elif topic == "ares/guidance/command":
            if self._frame is not None:
                c_lc = self._frame @ dcm_bi(m["q_cmd"]).T
                self._rotation("/world/command", t, quat_xyzw(c_lc), (0.0, COMMAND_OFFSET_FT, 0.0))
                nose = tuple(np.round(c_lc[:, 0], 4))
                if nose != self._cmd_dir:  # the commanded nose only changes with the pitch program
                    log("/world/vehicle_cmd_nose", rr.Arrows3D(vectors=[c_lc[:, 0] * 170.0],
                                                               colors=[(120, 200, 255)], radii=0.8,
                                                               labels=["commanded nose"]))
                    self._cmd_dir = nose
            if m["phase"] != self._phase:
                log("/guidance/phase", rr.TextLog(f"t = {t:.2f} s: {m['phase']}", level="INFO"))
                self._phase = m["phase"]
        elif topic == "ares/control/command":
            sc("/attitude_error", t, *error_angles_deg(m["q_err"]))
            sc("/gimbal/command", t, math.degrees(m["delta_y_cmd_rad"]), math.degrees(m["delta_z_cmd_rad"]))
        else:
            return
        self.logged += 1
        if self.batch and self.logged % self.batch == 0:
            self.flush()


def log_mcap_to_rrd(mcap_path, rrd_path, hz=30.0, app_id="aresim"):
    """Write an .rrd with the Rerun view of an MCAP recording (sim_time timeline, default
    blueprint). Returns the number of messages logged."""
    from aresim.messages.types import decode, type_for_key

    from .reader import read_messages
    viewer = start_rerun(f"save:{rrd_path}", app_id=app_id)
    logger = RerunLogger(viewer.rec, hz=hz, vehicle_toml=recorded_vehicle(mcap_path), batch=2000)
    logger.setup()
    for m in read_messages(mcap_path):
        if not logger.wants(m.topic, m.publish_time / 1e9):
            continue
        mt = type_for_key(m.topic)
        if mt is None:
            continue
        try:
            d = decode(mt, m.data, m.topic)
        except ValueError:
            continue
        logger.log(m.topic, d)
    logger.flush()
    viewer.close()
    return logger.logged
