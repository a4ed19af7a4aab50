"""Which wind the paper's Figs. 12, 14, 18 and 19 describe together (docs/validation.md section 4).

    python bench/wind_sign.py

Flies the reference ascent in winds built in memory from the data file's design profile and prints,
for each, the body-axis wind ranges (Fig. 12), the extremes of q (Fig. 14), alpha (Fig. 18) and the
pitch gimbal (Fig. 19) over 0-120 s, and whether each extreme lies in the last tick interval of the
paper's axis. The winds: the design wind; the same profile peaking at 12,000 ft (where the vehicle
is tilted little enough for Fig. 12's body-x band); the design wind reversed (a head wind); and a
stronger reversed jet with a 40 ft/s gust. Figures-only: no wind here is part of the vehicle file.
"""
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aresim import vehicle  # noqa: E402
from aresim.flight import simulate  # noqa: E402
from aresim.models import layout as L  # noqa: E402
from aresim.models.plant import OUTPUT_NAMES  # noqa: E402

Y = {n: i for i, n in enumerate(OUTPUT_NAMES)}
K120 = 12000
# the paper's axis limits and tick spacing: an extreme "reaches" when it lies in the last interval
AXES = {"q": (-0.02, 0.04, 0.02), "alpha": (-10.0, 5.0, 5.0), "dy": (-2.0, 6.0, 2.0),
        "wx": (-20.0, 20.0, 10.0), "wz": (-100.0, 50.0, 50.0)}


def reach(name, lo_v, hi_v):
    lo, hi, tick = AXES[name]
    return ("low" if lo <= lo_v < lo + tick else "") + (" high" if hi - tick < hi_v <= hi else "")


def winds(veh):
    w = veh.plant.wind
    low = w._replace(alt_ft=w.alt_ft / 3.0)  # the same profile, its peak at 12,000 ft
    head = w._replace(north_ft_s=-w.north_ft_s, east_ft_s=-w.east_ft_s)
    speed = np.hypot(w.north_ft_s, w.east_ft_s)
    strong = np.interp(w.alt_ft, [0.0, 10e3, 20e3, 30e3, 36e3, 42e3, 50e3, 60e3, 80e3, 200e3],
                       [0.0, 20.0, 40.0, 80.0, 140.0, 140.0, 90.0, 35.0, 10.0, 0.0])
    k = np.divide(strong, speed, out=np.zeros_like(speed), where=speed > 0)
    jet = w._replace(north_ft_s=-w.north_ft_s * k, east_ft_s=-w.east_ft_s * k, gust_amp_ft_s=40.0,
                     gust_center_ft=36e3, gust_half_width_ft=1500.0,
                     gust_toward_rad=math.atan2(-w.east_ft_s[5], -w.north_ft_s[5]))
    return [("design wind (tail, 110 ft/s at 36 kft)", w), ("design profile peaking at 12 kft", low),
            ("design wind reversed (head wind)", head), ("head wind, 140 ft/s at 36 kft, 40 ft/s gust", jet)]


def extremes(base, w):
    """The series of the table over 0-120 s, flown in wind ``w``."""
    veh = dataclasses.replace(base, plant=base.plant._replace(wind=w))
    f = simulate(veh, 120.0)
    y, x = f.y[:K120 + 1], f.x[:K120 + 1]
    return {"wx": y[:, Y["wind_b_x_ft_s"]], "wz": y[:, Y["wind_b_z_ft_s"]], "q": x[:, L.X_Q_RAD_S],
            "alpha": np.degrees(y[:, Y["alpha_rad"]]), "dy": np.degrees(x[:, L.X_DELTA_Y_RAD])}


def main():
    base = vehicle.load(wind="design")
    print("| wind | body x (ft/s) | body z (ft/s) | q max (rad/s) | alpha (deg) | pitch gimbal (deg) | "
          "last tick interval reached |")
    print("|---|---|---|---|---|---|---|")
    for label, w in winds(base):
        s = extremes(base, w)
        got = [f"{n}: {reach(n, v.min(), v.max()).strip()}" for n, v in s.items() if reach(n, v.min(), v.max())]
        print(f"| {label} | {s['wx'].min():.0f} .. {s['wx'].max():.0f} | {s['wz'].min():.0f} .. {s['wz'].max():.0f} "
              f"| {s['q'].max():.4f} | {s['alpha'].min():.2f} .. {s['alpha'].max():.2f} "
              f"| {s['dy'].min():.2f} .. {s['dy'].max():.2f} | {'; '.join(got)} |")


if __name__ == "__main__":
    main()
