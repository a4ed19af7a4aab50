"""Message dicts from the model's arrays: the one mapping used by the in-process run and the nodes,
so that both publish the same fields with the same bits."""
import numpy as np

from aresim.fsw.guidance import PHASES
from aresim.models import layout as lo

# vehicle/state's fields after the header, in the message's order: (field, index or range of the state)
VEHICLE_STATE_FIELDS = (
    ("r_eci_ft", lo.X_R_ECI_FT), ("v_eci_ft_s", lo.X_V_ECI_FT_S), ("q_bi", lo.X_Q_BI),
    ("omega_b_rad_s", lo.X_OMEGA_B_RAD_S), ("eta", lo.X_ETA), ("eta_dot", lo.X_ETA_DOT),
    ("delta_y_achieved_rad", lo.X_DELTA_Y_RAD), ("delta_z_achieved_rad", lo.X_DELTA_Z_RAD),
)
# control/command's doubles: (field, index or range of the controller output); then held and imu_frame
CONTROL_COMMAND_FIELDS = (
    ("delta_y_cmd_rad", lo.CMD_DELTA_Y_RAD), ("delta_z_cmd_rad", lo.CMD_DELTA_Z_RAD),
    ("t_rcs_cmd_ftlbf", lo.CMD_T_RCS_FTLBF), ("q_err", lo.CMD_Q_ERR),
)
# vehicle/condition's: (field, index or range of the plant outputs)
VEHICLE_CONDITION_FIELDS = (
    ("mass_slug", lo.Y_MASS_SLUG), ("weight_lbf", lo.Y_WEIGHT_LBF), ("cg_ft", lo.Y_CG_FT),
    ("inertia_slugft2", lo.Y_INERTIA_SLUGFT2), ("altitude_ft", lo.Y_ALTITUDE_FT),
    ("latitude_deg", lo.Y_LATITUDE_DEG), ("longitude_deg", lo.Y_LONGITUDE_DEG),
    ("v_rel_ft_s", lo.Y_V_REL_FT_S), ("mach", lo.Y_MACH), ("qbar_psf", lo.Y_QBAR_PSF),
    ("alpha_rad", lo.Y_ALPHA_RAD), ("beta_rad", lo.Y_BETA_RAD), ("thrust_lbf", lo.Y_THRUST_LBF),
    ("base_force_lbf", lo.Y_BASE_FORCE_LBF), ("x_cp_ft", lo.Y_X_CP_FT),
    ("wind_b_ft_s", lo.Y_WIND_B_FT_S), ("vm_b_ft_s", lo.Y_VM_B_FT_S), ("euler_deg", lo.Y_EULER_DEG),
)
# The condition's rate: at every 10 ms frame its 31 doubles would outweigh the plant state's 28 in a
# recording (a smooth trajectory's doubles hardly compress), and a function of the state sampled at
# 5 Hz draws the paper's 128 s figures as well as at 100 Hz (docs/recording.md).
CONDITION_HZ = 5.0


def condition_every(dt_frame_s):
    """Frames between two vehicle/condition messages (frame 0 has one)."""
    return max(1, round(1.0 / (CONDITION_HZ * dt_frame_s)))


def _vec(a):
    return [float(v) for v in a]


def _columns(a, table):
    """The rows of a message body from one of the model's arrays (one row per frame), in field order."""
    return np.column_stack([a[:, ix] if isinstance(ix, slice) else a[:, ix:ix + 1] for _name, ix in table])


def vehicle_state_rows(x):
    """The vehicle/state bodies of frames 0..n (``x``: the flight's state array, one row per frame),
    as ``RowEncoder`` takes them: the fields of ``vehicle_state`` in order."""
    return _columns(x, VEHICLE_STATE_FIELDS)


def vehicle_condition_rows(y):
    """The vehicle/condition bodies of the rows of ``y`` (the flight's plant outputs)."""
    return _columns(y, VEHICLE_CONDITION_FIELDS)


AFT_GYROS = "omega_aft_meas_b_rad_s"  # sensors/imu's field of the aft-skirt rate gyros (empty when not fitted)


def imu_table(aft_fitted):
    """sensors/imu's fields after the header that hold numbers: the aft-skirt gyros' only when fitted."""
    return lo.IMU_FIELDS if aft_fitted else tuple(f for f in lo.IMU_FIELDS if f[0] != AFT_GYROS)


