"""Message dicts from the model's arrays: the one mapping used by the in-process run and the nodes,
so that both publish the same fields with the same bits."""
import numpy as np

from aresim.fsw.guidance import PHASES
from aresim.models import layout as lo

# vehicle/state's fields after the header, in the message's order: (field, array, index or range)
_VEHICLE_STATE = (
    ("r_eci_ft", "x", lo.X_R_ECI_FT), ("v_eci_ft_s", "x", lo.X_V_ECI_FT_S), ("q_bi", "x", lo.X_Q_BI),
    ("omega_b_rad_s", "x", lo.X_OMEGA_B_RAD_S), ("eta", "x", lo.X_ETA), ("eta_dot", "x", lo.X_ETA_DOT),
    ("delta_y_achieved_rad", "x", lo.X_DELTA_Y_RAD), ("delta_z_achieved_rad", "x", lo.X_DELTA_Z_RAD),
    ("mass_slug", "y", lo.Y_MASS_SLUG), ("weight_lbf", "y", lo.Y_WEIGHT_LBF), ("cg_ft", "y", lo.Y_CG_FT),
    ("inertia_slugft2", "y", lo.Y_INERTIA_SLUGFT2), ("altitude_ft", "y", lo.Y_ALTITUDE_FT),
    ("latitude_deg", "y", lo.Y_LATITUDE_DEG), ("longitude_deg", "y", lo.Y_LONGITUDE_DEG),
    ("v_rel_ft_s", "y", lo.Y_V_REL_FT_S), ("mach", "y", lo.Y_MACH), ("qbar_psf", "y", lo.Y_QBAR_PSF),
    ("alpha_rad", "y", lo.Y_ALPHA_RAD), ("beta_rad", "y", lo.Y_BETA_RAD), ("thrust_lbf", "y", lo.Y_THRUST_LBF),
    ("base_force_lbf", "y", lo.Y_BASE_FORCE_LBF), ("x_cp_ft", "y", lo.Y_X_CP_FT),
    ("wind_b_ft_s", "y", lo.Y_WIND_B_FT_S), ("vm_b_ft_s", "y", lo.Y_VM_B_FT_S), ("euler_deg", "y", lo.Y_EULER_DEG),
)
VEHICLE_STATE_FIELDS = tuple((name, ix) for name, arr, ix in _VEHICLE_STATE if arr == "x")
VEHICLE_OUTPUT_FIELDS = tuple((name, ix) for name, arr, ix in _VEHICLE_STATE if arr == "y")


def _vec(a):
    return [float(v) for v in a]


def _value(a, ix):
    """a[ix] as a message value: a list of floats for a range, a float for one element."""
    return _vec(a[ix]) if isinstance(ix, slice) else float(a[ix])


def _columns(arrays, table):
    """The rows of a message body from the model's arrays (one row per frame), in field order."""
    return np.column_stack([arrays[arr][:, ix] if isinstance(ix, slice) else arrays[arr][:, ix:ix + 1]
                            for _name, arr, ix in table])


def vehicle_state_rows(x, y):
    """The vehicle/state bodies of frames 0..n (``x``, ``y``: the flight's state and output arrays,
    one row per frame), as ``RowEncoder`` takes them: the fields of ``vehicle_state`` in order."""
    return _columns({"x": x, "y": y}, _VEHICLE_STATE)


def imu_rows(meas):
    """The sensors/imu bodies of the flight's instrument-unit samples, one row per frame."""
    return _columns({"m": meas}, tuple((name, "m", ix) for name, ix in lo.IMU_FIELDS))


def header(t_s, frame, seq, stamp_ns):
    return {"t_s": float(t_s), "frame": int(frame), "seq": int(seq), "stamp_ns": int(stamp_ns)}


def vehicle_state(hdr, x, y):
    """x: the plant state, y: the plant outputs (arrays or lists)."""
    m = dict(hdr)
    arrays = {"x": x, "y": y}
    for name, arr, ix in _VEHICLE_STATE:
        m[name] = _value(arrays[arr], ix)
    return m


def state_vector(m):
    """The plant state array of a vehicle/state message, the inverse of ``vehicle_state`` (the
    actuator rates, not published, are 0: the instrument unit does not see them)."""
    x = np.zeros(lo.N_STATE)
    for name, ix in VEHICLE_STATE_FIELDS:
        x[ix] = m[name]
    return x


def guidance_command(hdr, q_cmd, phase_id):
    m = dict(hdr)
    m.update({"q_cmd": _vec(q_cmd), "phase": PHASES[int(phase_id)]})
    return m


def imu(hdr, meas):
    m = dict(hdr)
    for name, ix in lo.IMU_FIELDS:
        m[name] = _vec(meas[ix])
    return m


def control_command(hdr, out, imu_frame=None):
    """imu_frame: the frame of the measurement used; None = this frame's (lockstep, in process)."""
    m = dict(hdr)
    m.update({"delta_y_cmd_rad": float(out[lo.CMD_DELTA_Y_RAD]), "delta_z_cmd_rad": float(out[lo.CMD_DELTA_Z_RAD]),
              "t_rcs_cmd_ftlbf": float(out[lo.CMD_T_RCS_FTLBF]), "q_err": _vec(out[lo.CMD_Q_ERR]),
              "held": int(out[lo.CMD_HELD]),
              "imu_frame": int(hdr["frame"] if imu_frame is None else imu_frame)})
    return m


def command_vector(m):
    """(delta_y, delta_z, T_rcs) of a control/command message: the plant's actuator input."""
    u = np.empty(lo.N_INPUT)
    u[lo.U_DELTA_Y_RAD] = m["delta_y_cmd_rad"]
    u[lo.U_DELTA_Z_RAD] = m["delta_z_cmd_rad"]
    u[lo.U_T_RCS_FTLBF] = m["t_rcs_cmd_ftlbf"]
    return u
