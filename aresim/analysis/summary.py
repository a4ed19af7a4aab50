"""The per-run summary of a flight: peak loads and control quantities, and the burnout state.

``summarize`` is compiled and reads the frame records a flight writes (``flight.fly``), so the batched
Monte Carlo and a single ``simulate`` give the same numbers bit for bit: the same records, the same
compiled reductions. Fields (``SUMMARY_FIELDS``), all over frames 0 .. n of the flight:

    qbar_max_psf            peak dynamic pressure; t_qbar_max_s, mach_at_qbar_max at that frame
    alpha_max_deg           peak |alpha|, beta_max_deg peak |beta|, alpha_total_max_deg peak total angle
                            of attack (between body x and the air-relative velocity); these three only
                            where qbar >= the campaign's alpha_qbar_min_psf (alpha is meaningless on the pad),
                            NaN when no frame reaches that floor (not measured: a requirement on them fails)
    qbar_alpha_max_psf_deg  peak qbar * total angle of attack (the aerodynamic load indicator), at t_...
    gimbal_max_deg          peak achieved TVC angle, either axis (gimbal_y/z_max_deg per axis);
                            gimbal_rate_max_deg_s its peak rate; gimbal_cmd_max_deg the peak command
    rcs_torque_max_ftlbf    peak roll-control torque command
    eta_max                 peak |eta| over the six bending coordinates (eta1_max .. eta6_max per mode)
    att_err_max_deg         peak rigid-body attitude error: angle between the true attitude and the
                            guidance command (frames 0 .. n - 1, where a command exists)
    body_rate_max_deg_s     peak |p|, |q| or |r|
    held_frames             control cycles that held the previous command (non-finite input)
    nonfinite               1 if the state ever became non-finite (the run diverged), else 0
    burnout_*               state at the last frame (burnout at the vehicle's default duration):
                            time, altitude, Earth-relative and inertial speed, Mach, Earth-relative
                            flight-path angle, mass, latitude, longitude, qbar
"""
import math

import numpy as np
from numba import njit

from ..models import layout as lo
from ..models.quat import qerr

SUMMARY_FIELDS = (
    "qbar_max_psf", "t_qbar_max_s", "mach_at_qbar_max",
    "alpha_max_deg", "beta_max_deg", "alpha_total_max_deg", "qbar_alpha_max_psf_deg", "t_qbar_alpha_max_s",
    "gimbal_max_deg", "gimbal_y_max_deg", "gimbal_z_max_deg", "gimbal_rate_max_deg_s", "gimbal_cmd_max_deg",
    "rcs_torque_max_ftlbf",
    "eta_max", "eta1_max", "eta2_max", "eta3_max", "eta4_max", "eta5_max", "eta6_max",
    "att_err_max_deg", "t_att_err_max_s", "body_rate_max_deg_s",
    "held_frames", "nonfinite",
    "burnout_t_s", "burnout_alt_ft", "burnout_v_rel_ft_s", "burnout_v_inertial_ft_s", "burnout_mach",
    "burnout_gamma_deg", "burnout_mass_slug", "burnout_lat_deg", "burnout_lon_deg", "burnout_qbar_psf",
)
N_SUMMARY = len(SUMMARY_FIELDS)
SIGNED_FIELDS = ("burnout_gamma_deg", "burnout_lat_deg", "burnout_lon_deg")  # every other field is >= 0
INT_FIELDS = ("held_frames", "nonfinite")
_S = {n: i for i, n in enumerate(SUMMARY_FIELDS)}
S_QBAR, S_T_QBAR, S_MACH_QBAR = _S["qbar_max_psf"], _S["t_qbar_max_s"], _S["mach_at_qbar_max"]
S_ALPHA, S_BETA, S_ATOT, S_QA, S_T_QA = (_S["alpha_max_deg"], _S["beta_max_deg"], _S["alpha_total_max_deg"],
                                         _S["qbar_alpha_max_psf_deg"], _S["t_qbar_alpha_max_s"])
