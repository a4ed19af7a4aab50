"""Figures 3-20 of the paper drawn from a recording (same quantities, units and axes): the plant state
from ``ares/vehicle/state`` (100 Hz), the flight condition from ``ares/vehicle/condition`` (5 Hz)."""
from pathlib import Path

import numpy as np

FIGS = {}


def fig(num, title):
    def deco(fn):
        FIGS[num] = (title, fn)
        return fn
    return deco


def _series(ax, t, y, ylabel):
    ax.plot(t, y, lw=1.0)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _stack(plt, t, cols, labels, xlabel="Time (sec)"):
    f, axes = plt.subplots(len(cols), 1, figsize=(7, 2.2 * len(cols)), sharex=True)
    for ax, y, lab in zip(np.atleast_1d(axes), cols, labels):
        _series(ax, t, y, lab)
    np.atleast_1d(axes)[-1].set_xlabel(xlabel)
    return f


def _single(plt, t, y, ylabel, xlabel="Time (sec)"):
    f, ax = plt.subplots(figsize=(7, 4))
    _series(ax, t, y, ylabel)
    ax.set_xlabel(xlabel)
    return f


@fig(3, "Vehicle position in ECI")
def _f3(plt, s, fc, g, c):
    f = plt.figure(figsize=(7, 6))
    ax = f.add_subplot(projection="3d")
    r = s["r_eci_ft"]
    ax.plot(r[:, 0], r[:, 1], r[:, 2])
    ax.set_xlabel("X Position (ft)")
    ax.set_ylabel("Y Position (ft)")
    ax.set_zlabel("Z Position (ft)")
    return f


@fig(4, "Relative velocity")
def _f4(plt, s, fc, g, c):
    return _single(plt, fc["t_s"], fc["v_rel_ft_s"], "Relative Velocity (ft/sec)")


@fig(5, "Altitude")
def _f5(plt, s, fc, g, c):
    return _single(plt, fc["t_s"], fc["altitude_ft"], "Altitude (ft)")


@fig(6, "Mach number")
def _f6(plt, s, fc, g, c):
    return _single(plt, fc["t_s"], fc["mach"], "Mach Number")


@fig(7, "Dynamic pressure")
def _f7(plt, s, fc, g, c):
    return _single(plt, fc["t_s"], fc["qbar_psf"], "Dynamic Pressure (psf)")


@fig(8, "Total weight")
def _f8(plt, s, fc, g, c):
    return _single(plt, fc["t_s"], fc["weight_lbf"], "Rocket Weight (lb)")


@fig(9, "Total thrust")
def _f9(plt, s, fc, g, c):
    return _single(plt, fc["t_s"], fc["thrust_lbf"], "Thrust (lb)")


@fig(10, "Base force versus altitude")
def _f10(plt, s, fc, g, c):
    return _single(plt, fc["altitude_ft"] * 0.3048, fc["base_force_lbf"], "Base Force (lb)", "Altitude (m)")


@fig(11, "Centre of pressure and centre of gravity from the top")
def _f11(plt, s, fc, g, c):
    f, ax = plt.subplots(figsize=(7, 4))
    ax.plot(fc["t_s"], -fc["cg_ft"][:, 0], label="cx")
    ax.plot(fc["t_s"], -fc["x_cp_ft"], label="cp")
    ax.set_ylabel("Location (ft, from the top, aft negative)")
    ax.set_xlabel("Time (sec)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    return f


@fig(12, "Wind velocity in body axes")
def _f12(plt, s, fc, g, c):
    w = fc["wind_b_ft_s"]
    return _stack(plt, fc["t_s"], [w[:, 0], w[:, 1], w[:, 2]], ["Vw.xb (ft/sec)", "Vw.yb (ft/sec)", "Vw.zb (ft/sec)"])


@fig(13, "Commanded quaternions")
def _f13(plt, s, fc, g, c):
    q = g["q_cmd"]
    return _stack(plt, g["t_s"], [q[:, 0], q[:, 1], q[:, 2]], ["q1c", "q2c", "q3c"])


@fig(14, "Body angular rates")
def _f14(plt, s, fc, g, c):
    w = s["omega_b_rad_s"]
    return _stack(plt, s["t_s"], [w[:, 0], w[:, 1], w[:, 2]], ["p (rad/sec)", "q (rad/sec)", "r (rad/sec)"])


@fig(15, "Euler angles (1-2-3, w.r.t. ECI)")
def _f15(plt, s, fc, g, c):
    e = fc["euler_deg"]
    return _stack(plt, fc["t_s"], [e[:, 0], e[:, 1], e[:, 2]], ["phi (deg)", "theta (deg)", "psi (deg)"])


@fig(16, "Attitude-error quaternions")
def _f16(plt, s, fc, g, c):
    q = c["q_err"]
    return _stack(plt, c["t_s"], [q[:, 0], q[:, 1], q[:, 2]], ["q1e", "q2e", "q3e"])


@fig(17, "Flexible modes")
def _f17(plt, s, fc, g, c):
    e = s["eta"]
    return _stack(plt, s["t_s"], [e[:, 0], e[:, 1], e[:, 2]], ["eta1 (inch)", "eta2 (inch)", "eta3 (inch)"])


@fig(18, "Angle of attack and sideslip")
def _f18(plt, s, fc, g, c):
    return _stack(plt, fc["t_s"], [np.degrees(fc["alpha_rad"]), np.degrees(fc["beta_rad"])],
                  ["Angle of Attack (deg)", "Angle of Sideslip (deg)"])


@fig(19, "Gimbal angles")
def _f19(plt, s, fc, g, c):
    return _stack(plt, s["t_s"], [np.degrees(s["delta_y_achieved_rad"]), np.degrees(s["delta_z_achieved_rad"])],
                  ["Pitch Gimbal Angle (deg)", "Yaw Gimbal Angle (deg)"], "Time (s)")


@fig(20, "Moments of inertia about the cg")
def _f20(plt, s, fc, g, c):
    i = fc["inertia_slugft2"]
    return _stack(plt, fc["t_s"], [i[:, 0], i[:, 1], i[:, 2]], ["Ixx (slug-ft2)", "Iyy (slug-ft2)", "Izz (slug-ft2)"])


def plot_recording(path, out_dir, report=None, before_drawing=None):
    """Draw Figs. 3-20 from an MCAP recording into out_dir; returns the PNG paths. ``report``: a
    ScanReport of the read; ``before_drawing()`` is called once the recording is read."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .tables import read_topics

    from aresim.messages.types import MessageError
    try:
        data = read_topics(path, report=report)
    except MessageError as e:  # a figure from a refused message would be a figure of nothing known
        raise ValueError(f"{path}: {e}") from None
    need = ("ares/vehicle/state", "ares/vehicle/condition", "ares/guidance/command", "ares/control/command")
    missing = [k for k in need if k not in data]
    if missing and (data or report is None or report.messages):  # (nothing read at all is before_drawing's error)
        raise ValueError(f"{path}: recording lacks topic(s) {', '.join(missing)}")
    if before_drawing is not None:
        before_drawing()
    if missing:
        raise ValueError(f"{path}: recording lacks topic(s) {', '.join(missing)}")
    s, fc, g, c = (data[k] for k in need)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for num, (title, fn) in sorted(FIGS.items()):
        f = fn(plt, s, fc, g, c)
        f.suptitle(f"Figure {num}. {title}")
        f.tight_layout()
        p = out / f"fig{num:02d}.png"
        f.savefig(p, dpi=90)
        plt.close(f)
        files.append(p)
    return files
