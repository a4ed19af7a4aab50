"""Message dicts from the model's arrays: the one mapping used by the in-process run and the nodes,
so that both publish the same fields with the same bits."""
import numpy as np

from aresim.fsw.guidance import PHASES
from aresim.models.plant import OUTPUT_NAMES

_Y = {n: i for i, n in enumerate(OUTPUT_NAMES)}


def _vec(a):
    return [float(v) for v in a]


def header(t_s, frame, seq, stamp_ns):
    return {"t_s": float(t_s), "frame": int(frame), "seq": int(seq), "stamp_ns": int(stamp_ns)}


def vehicle_state(hdr, x, y):
    m = dict(hdr)
    m.update({
        "r_eci_ft": _vec(x[0:3]), "v_eci_ft_s": _vec(x[3:6]), "q_bi": _vec(x[6:10]),
        "omega_b_rad_s": _vec(x[10:13]), "eta": _vec(x[13:19]), "eta_dot": _vec(x[19:25]),
        "delta_y_achieved_rad": float(x[25]), "delta_z_achieved_rad": float(x[27]),
        "mass_slug": float(y[_Y["mass_slug"]]), "weight_lbf": float(y[_Y["weight_lbf"]]),
        "cg_ft": _vec(y[_Y["cg_x_ft"]:_Y["cg_z_ft"] + 1]),
        "inertia_slugft2": _vec(y[_Y["ixx_slugft2"]:_Y["iyz_slugft2"] + 1]),
        "altitude_ft": float(y[_Y["altitude_ft"]]), "latitude_deg": float(y[_Y["latitude_deg"]]),
        "longitude_deg": float(y[_Y["longitude_deg"]]), "v_rel_ft_s": float(y[_Y["v_rel_ft_s"]]),
        "mach": float(y[_Y["mach"]]), "qbar_psf": float(y[_Y["qbar_psf"]]), "alpha_rad": float(y[_Y["alpha_rad"]]),
        "beta_rad": float(y[_Y["beta_rad"]]), "thrust_lbf": float(y[_Y["thrust_lbf"]]),
        "base_force_lbf": float(y[_Y["base_force_lbf"]]), "x_cp_ft": float(y[_Y["x_cp_ft"]]),
        "wind_b_ft_s": _vec(y[_Y["wind_b_x_ft_s"]:_Y["wind_b_z_ft_s"] + 1]),
        "vm_b_ft_s": _vec(y[_Y["vm_b_x_ft_s"]:_Y["vm_b_z_ft_s"] + 1]),
        "euler_deg": _vec(y[_Y["euler_phi_deg"]:_Y["euler_psi_deg"] + 1]),
    })
    return m


def state_vector(m):
    """The plant state array of a vehicle/state message, the inverse of ``vehicle_state`` (the
    actuator rates, not published, are 0: the instrument unit does not see them)."""
    x = np.zeros(29)
    x[0:3] = m["r_eci_ft"]
    x[3:6] = m["v_eci_ft_s"]
    x[6:10] = m["q_bi"]
    x[10:13] = m["omega_b_rad_s"]
    x[13:19] = m["eta"]
    x[19:25] = m["eta_dot"]
    x[25] = m["delta_y_achieved_rad"]
    x[27] = m["delta_z_achieved_rad"]
    return x


def guidance_command(hdr, q_cmd, phase_id):
    m = dict(hdr)
    m.update({"q_cmd": _vec(q_cmd), "phase": PHASES[int(phase_id)]})
    return m


def imu(hdr, meas):
    m = dict(hdr)
    m.update({"q_meas_bi": _vec(meas[0:4]), "omega_meas_b_rad_s": _vec(meas[4:7])})
    return m


def control_command(hdr, out, imu_frame=None):
    """imu_frame: the frame of the measurement used; None = this frame's (lockstep, in process)."""
    m = dict(hdr)
    m.update({"delta_y_cmd_rad": float(out[0]), "delta_z_cmd_rad": float(out[1]), "t_rcs_cmd_ftlbf": float(out[2]),
              "q_err": _vec(out[3:7]), "held": int(out[7]),
              "imu_frame": int(hdr["frame"] if imu_frame is None else imu_frame)})
    return m


def command_vector(m):
    """(delta_y, delta_z, T_rcs) of a control/command message: the plant's actuator input."""
    return np.array([m["delta_y_cmd_rad"], m["delta_z_cmd_rad"], m["t_rcs_cmd_ftlbf"]])
