"""The reference ascent beside the bands that the paper's figure axes allow (docs/validation.md).

Prints a markdown table: per figure, our value or range over 0-120 s, the paper's band, in or out,
and for a range which of its ends reach the last tick interval of the paper's axis. MATLAB ends an
automatic axis at the first tick beyond the data, so the paper's own extreme lies in that interval:
an end of ours outside it is a response smaller than the paper's (or past its axis).
Usage: python bench/figure_bands.py [none|design|gust]
"""
import sys

import numpy as np

from aresim import vehicle
from aresim.flight import simulate
from aresim.models import layout as L
from aresim.models.plant import OUTPUT_NAMES

Y = {n: i for i, n in enumerate(OUTPUT_NAMES)}
K120 = 12000

# (figure, quantity, how, paper low, paper high, tick spacing of the paper's axis for a range)
BANDS = [
    ("4", "relative velocity at 120 s (ft/s)", "v_rel_ft_s@120", 3600, 4500, None),
    ("5", "altitude at 120 s (ft)", "altitude_ft@120", 110e3, 140e3, None),
    ("6", "Mach at 120 s", "mach@120", 3.6, 4.5, None),
    ("7", "peak dynamic pressure (psf)", "qbar_psf:max", 550, 700, None),
    ("8", "weight at liftoff (lb)", "weight_lbf@0", 1.9e6, 2.2e6, None),
    ("8", "weight at 120 s (lb)", "weight_lbf@120", 0.5e6, 0.9e6, None),
    ("9", "peak thrust (lb)", "thrust_lbf:max", 2.6e6, 3.5e6, None),
    ("10", "base force range (lb)", "base_force_lbf:range", -12000, 8000, None),
    ("12", "wind body x range (ft/s)", "wind_b_x_ft_s:range", -20, 20, 10),
    ("12", "wind body y range (ft/s)", "wind_b_y_ft_s:range", -40, 20, 20),
    ("12", "wind body z range (ft/s)", "wind_b_z_ft_s:range", -100, 50, 50),
    ("14", "p range (rad/s)", "x:p:range", -0.2, 0.2, 0.2),
    ("14", "q range (rad/s)", "x:q:range", -0.02, 0.04, 0.02),
    ("14", "r range (rad/s)", "x:r:range", -0.01, 0.02, 0.01),
    ("15", "phi range (deg)", "euler_phi_deg:range", 80, 140, 20),
    ("15", "theta range (deg)", "euler_theta_deg:range", -60, -20, 20),
    ("15", "psi range (deg)", "euler_psi_deg:range", -100, 0, 50),
    ("16", "q1e range", "c:q1e:range", -0.02, 0.04, 0.02),
    ("16", "q2e range", "c:q2e:range", -0.02, 0.04, 0.02),
    ("16", "q3e range", "c:q3e:range", -0.01, 0.02, 0.01),
    ("17", "eta1 range (in)", "x:eta1:range", -10, 20, 10),
    ("17", "eta2 range (in)", "x:eta2:range", -4, 2, 2),
    ("17", "eta3 range (in)", "x:eta3:range", -1, 1, 1),
    ("18", "alpha range (deg)", "deg:alpha_rad:range", -10, 5, 5),
    ("18", "beta range (deg)", "deg:beta_rad:range", -5, 5, 5),
    ("19", "pitch gimbal range (deg)", "degx:delta_y:range", -2, 6, 2),
    ("19", "yaw gimbal range (deg)", "degx:delta_z:range", -0.5, 1, 0.5),
    ("20", "Iyy at 0 / 120 s (slug ft^2)", "iyy_slugft2@0,120", 2.5e8, 3.0e8, None),
]


# named parts of the plant state (x) and controller output (c) that the table reads
X_PART = {"p": L.X_P_RAD_S, "q": L.X_Q_RAD_S, "r": L.X_R_RAD_S, "delta_y": L.X_DELTA_Y_RAD,
          "delta_z": L.X_DELTA_Z_RAD, "eta1": L.X_ETA.start, "eta2": L.X_ETA.start + 1, "eta3": L.X_ETA.start + 2}
C_PART = {"q1e": L.CMD_Q_ERR.start, "q2e": L.CMD_Q_ERR.start + 1, "q3e": L.CMD_Q_ERR.start + 2}


def series(f, spec):
    deg = spec.startswith("deg")
    spec = spec[3:].lstrip(":") if deg else spec
    if spec.startswith("x:"):
        v = f.x[:K120 + 1, X_PART[spec[2:]]]
    elif spec.startswith("c:"):
        v = f.cmd[:K120, C_PART[spec[2:]]]
    else:
        v = f.y[:K120 + 1, Y[spec]]
    return np.degrees(v) if deg else v


def reached(lo_v, hi_v, lo, hi, tick):
    """The ends ("low", "high") of a range that lie in the last tick interval of the paper's axis."""
    return tuple(e for e, ok in (("low", lo <= lo_v < lo + tick), ("high", hi - tick < hi_v <= hi)) if ok)


def evaluate(f):
    rows = []
    for fig, label, how, lo, hi, tick in BANDS:
        ends = ""
        if "@" in how:
            name, at = how.split("@")
            ks = [int(float(a) * 100) for a in at.split(",")]
            vals = [f.y[k, Y[name]] for k in ks]
            ok = lo <= vals[0] <= hi
            text = " / ".join(f"{v:.4g}" for v in vals)
        else:
            name, op = how.rsplit(":", 1)
            v = series(f, name)
            if op == "max":
                vals = [v.max()]
                ok = lo <= vals[0] <= hi
                text = f"{vals[0]:.4g}"
            else:
                ok = v.min() >= lo and v.max() <= hi
                text = f"{v.min():.3g} .. {v.max():.3g}"
                if tick is not None:
                    ends = ", ".join(reached(v.min(), v.max(), lo, hi, tick)) or "neither"
        rows.append((fig, label, text, f"{lo:.4g} .. {hi:.4g}", "in" if ok else "OUT", ends))
    return rows


def main(wind="design"):
    f = simulate(vehicle.load(wind=wind), 120.0)
    print(f"| Fig. | quantity | ours ({wind} wind) | paper band | | ends in the paper's last tick interval |\n"
          "|---|---|---|---|---|---|")
    for r in evaluate(f):
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "design")
