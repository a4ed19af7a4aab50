"""Compare a check-case run with the envelope (min-max band) of the NESC reference sims.

Rule (shared/reference/nesc/README.md, "How to compare"): at each reference time and for each
output, the band is [min, max] over the sims that write it; we pass when our value lies in
[min - m, max + m] with the margin m = max(MARGIN_FRACTION x band width, floor). The floors cover
output rounding where the sims agree to a few digits (case 1's altitude band is 0.002 ft wide).

Angles (yaw, roll) are compared modulo 360 deg: every reference value is taken relative to ours and
wrapped to (-180, 180], so a band that straddles +-180 deg is handled without unwrapping.

Each case is judged twice: against the full envelope, and against the envelope without the sims
that CASES.md section 6 flags as outliers for that case (``OUTLIERS``). Being inside the second is
the stronger evidence: it is the band of the agreeing sims.
"""
import math
from dataclasses import dataclass

import numpy as np

from .dynamics import COL

MARGIN_FRACTION = 0.1

POSITION = ("gePosition_ft_X", "gePosition_ft_Y", "gePosition_ft_Z",
            "eiPosition_ft_X", "eiPosition_ft_Y", "eiPosition_ft_Z")
LATLON = ("latitude_deg", "longitude_deg")
VELOCITY = ("feVelocity_ft_s_X", "feVelocity_ft_s_Y", "feVelocity_ft_s_Z",
            "eiVelocity_ft_s_X", "eiVelocity_ft_s_Y", "eiVelocity_ft_s_Z")
EULER = ("eulerAngle_deg_Yaw", "eulerAngle_deg_Pitch", "eulerAngle_deg_Roll")
RATES = ("bodyAngularRateWrtEi_deg_s_Roll", "bodyAngularRateWrtEi_deg_s_Pitch", "bodyAngularRateWrtEi_deg_s_Yaw")
AIR = ("speedOfSound_ft_s", "airDensity_slug_ft3", "ambientPressure_lbf_ft2", "ambientTemperature_dgR",
       "mach", "dynamicPressure_lbf_ft2", "trueAirspeed_nmi_h")
AERO = ("aero_bodyForce_lbf_X", "aero_bodyForce_lbf_Y", "aero_bodyForce_lbf_Z",
        "aero_bodyMoment_ftlbf_L", "aero_bodyMoment_ftlbf_M", "aero_bodyMoment_ftlbf_N")
OTHER = ("localGravity_ft_s2", "altitudeRateWrtMsl_ft_min")

# Groups of the validation table (docs/checkcases.md); lat/lon deviations are reported in ft.
GROUPS = {
    "altitude": ("altitudeMsl_ft",),
    "position": POSITION + LATLON,
    "velocity": VELOCITY,
    "euler": EULER,
    "rates": RATES,
    "air": AIR + AERO + OTHER,
}
COMPARED = tuple(c for g in GROUPS.values() for c in g)
WRAPPED = frozenset(("eulerAngle_deg_Yaw", "eulerAngle_deg_Roll", "longitude_deg"))

# Margin floors, from the README's suggestions (0.01 ft, 1e-3 ft/s, 1e-6 deg, 1e-3 deg, 1e-4 deg/s);
# the rest are the sims' print precision in those units.
FLOORS = {
    **{c: 0.01 for c in ("altitudeMsl_ft",) + POSITION},
    **{c: 1e-6 for c in LATLON},
    **{c: 1e-3 for c in VELOCITY},
    **{c: 1e-3 for c in EULER},
    **{c: 1e-4 for c in RATES},
    "speedOfSound_ft_s": 1e-3, "airDensity_slug_ft3": 1e-9, "ambientPressure_lbf_ft2": 1e-3,
    "ambientTemperature_dgR": 1e-3, "mach": 1e-6, "dynamicPressure_lbf_ft2": 1e-3, "trueAirspeed_nmi_h": 1e-3,
    **{c: 1e-4 for c in AERO[:3]},
    **{c: 1e-7 for c in AERO[3:]},
    "localGravity_ft_s2": 1e-6, "altitudeRateWrtMsl_ft_min": 0.06,
}

# Relative floors where the reference sims themselves depart from the standard they implement: their
# static pressure sits 1.0e-5 (sim_04) to 2.0e-5 (sim_06) above US 1976 at their own altitude
# (measured against ambiance, which reproduces the textbook values of CASES.md section 1), so a
# correct US 1976 pressure can lie up to 2e-5 below the band; the margin is at least that fraction.
REL_FLOORS = {"ambientPressure_lbf_ft2": 2e-5}

_SIM02_GRAVITY = "sim_02 gravitation is 0.14 % weak (18 ft high at 30 s), its attitude drifts and V_N(0) = 0.01 ft/s"
_SIM06_TAS = ("sim_06 TAS column is 0.99998789 x its own mach x a in every case (3.2808 ft/m instead of "
              "1/0.3048, inferred); its mach column is consistent")
