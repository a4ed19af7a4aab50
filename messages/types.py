"""Every message of aresim: its Zenoh key, fields with units, JSON Schema and codec, in one place.

Encoding: JSON (UTF-8) with one JSON Schema per channel, which Foxglove decodes. Floats are written
with Python's shortest round-trip repr, so a decoded float is bit-identical to the encoded one.
Every message carries ``t_s`` (sim time), ``frame`` (the frame index k, t_s = k dt), ``seq``
(per-publisher sequence number) and ``stamp_ns`` (wall-clock publish time, ns since the epoch).
"""
import json
import math
from dataclasses import dataclass

HEADER = (
    ("t_s", "f64", "s", "simulation time of the sample"),
    ("frame", "i64", "", "frame index k, t_s = k * frame period"),
    ("seq", "i64", "", "sequence number of this publisher, from 0"),
    ("stamp_ns", "i64", "ns", "wall-clock publish time, ns since the Unix epoch"),
)


@dataclass(frozen=True)
class MessageType:
    name: str
    key: str
    fields: tuple  # (name, kind, unit, description); kind "f64", "f64[N]", "i64", "str"
    description: str

    @property
    def all_fields(self):
        return HEADER + self.fields

    def schema(self):
        props = {}
        for name, kind, unit, desc in self.all_fields:
            text = f"{desc} [{unit}]" if unit else desc
            if kind == "f64":
                props[name] = {"type": "number", "description": text}
            elif kind == "i64":
                props[name] = {"type": "integer", "description": text}
            elif kind == "str":
                props[name] = {"type": "string", "description": text}
            else:
                n = int(kind[4:-1])
                props[name] = {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n,
                               "description": text}
        return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": self.name,
                "description": self.description, "type": "object", "properties": props,
                "required": [f[0] for f in self.all_fields]}

    def schema_bytes(self):
        return json.dumps(self.schema(), separators=(",", ":")).encode()


class MessageError(ValueError):
    """A payload that does not decode as its topic's message; the text names topic and field."""


def encode(mt, msg):
    """Bytes of a message dict (fields in schema order). Floats round-trip exactly."""
    out = {}
    for name, kind, _unit, _d in mt.all_fields:
        v = msg[name]
        if kind == "f64":
            out[name] = float(v)
        elif kind == "i64":
            out[name] = int(v)
        elif kind == "str":
            out[name] = str(v)
        else:
            out[name] = [float(a) for a in v]
    return json.dumps(out, separators=(",", ":"), allow_nan=True).encode()


MAX_PAYLOAD = 65536


