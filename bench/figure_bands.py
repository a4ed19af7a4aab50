"""The reference ascent beside the bands that the paper's figure axes allow (docs/validation.md).

Prints a markdown table: per figure, our value or range over 0-120 s, the paper's band, in or out.
Usage: python bench/figure_bands.py [none|design|gust]
"""
import sys

import numpy as np

from aresim import vehicle
from aresim.flight import simulate
from aresim.models.plant import OUTPUT_NAMES

Y = {n: i for i, n in enumerate(OUTPUT_NAMES)}
K120 = 12000

# (figure, quantity, how, paper low, paper high)
BANDS = [
    ("4", "relative velocity at 120 s (ft/s)", "v_rel_ft_s@120", 3600, 4500),
    ("5", "altitude at 120 s (ft)", "altitude_ft@120", 110e3, 140e3),
    ("6", "Mach at 120 s", "mach@120", 3.6, 4.5),
    ("7", "peak dynamic pressure (psf)", "qbar_psf:max", 550, 700),
    ("8", "weight at liftoff (lb)", "weight_lbf@0", 1.9e6, 2.2e6),
    ("8", "weight at 120 s (lb)", "weight_lbf@120", 0.5e6, 0.9e6),
    ("9", "peak thrust (lb)", "thrust_lbf:max", 2.6e6, 3.5e6),
    ("10", "base force range (lb)", "base_force_lbf:range", -12000, 8000),
    ("12", "wind body x range (ft/s)", "wind_b_x_ft_s:range", -20, 20),
    ("12", "wind body y range (ft/s)", "wind_b_y_ft_s:range", -40, 20),
    ("12", "wind body z range (ft/s)", "wind_b_z_ft_s:range", -100, 50),
    ("14", "p range (rad/s)", "x10:range", -0.2, 0.2),
    ("14", "q range (rad/s)", "x11:range", -0.02, 0.04),
    ("14", "r range (rad/s)", "x12:range", -0.01, 0.02),
    ("15", "phi range (deg)", "euler_phi_deg:range", 80, 140),
    ("15", "theta range (deg)", "euler_theta_deg:range", -60, -20),
    ("15", "psi range (deg)", "euler_psi_deg:range", -100, 0),
    ("16", "q1e range", "c3:range", -0.02, 0.04),
    ("16", "q2e range", "c4:range", -0.02, 0.04),
    ("16", "q3e range", "c5:range", -0.01, 0.02),
    ("17", "eta1 range (in)", "x13:range", -10, 20),
    ("17", "eta2 range (in)", "x14:range", -4, 2),
    ("17", "eta3 range (in)", "x15:range", -1, 1),
    ("18", "alpha range (deg)", "deg:alpha_rad:range", -10, 5),
    ("18", "beta range (deg)", "deg:beta_rad:range", -5, 5),
    ("19", "pitch gimbal range (deg)", "degx25:range", -2, 6),
    ("19", "yaw gimbal range (deg)", "degx27:range", -0.5, 1),
    ("20", "Iyy at 0 / 120 s (slug ft^2)", "iyy_slugft2@0,120", 2.5e8, 3.0e8),
]


def series(f, spec):
    deg = spec.startswith("deg")
    spec = spec[3:].lstrip(":") if deg else spec
    if spec.startswith("x"):
        v = f.x[:K120 + 1, int(spec[1:])]
    elif spec.startswith("c"):
        v = f.cmd[:K120, int(spec[1:])]
    else:
        v = f.y[:K120 + 1, Y[spec]]
    return np.degrees(v) if deg else v


def evaluate(f):
    rows = []
    for fig, label, how, lo, hi in BANDS:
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
        rows.append((fig, label, text, f"{lo:.4g} .. {hi:.4g}", "in" if ok else "OUT"))
    return rows


def main(wind="design"):
    f = simulate(vehicle.load(wind=wind), 120.0)
    print(f"| Fig. | quantity | ours ({wind} wind) | paper band | |\n|---|---|---|---|---|")
    for r in evaluate(f):
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "design")