# Flagged sims per case (CASES.md section 6 and the TAS check above): case -> {sim id: (columns, reason)}.
OUTLIERS = {n: {"06": (("trueAirspeed_nmi_h",), _SIM06_TAS)} for n in range(1, 11)}
OUTLIERS[2]["02"] = (EULER, "sim_02 Euler angles differ by up to 3.7 deg from the other sims (cause not found)")
OUTLIERS[4]["02"] = (COMPARED, _SIM02_GRAVITY)
OUTLIERS[5]["02"] = (COMPARED, _SIM02_GRAVITY)
OUTLIERS[10]["02"] = (("latitude_deg",), "sim_02 writes geocentric, not geodetic, latitude")


def excluded(case, column):
    """Sim ids flagged as outliers for ``column`` in ``case``."""
    return tuple(s for s, (cols, _) in OUTLIERS.get(case, {}).items() if column in cols)


@dataclass(frozen=True)
class ColumnResult:
    """How one output compares with the band of the reference sims.

    Attributes
    ----------
    sims : tuple of str
        Sims whose values make the band.
    max_dev : float
        Largest distance of ours outside the band over the run (0 when always inside), column units.
    t_max_dev_s : float
        Time of ``max_dev``.
    max_excess : float
        Largest distance outside [min - m, max + m] (0 when the check passes).
    margin_at_max : float
        Margin m at the time of the largest deviation-to-margin ratio.
    max_band : float
        Widest band over the run.
    """
    column: str
    sims: tuple
    max_dev: float
    t_max_dev_s: float
    max_excess: float
    margin_at_max: float
    max_band: float

    @property
    def passed(self):
        return self.max_excess == 0.0


def compare_column(ours, ref, column, exclude=(), margin_fraction=MARGIN_FRACTION):
    """Compare our time history of ``column`` (on the reference times) with the sims' band.

    Returns None when no (remaining) sim writes the column.
    """
    ids, vals = ref.stack(column, exclude)
    if not ids:
        return None
    d = vals - ours[None, :]  # reference relative to ours
    if column in WRAPPED:
        d = (d + 180.0) % 360.0 - 180.0
    lo, hi = d.min(axis=0), d.max(axis=0)
    band = hi - lo
    dev = np.maximum(0.0, np.maximum(lo, -hi))  # ours lies at 0: outside when 0 < lo or hi < 0
    floor = np.maximum(FLOORS[column], REL_FLOORS.get(column, 0.0) * np.abs(ours))
    margin = np.maximum(margin_fraction * band, floor)
    excess = np.maximum(0.0, dev - margin)
    k = int(np.argmax(dev))
    km = int(np.argmax(dev / margin))
    return ColumnResult(column, tuple(ids), float(dev[k]) + 0.0, float(ref.time_s[k]), float(excess.max()),
                        float(margin[km]), float(band.max()))


def compare_case(rec, ref, use_outliers=False):
    """Compare a run (rows of ``dynamics.COLUMNS`` at the reference times) with case ``ref``.

    Parameters
    ----------
    rec : ndarray (301, N_COL)
    ref : reference.Reference
    use_outliers : bool
        False: full envelope. True: leave out the sims flagged in ``OUTLIERS``.

    Returns
    -------
    dict
        column -> ColumnResult, for every compared column some sim writes.
    """
    if rec.shape[0] != ref.time_s.size or np.max(np.abs(rec[:, COL["time"]] - ref.time_s)) > 1e-9:
        raise ValueError("run and reference are not on the same time grid")
    out = {}
    for c in COMPARED:
        ex = excluded(ref.number, c) if use_outliers else ()
        res = compare_column(rec[:, COL[c]], ref, c, ex)
        if res is not None:
            out[c] = res
    return out


def to_feet(column, value_deg, re_ft):
    """A latitude or longitude deviation (deg) as a distance on the equator (ft); others unchanged."""
    return value_deg * math.pi / 180.0 * re_ft if column in LATLON else value_deg


def group_summary(results, re_ft):
    """Per group of ``GROUPS``: (largest deviation outside the band, all passed?).

    Position deviations are in ft (lat/lon converted), the others in the columns' units; the
    'air' group is reported as passed/failed only (mixed units), with its deviation as NaN.
    """
    out = {}
    for g, cols in GROUPS.items():
        rs = [results[c] for c in cols if c in results]
        if not rs:
            out[g] = (None, True)
            continue
        dev = float("nan") if g == "air" else max(to_feet(r.column, r.max_dev, re_ft) for r in rs)
        out[g] = (dev, all(r.passed for r in rs))
    return out