def decode(mt, payload, topic=None, finite=True):
    """Parse and check a payload; raises MessageError naming the topic and the offending field."""
    where = topic or mt.key
    if len(payload) > MAX_PAYLOAD:
        raise MessageError(f"{where}: payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    try:
        obj = json.loads(bytes(payload))
    except (ValueError, UnicodeDecodeError) as e:
        raise MessageError(f"{where}: not JSON ({type(e).__name__})") from None
    if not isinstance(obj, dict):
        raise MessageError(f"{where}: not a JSON object")
    out = {}
    for name, kind, _unit, _d in mt.all_fields:
        if name not in obj:
            raise MessageError(f"{where}: missing field '{name}'")
        v = obj[name]
        if kind == "f64":
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise MessageError(f"{where}: field '{name}' must be a number")
            v = float(v)
            if finite and not math.isfinite(v):
                raise MessageError(f"{where}: field '{name}' is not finite")
        elif kind == "i64":
            if isinstance(v, bool) or not isinstance(v, int):
                raise MessageError(f"{where}: field '{name}' must be an integer")
        elif kind == "str":
            if not isinstance(v, str) or len(v) > 256:
                raise MessageError(f"{where}: field '{name}' must be a short string")
        else:
            n = int(kind[4:-1])
            if not isinstance(v, list) or len(v) != n:
                raise MessageError(f"{where}: field '{name}' must be an array of {n} numbers")
            for a in v:
                if isinstance(a, bool) or not isinstance(a, (int, float)):
                    raise MessageError(f"{where}: field '{name}' must hold numbers only")
                if finite and not math.isfinite(a):
                    raise MessageError(f"{where}: field '{name}' holds a non-finite number")
            v = [float(a) for a in v]
        out[name] = v
    return out


VEHICLE_STATE = MessageType("aresim.VehicleState", "ares/vehicle/state", (
    ("r_eci_ft", "f64[3]", "ft", "cg position, Earth-centred inertial frame"),
    ("v_eci_ft_s", "f64[3]", "ft/s", "inertial velocity, ECI components"),
    ("q_bi", "f64[4]", "", "attitude quaternion of the body frame w.r.t. ECI, scalar last"),
    ("omega_b_rad_s", "f64[3]", "rad/s", "body angular rates p, q, r"),
    ("eta", "f64[6]", "in", "bending-mode coordinates (modal, inches as in Fig. 17)"),
    ("eta_dot", "f64[6]", "in/s", "bending-mode rates"),
    ("delta_y_rad", "f64", "rad", "achieved pitch gimbal angle"),
    ("delta_z_rad", "f64", "rad", "achieved yaw gimbal angle"),
    ("mass_slug", "f64", "slug", "vehicle mass"),
    ("weight_lbf", "f64", "lbf", "mass times standard gravity (Fig. 8)"),
    ("cg_ft", "f64[3]", "ft", "centre of gravity, structure frame (origin at the top, x aft)"),
    ("inertia_slugft2", "f64[6]", "slug*ft^2", "Ixx, Iyy, Izz, Ixy, Ixz, Iyz about the cg"),
    ("altitude_ft", "f64", "ft", "geodetic altitude above the ellipsoid"),
    ("latitude_deg", "f64", "deg", "geodetic latitude"),
    ("longitude_deg", "f64", "deg", "longitude"),
    ("v_rel_ft_s", "f64", "ft/s", "speed relative to the rotating Earth (Fig. 4)"),
    ("mach", "f64", "", "air-relative speed over the speed of sound"),
    ("qbar_psf", "f64", "lbf/ft^2", "dynamic pressure 0.5 rho Vm^2"),
    ("alpha_rad", "f64", "rad", "angle of attack, eq. 28"),
    ("beta_rad", "f64", "rad", "sideslip angle, eq. 29"),
    ("thrust_lbf", "f64", "lbf", "total thrust, eq. 41"),
    ("base_force_lbf", "f64", "lbf", "base force F_base of eq. 25"),
    ("x_cp_ft", "f64", "ft", "centre of pressure from the top of the vehicle, eq. 61"),
    ("wind_b_ft_s", "f64[3]", "ft/s", "wind velocity in body axes"),
    ("vm_b_ft_s", "f64[3]", "ft/s", "air-stream velocity in body axes, eq. 24"),
    ("euler_deg", "f64[3]", "deg", "1-2-3 Euler angles phi, theta, psi of eq. 10 (w.r.t. ECI)"),
), "Plant state at the start of a frame and the flight condition derived from it")

GUIDANCE_COMMAND = MessageType("aresim.GuidanceCommand", "ares/guidance/command", (
    ("q_cmd", "f64[4]", "", "commanded attitude quaternion w.r.t. ECI, scalar last"),
    ("phase", "str", "", "guidance phase: vertical_rise, roll, pitch_program, hold"),
), "Commanded attitude of the guidance program (Fig. 13)")

IMU = MessageType("aresim.Imu", "ares/sensors/imu", (
    ("q_meas_bi", "f64[4]", "", "attitude measured at the instrument unit (bending slope included), scalar last"),
    ("omega_meas_b_rad_s", "f64[3]", "rad/s", "rates measured at the instrument unit (bending rate, noise and bias included)"),
), "Instrument-unit measurement, eq. 51-52")

CONTROL_COMMAND = MessageType("aresim.ControlCommand", "ares/control/command", (
    ("delta_y_rad", "f64", "rad", "pitch gimbal command (after bending filters and limit)"),
    ("delta_z_rad", "f64", "rad", "yaw gimbal command"),
    ("t_rcs_ftlbf", "f64", "ft*lbf", "RCS roll torque command"),
    ("q_err", "f64[4]", "", "attitude-error quaternion of eq. 45 from the measured attitude"),
    ("delta_y_achieved_rad", "f64", "rad", "achieved pitch gimbal angle at this frame's start"),
    ("delta_z_achieved_rad", "f64", "rad", "achieved yaw gimbal angle at this frame's start"),
    ("held", "i64", "", "1 when the inputs were invalid or stale and the previous command was held"),
    ("imu_frame", "i64", "", "frame of the imu sample this command was computed from (-1: none yet)"),
), "Flight controller output, eq. 47-49")

STATUS = MessageType("aresim.NodeStatus", "ares/{node}/status", (
    ("node", "str", "", "node name"),
    ("pid", "i64", "", "operating-system process id"),
    ("rate_hz", "f64", "Hz", "configured rate"),
    ("cycles", "i64", "", "cycles run"),
    ("overruns", "i64", "", "missed deadlines"),
    ("rejected", "i64", "", "rejected (malformed) messages"),
), "Node health, published at 1 Hz or more")

ALL = (VEHICLE_STATE, GUIDANCE_COMMAND, IMU, CONTROL_COMMAND)
BY_KEY = {m.key: m for m in ALL}


def type_for_key(key):
    """The message type of a concrete key (status keys match ares/<node>/status)."""
    if key in BY_KEY:
        return BY_KEY[key]
    parts = key.split("/")
    if len(parts) == 3 and parts[0] == "ares" and parts[2] == "status":
        return STATUS
    return None
