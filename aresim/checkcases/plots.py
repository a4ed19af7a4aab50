"""Overlay our check-case run on the reference sims (matplotlib, Agg backend, one PNG per case)."""
import numpy as np

from .dynamics import COL

PANELS = (
    ("altitudeMsl_ft", "altitude (ft)"),
    ("feVelocity_ft_s_Z", "V down (ft/s)"),
    ("longitude_deg", "longitude (deg)"),
    ("latitude_deg", "latitude (deg)"),
    ("feVelocity_ft_s_Y", "V east (ft/s)"),
    ("mach", "Mach"),
    ("eulerAngle_deg_Yaw", "yaw (deg)"),
    ("eulerAngle_deg_Pitch", "pitch (deg)"),
    ("eulerAngle_deg_Roll", "roll (deg)"),
    ("bodyAngularRateWrtEi_deg_s_Roll", "p (deg/s)"),
    ("bodyAngularRateWrtEi_deg_s_Pitch", "q (deg/s)"),
    ("bodyAngularRateWrtEi_deg_s_Yaw", "r (deg/s)"),
)
WRAP = ("eulerAngle_deg_Yaw", "eulerAngle_deg_Roll")


def _unwrap_deg(y):
    return np.degrees(np.unwrap(np.radians(y)))


def _figure(result, relative):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ref = result.ref
    t = ref.time_s
    fig, axes = plt.subplots(4, 3, figsize=(14, 12), sharex=True)
    colors = dict(zip(sorted(ref.sims), plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for ax, (col, label) in zip(axes.flat, PANELS):
        ours = result.rec[:, COL[col]]
        ids, vals = ref.stack(col)
        if relative and ids:
            # every sim relative to ours (wrapped for angles), then everything relative to their median
            d = vals - ours[None, :]
            if col in WRAP or col == "longitude_deg":
                d = (d + 180.0) % 360.0 - 180.0
            med = np.median(d, axis=0)
            d = d - med[None, :]
            ax.fill_between(t, d.min(axis=0), d.max(axis=0), color="0.85", label="envelope")
            for sid, y in zip(ids, d):
                ax.plot(t, y, lw=1.0, color=colors[sid], label=f"sim_{sid}")
            ax.plot(t, -med, "k--", lw=1.4, label="aresim")
        else:
            for sid, y in zip(ids, vals):
                ax.plot(t, _unwrap_deg(y) if col in WRAP else y, lw=1.0, color=colors[sid], label=f"sim_{sid}")
            ax.plot(t, _unwrap_deg(ours) if col in WRAP else ours, "k--", lw=1.4, label="aresim")
        r = result.full.get(col)
        dev = "n/a" if r is None else f"{r.max_dev:.2g}"
        ax.set_title(f"{label}{' - median of sims' if relative else ''}: max outside band {dev}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="y", useOffset=False, style="sci", scilimits=(-3, 5))
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes.flat[0].legend(fontsize=8)
    s = result.setup
    what = "differences from the median of the reference sims" if relative else "time histories"
    fig.suptitle(f"NESC check-case {s.number}: {s.title} ({s.folder}), {what}", fontsize=11)
    fig.tight_layout()
    return fig, plt


def plot_case(result, directory):
    """Write two PNGs into ``directory`` and return their paths.

    ``checkcase_NN.png``: each reference sim as a thin line, ours dashed black on top.
    ``checkcase_NN_dev.png``: the same relative to the sims' median, with the envelope shaded, so
    that sub-foot differences on a 15 000 ft scale are visible. Panel titles give our largest
    distance outside the band (``compare.ColumnResult.max_dev``).
    """
    from pathlib import Path
    paths = []
    for relative, suffix in ((False, ""), (True, "_dev")):
        fig, plt = _figure(result, relative)
        path = Path(directory) / f"checkcase_{result.setup.number:02d}{suffix}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths
