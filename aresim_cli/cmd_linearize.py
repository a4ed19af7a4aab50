"""``aresim linearize``: the linear model of the Ares-I at one flight time (paper section V-VI).

    aresim linearize --time 60                     # flexible model (eq. 96-99), 2q2e/delta_y as eq. 100
    aresim linearize --time 60 --model rigid       # rigid-body model (eq. 83-95)
    aresim linearize --time 60 --json              # one JSON object (complex numbers as [re, im])
    aresim linearize --time 60 --plot pz.png       # pole-zero map of the pitch channel (Fig. 21)
    aresim linearize --time 60 --source numeric    # central-difference linearization of the 6-DOF model

The operating point is the nominal (rigid-body) nonlinear flight at the given time, with the
commanded attitude equal to the attitude there. Exit status 2 on bad input.
"""
import json
import sys

import numpy as np

from aresim.argtypes import non_negative
from aresim.cli.main import UserError, make_parent
from aresim.outfile import save_figure


def register(sub):
    p = sub.add_parser("linearize", help="linear model (A, B, C, D) and pitch transfer function at a flight time",
                       description="Linearize the Ares-I about the nominal flight at --time T: print A, B, C, D, the "
                                   "poles and zeros and gain of 2q2e/delta_y in the form of eq. 100 of the paper.")
    p.add_argument("--time", type=non_negative, required=True, metavar="T", help="flight time in s (0 .. end of burn)")
    p.add_argument("--model", choices=("rigid", "flex"), default="flex",
                   help="rigid: eq. 83-95 (10 states); flex: eq. 96-99 (22 states, default)")
    p.add_argument("--source", choices=("analytic", "numeric"), default="analytic",
                   help="analytic matrices (default) or central differences of the nonlinear model")
    p.add_argument("--velocity", choices=("relative", "inertial"), default="relative",
                   help="body velocity of the analytic model: air-relative (default, consistent with the "
                        "nonlinear model) or inertial (the paper's eq. 62 taken literally, no Earth-rate term)")
    p.add_argument("--vehicle", default=None, metavar="FILE.toml", help="vehicle data file (default: built-in Ares-I)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write the pole-zero map of 2q2e/delta_y")
    p.set_defaults(func=run, precheck=precheck)


def _c(z):
    return [float(np.real(z)), float(np.imag(z))]


def _model(args):
    from aresim import vehicle
    from aresim.analysis import linear
    veh = vehicle.load(args.vehicle)
    end = veh.duration_s
    if not 0.0 <= args.time <= end:
        raise UserError(f"--time must lie in 0 .. {end:g} s (the flight), got {args.time:g}")
    from aresim.cli.cmd_run import check_flight
    check_flight(linear.reference_flight(veh, until_s=args.time))  # a vehicle that does not fly has no operating point
    op = linear.operating_point(veh, args.time)
    if args.source == "numeric":
        m = linear.numeric_model(veh, args.time, op, velocity=args.velocity, flex=args.model == "flex")
    elif args.model == "rigid":
        m = linear.rigid_model(veh, args.time, op, velocity=args.velocity, coriolis=args.velocity == "relative")
    else:
        m = linear.flex_model(veh, args.time, op, velocity=args.velocity, coriolis=args.velocity == "relative")
    if not all(np.isfinite(a).all() for a in (m.a, m.b, m.c, m.d)):
        raise UserError(f"the linear model at t = {args.time:g} s is not finite: the nominal flight diverged before "
                        f"it (data no vehicle has: check the vehicle file)")
    return veh, op, m


PLOT_TYPES = ("png", "pdf", "svg", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "pgf", "svgz")


def precheck(args):
    """The options alone, before any compiled code (the file name of --plot decides the format)."""
    from aresim.cli.main import output_path
    if args.plot:
        path = output_path(args.plot, "--plot", inputs=((args.vehicle, "the vehicle file"),))
        if path.name.startswith(".") and path.name.count(".") == 1:  # ".png": Path reads it as a name, no suffix
            raise UserError(f"--plot {path}: the file needs a name before its extension")
        if path.suffix.lstrip(".").lower() not in PLOT_TYPES:
            raise UserError(f"--plot {path}: the name must end in one of .{', .'.join(PLOT_TYPES)}")