def imu_rows(meas, aft_fitted=True):
    """The sensors/imu bodies of the flight's samples, one row per frame (``RowEncoder`` with
    ``empty=(AFT_GYROS,)`` when the aft-skirt gyros are not fitted)."""
    return _columns(meas, imu_table(aft_fitted))


def header(t_s, frame, seq, stamp_ns):
    return {"t_s": float(t_s), "frame": int(frame), "seq": int(seq), "stamp_ns": int(stamp_ns)}


def _fields(hdr, a, table):
    """The message of header ``hdr`` and the fields of ``table`` from the array ``a``: slices of one
    list of floats, which are the message's values as they are (no conversion per element)."""
    a = a.tolist() if isinstance(a, np.ndarray) else [float(v) for v in a]
    m = dict(hdr)
    for name, ix in table:
        m[name] = a[ix]
    return m


def vehicle_state(hdr, x):
    """x: the plant state (an array or a list)."""
    return _fields(hdr, x, VEHICLE_STATE_FIELDS)


def vehicle_condition(hdr, y):
    """y: the plant outputs (an array or a list)."""
    return _fields(hdr, y, VEHICLE_CONDITION_FIELDS)


_STATE_AT = np.concatenate([np.arange(lo.N_STATE)[ix] if isinstance(ix, slice) else [ix]
                            for _name, ix in VEHICLE_STATE_FIELDS])


def state_vector(m):
    """The plant state array of a vehicle/state message, the inverse of ``vehicle_state`` (the
    actuator rates, not published, are 0: the instrument unit does not see them)."""
    vals = []
    for name, ix in VEHICLE_STATE_FIELDS:
        v = m[name]
        if type(v) is list:
            vals += v
        else:
            vals.append(v)
    x = np.zeros(lo.N_STATE)
    x[_STATE_AT] = vals
    return x


def guidance_command(hdr, q_cmd, phase_id):
    m = dict(hdr)
    m.update({"q_cmd": _vec(q_cmd), "phase": PHASES[int(phase_id)]})
    return m


def imu(hdr, meas, aft_fitted=True):
    m = _fields(hdr, meas, imu_table(aft_fitted))
    if not aft_fitted:
        m[AFT_GYROS] = []
    return m


def imu_vector(m):
    """The model's measurement array of a sensors/imu message (``layout.IMU_FIELDS`` in order); NaN
    for the aft-skirt rates of a vehicle without those gyros, which only the blended controller reads
    (it holds its command on them)."""
    return np.array([v for name, _ in lo.IMU_FIELDS for v in (m[name] or _ABSENT[name])])


_ABSENT = {name: [float("nan")] * (ix.stop - ix.start) for name, ix in lo.IMU_FIELDS}


def control_command(hdr, out, imu_frame=None):
    """imu_frame: the frame of the measurement used; None = this frame's (lockstep, in process)."""
    m = _fields(hdr, out, CONTROL_COMMAND_FIELDS)
    m["held"] = int(out[lo.CMD_HELD])
    m["imu_frame"] = int(hdr["frame"] if imu_frame is None else imu_frame)
    return m


def control_command_rows(cmd):
    """(doubles, integers) of the control/command bodies of frames 0..n-1 (``cmd``: the flight's
    controller outputs, one row per frame), as ``RowEncoder`` takes them: the fields of
    ``control_command`` in order, each command computed from its own frame's IMU sample."""
    doubles = _columns(cmd, CONTROL_COMMAND_FIELDS)
    held = cmd[:, lo.CMD_HELD]
    if not np.all(np.isin(held, (0.0, 1.0))):
        raise ValueError("control/command: 'held' of a controller output must be 0 or 1")
    return doubles, np.column_stack([held.astype(np.int64), np.arange(len(cmd), dtype=np.int64)])


def command_vector(m):
    """(delta_y, delta_z, T_rcs) of a control/command message: the plant's actuator input."""
    u = np.empty(lo.N_INPUT)
    u[lo.U_DELTA_Y_RAD] = m["delta_y_cmd_rad"]
    u[lo.U_DELTA_Z_RAD] = m["delta_z_cmd_rad"]
    u[lo.U_T_RCS_FTLBF] = m["t_rcs_cmd_ftlbf"]
    return u