S_GIM, S_GIM_Y, S_GIM_Z, S_GIM_RATE, S_GIM_CMD = (_S["gimbal_max_deg"], _S["gimbal_y_max_deg"],
                                                  _S["gimbal_z_max_deg"], _S["gimbal_rate_max_deg_s"],
                                                  _S["gimbal_cmd_max_deg"])
S_RCS, S_ETA, S_ETA1 = _S["rcs_torque_max_ftlbf"], _S["eta_max"], _S["eta1_max"]
S_ATT, S_T_ATT, S_RATE = _S["att_err_max_deg"], _S["t_att_err_max_s"], _S["body_rate_max_deg_s"]
S_HELD, S_NONFIN = _S["held_frames"], _S["nonfinite"]
S_BO = _S["burnout_t_s"]

DEG = 180.0 / math.pi


@njit(cache=True)
def summarize(omega_e, alpha_qbar_min_psf, rec_t, rec_x, rec_y, rec_qc, rec_cmd, n_frames, out):
    """Reduce the records of frames 0 .. n_frames of one flight into out[N_SUMMARY]."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    nonfin = False
    above_floor = False
    for k in range(n_frames + 1):
        t = rec_t[k]
        x = rec_x[k]
        y = rec_y[k]
        for i in range(x.shape[0]):
            if not math.isfinite(x[i]):
                nonfin = True
        qbar = y[lo.Y_QBAR_PSF]
        if qbar > out[S_QBAR]:
            out[S_QBAR] = qbar
            out[S_T_QBAR] = t
            out[S_MACH_QBAR] = y[lo.Y_MACH]
        vx, vy, vz = y[lo.Y_VM_B_X_FT_S], y[lo.Y_VM_B_Y_FT_S], y[lo.Y_VM_B_Z_FT_S]
        atot = math.atan2(math.sqrt(vy * vy + vz * vz), vx) * DEG
        if qbar >= alpha_qbar_min_psf:
            above_floor = True
            a = abs(y[lo.Y_ALPHA_RAD]) * DEG
            if a > out[S_ALPHA]:
                out[S_ALPHA] = a
            b = abs(y[lo.Y_BETA_RAD]) * DEG
            if b > out[S_BETA]:
                out[S_BETA] = b
            if atot > out[S_ATOT]:
                out[S_ATOT] = atot
        qa = qbar * atot
        if qa > out[S_QA]:
            out[S_QA] = qa
            out[S_T_QA] = t
        gy = abs(x[lo.X_DELTA_Y_RAD]) * DEG
        gz = abs(x[lo.X_DELTA_Z_RAD]) * DEG
        if gy > out[S_GIM_Y]:
            out[S_GIM_Y] = gy
        if gz > out[S_GIM_Z]:
            out[S_GIM_Z] = gz
        gr = max(abs(x[lo.X_DELTA_Y_RATE_RAD_S]), abs(x[lo.X_DELTA_Z_RATE_RAD_S])) * DEG
        if gr > out[S_GIM_RATE]:
            out[S_GIM_RATE] = gr
        eta = x[lo.X_ETA]
        for m in range(eta.shape[0]):
            e = abs(eta[m])
            if e > out[S_ETA1 + m]:
                out[S_ETA1 + m] = e
        omega = x[lo.X_OMEGA_B_RAD_S]
        for i in range(omega.shape[0]):
            w = abs(omega[i]) * DEG
            if w > out[S_RATE]:
                out[S_RATE] = w
        if k < n_frames:  # a control cycle ran at frame k
            c = rec_cmd[k]
            gc = max(abs(c[lo.CMD_DELTA_Y_RAD]), abs(c[lo.CMD_DELTA_Z_RAD])) * DEG
            if gc > out[S_GIM_CMD]:
                out[S_GIM_CMD] = gc
            if abs(c[lo.CMD_T_RCS_FTLBF]) > out[S_RCS]:
                out[S_RCS] = abs(c[lo.CMD_T_RCS_FTLBF])
            if c[lo.CMD_HELD] != 0.0:
                out[S_HELD] += 1.0
            qe = qerr(rec_qc[k], x[lo.X_Q_BI])
            s = math.sqrt(qe[0] * qe[0] + qe[1] * qe[1] + qe[2] * qe[2])
            ang = 2.0 * math.atan2(s, abs(qe[3])) * DEG
            if ang > out[S_ATT]:
                out[S_ATT] = ang
                out[S_T_ATT] = t
    if not above_floor:
        out[S_ALPHA] = math.nan
        out[S_BETA] = math.nan
        out[S_ATOT] = math.nan
    out[S_GIM] = max(out[S_GIM_Y], out[S_GIM_Z])
    emax = 0.0
    for m in range(6):
        emax = max(emax, out[S_ETA1 + m])
    out[S_ETA] = emax
    out[S_NONFIN] = 1.0 if nonfin else 0.0
    # burnout state: the last frame
    x = rec_x[n_frames]
    y = rec_y[n_frames]
    r0, r1, r2 = x[lo.X_R_ECI_FT]
    v0, v1, v2 = x[lo.X_V_ECI_FT_S]
    vr0 = v0 + omega_e * r1
    vr1 = v1 - omega_e * r0
    vr2 = v2
    rn = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    vrn = math.sqrt(vr0 * vr0 + vr1 * vr1 + vr2 * vr2)
    sg = (r0 * vr0 + r1 * vr1 + r2 * vr2) / (rn * vrn) if rn * vrn > 0.0 else 0.0
    out[S_BO] = rec_t[n_frames]
    out[S_BO + 1] = y[lo.Y_ALTITUDE_FT]
    out[S_BO + 2] = y[lo.Y_V_REL_FT_S]
    out[S_BO + 3] = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    out[S_BO + 4] = y[lo.Y_MACH]
    out[S_BO + 5] = math.asin(min(1.0, max(-1.0, sg))) * DEG
    out[S_BO + 6] = y[lo.Y_MASS_SLUG]
    out[S_BO + 7] = y[lo.Y_LATITUDE_DEG]
    out[S_BO + 8] = y[lo.Y_LONGITUDE_DEG]
    out[S_BO + 9] = y[lo.Y_QBAR_PSF]


def summarize_flight(veh, flight, alpha_qbar_min_psf=0.0):
    """Summary vector (``SUMMARY_FIELDS`` order) of a recorded ``Flight``."""
    out = np.empty(N_SUMMARY)
    summarize(float(veh.plant.earth.omega_e_rad_s), float(alpha_qbar_min_psf), flight.t_s, flight.x, flight.y,
              flight.q_cmd, flight.cmd, flight.n_frames, out)
    return out


def row_dict(run, summary, d, requirements=()):
    """One result row: run index, summary fields, pass/fail, then the dispersion vector (disp_<name>)."""
    from ..models.plant import DISP_NAMES
    row = {"run": int(run)}
    for i, name in enumerate(SUMMARY_FIELDS):
        v = float(summary[i])
        row[name] = int(v) if name in INT_FIELDS else v
    failed = failed_requirements(row, requirements)
    row["pass"] = not failed
    row["failed"] = ",".join(failed)
    for i, name in enumerate(DISP_NAMES):
        row[f"disp_{name}"] = float(d[i])
    return row


LOST_ATT_ERR_DEG = 90.0  # past this the vehicle points away from its command: control is lost


def failed_requirements(row, requirements):
    """Names of the requirements a run misses. Whatever the campaign asks, a diverged run misses
    'finite', one that ends below the ellipsoid 'above_ground' and one whose attitude error passed
    90 deg 'controlled': a lost flight never passes."""
    failed = [] if not row.get("nonfinite") else ["finite"]
    if row.get("burnout_alt_ft", 0.0) < 0.0:
        failed.append("above_ground")
    if row.get("att_err_max_deg", 0.0) > LOST_ATT_ERR_DEG:
        failed.append("controlled")
    for r in requirements:
        if not bool(r.ok([row[r.metric]])[0]):
            failed.append(r.metric)
    return failed