def run(args):
    from aresim.analysis import linear
    veh, op, m = _model(args)
    tf = linear.factored_tf(m)
    # no thrust (burnout): the gimbal moves nothing and the channel's transfer function is zero, which
    # has no poles, zeros or relative degree to give (the state matrix A still holds)
    zero_tf = tf.gain == 0.0
    poles = np.concatenate([tf.poles, tf.slow_poles])
    zeros = np.concatenate([tf.zeros, tf.slow_zeros])
    if args.plot:
        plot_pz(tf, args.plot, op.t_s, m.kind)
    if args.json:
        obj = {
            "time_s": op.t_s, "model": m.kind, "velocity": args.velocity,
            "channel": "2q2e/delta_y",
            "poles": [_c(p) for p in poles], "zeros": [_c(z) for z in zeros], "gain": tf.gain,
            "relative_degree": None if zero_tf else tf.relative_degree,
            "dominant_poles": [_c(p) for p in tf.poles], "dominant_zeros": [_c(z) for z in tf.zeros],
            "slow_poles": [_c(p) for p in tf.slow_poles], "slow_zeros": [_c(z) for z in tf.slow_zeros],
            "slow_below_rad_s": tf.slow_below_rad_s,
            "cancelled": [[_c(p), _c(z)] for p, z in tf.cancelled],
            "numerator": linear.factor_string(tf.zeros), "denominator": linear.factor_string(tf.poles),
            "zero_transfer": zero_tf,
            "eigenvalues": [_c(e) for e in np.linalg.eigvals(m.a)],
            "states": list(m.states), "inputs": list(m.inputs), "outputs": list(m.outputs),
            "A": m.a.tolist(), "B": m.b.tolist(), "C": m.c.tolist(), "D": m.d.tolist(),
        }
        json.dump(obj, sys.stdout)
        sys.stdout.write("\n")
        return 0
    np.set_printoptions(linewidth=160, precision=5, suppress=False)
    w = sys.stdout.write
    w(f"linear {m.kind} model at t = {op.t_s:.2f} s (Mach {op.mach:.2f}, Q {op.qbar_psf:.0f} psf, "
      f"T {op.thrust_lbf:.4g} lbf, m {op.mass_slug:.0f} slug)\n")
    w(f"states  {', '.join(m.states)}\ninputs  {', '.join(m.inputs)}\noutputs {', '.join(m.outputs)}\n\n")
    for name, mat in (("A", m.a), ("B", m.b), ("C", m.c), ("D", m.d)):
        w(f"{name} =\n{np.array2string(mat)}\n\n")
    w("eigenvalues of A:\n" + "\n".join(f"  {e.real:+.5g} {e.imag:+.5g}j" for e in np.sort_complex(np.linalg.eigvals(m.a))) + "\n\n")
    if zero_tf:
        w(f"2q2e(s)/delta_y(s) = 0: no thrust at t = {op.t_s:g} s (T {op.thrust_lbf:.4g} lbf), so the gimbal moves "
          f"nothing: no poles, zeros or gain to give\n")
        if args.plot:
            w(f"pole-zero map written to {args.plot}\n")
        return 0
    w(f"2q2e(s)/delta_y(s) (form of eq. 100; the slow cluster, |s| < {tf.slow_below_rad_s:.3g} rad/s with as many zeros "
      f"as poles, listed apart):\n")
    w(f"  gain {tf.gain:.5g}  (relative degree {tf.relative_degree})\n")
    w(f"  numerator   {linear.factor_string(tf.zeros) or '1'}\n")
    w(f"  denominator {linear.factor_string(tf.poles) or '1'}\n")
    w(f"  slow poles  {', '.join(f'{p.real:+.4g}{p.imag:+.4g}j' for p in tf.slow_poles) or '-'}\n")
    w(f"  slow zeros  {', '.join(f'{z.real:+.4g}{z.imag:+.4g}j' for z in tf.slow_zeros) or '-'}\n")
    w(f"  poles       {', '.join(f'{p.real:+.4g}{p.imag:+.4g}j' for p in tf.poles)}\n")
    w(f"  zeros       {', '.join(f'{z.real:+.4g}{z.imag:+.4g}j' for z in tf.zeros)}\n")
    w(f"  {len(tf.cancelled)} pole-zero pairs cancelled (modes the channel neither excites nor sees)\n")
    w("paper eq. 100: -0.8589 (s+0.043)(s+3.68)(s-3.75)(s^2-35s+512)(s^2+35s+512) / "
      "(s+0.69)(s-0.015)(s-0.66)(s^2+0.06s+36)(s^2+0.14s+202)(s^2+0.27s+738)\n")
    if args.plot:
        w(f"pole-zero map written to {args.plot}\n")
    return 0


def plot_pz(tf, path, t_s, kind):
    """Pole-zero map of the pitch channel on the axes of Fig. 21 (+-20 real, +-30 imaginary)."""
    # the object API without pyplot: half the import time, no GUI backend
    from matplotlib.figure import Figure
    poles = np.concatenate([tf.poles, tf.slow_poles])
    zeros = np.concatenate([tf.zeros, tf.slow_zeros])
    fig = Figure(figsize=(6.4, 5.4))
    ax = fig.add_subplot()
    ax.plot(poles.real, poles.imag, "x", ms=9, mew=2, color="C3", label="poles")
    ax.plot(zeros.real, zeros.imag, "o", ms=8, mfc="none", mew=1.5, color="C0", label="zeros")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.axvline(0, color="0.6", lw=0.6)
    ax.set_xlim(-20, 20)
    ax.set_ylim(-30, 30)
    ax.set_xlabel("Real axis (rad/s)")
    ax.set_ylabel("Imaginary axis (rad/s)")
    ax.set_title(f"Pole-zero map, 2q2e/delta_y at t = {t_s:.0f} s ({kind})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    fig.tight_layout()
    try:
        make_parent(path)
        save_figure(fig, path, dpi=120)
    except OSError as e:
        raise UserError(f"cannot write {path}: {e.strerror}") from None
