"""Load and check a vehicle data file, and build the parameter tuples the pure models take.

Every number comes from the file; the only work done here is derivation (mass flow from thrust and
Isp, mass and inertia histories, discrete filters), each step named in a comment.
"""
import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .fields import read_toml, unknown_field
from .models import layout as lo
from .models.atmosphere import build_table
from .models.earth import EarthParams
from .models.plant import ActuatorParams, PlantParams
from .models.vehicle_models import AeroParams, FlexParams, PropMassParams
from .models.wind import WindParams, still_air
from .fsw.controller import ControllerParams
from .fsw.guidance import GuidanceParams

DEFAULT_VEHICLE = Path(__file__).parent / "data" / "ares_i.toml"
G0_FT_S2 = 32.174048556430446
DTAU_S = 0.05
WIND_PROFILES = ("none", "design", "gust")
# the flight-controller options: the paper's structure (eq. 47-49 on the IU sensors) and, beyond the
# paper, the IU and aft-skirt rate gyros blended ([controller.blended], docs/linear.md section 9)
CONTROLLERS = ("paper", "blended")
CONTROLLER_TABLES = {"paper": "controller", "blended": "controller.blended"}


MAX_SUBSTEPS = 1000  # integration steps a frame: more would take hours a flight


class VehicleDataError(ValueError):
    """A vehicle data file is missing a field or holds a bad value; the message names the field."""


def _numbers_only(v):
    if isinstance(v, list):
        return all(_numbers_only(x) for x in v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class DataDoc:
    """A parsed data file whose accessors check each field and name it in every error."""

    def __init__(self, data, name):
        self.data = data
        self.name = name

    def raw(self, path):
        node: Any = self.data
        for part in path.split("."):
            if not isinstance(node, dict) or part not in node:
                raise VehicleDataError(f"{self.name}: missing field '{path}'")
            node = node[part]
        return node

    def entry(self, path, key="value"):
        node = self.raw(path)
        if isinstance(node, dict):
            if not isinstance(node.get("source"), str) or not node["source"].strip():
                raise VehicleDataError(f"{self.name}: field '{path}' has no 'source' (provenance)")
            if key not in node:
                raise VehicleDataError(f"{self.name}: field '{path}' has no '{key}'")
            return node[key]
        raise VehicleDataError(f"{self.name}: field '{path}' must be a table with 'value' and 'source'")

    def num(self, path, positive=False, non_negative=False):
        v = self.entry(path)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise VehicleDataError(f"{self.name}: field '{path}' must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise VehicleDataError(f"{self.name}: field '{path}' is not finite ({v})")
        if positive and v <= 0.0:
            raise VehicleDataError(f"{self.name}: field '{path}' must be positive, got {v}")
        if non_negative and v < 0.0:
            raise VehicleDataError(f"{self.name}: field '{path}' must be >= 0, got {v}")
        return v

    def arr(self, path, shape=None, key="value", increasing=False, length=None):
        v = self.entry(path, key)
        where = path if key == "value" else f"{path}.{key}"
        if not _numbers_only(v):  # numpy would read "1.5" and true as numbers
            raise VehicleDataError(f"{self.name}: field '{where}' must be an array of numbers")
        try:
            a = np.array(v, dtype=float)
        except (TypeError, ValueError):
            raise VehicleDataError(f"{self.name}: field '{where}' must be an array of numbers") from None
        if shape is not None and a.shape != shape:
            raise VehicleDataError(f"{self.name}: field '{where}' must have shape {shape}, got {a.shape}")
        if a.ndim == 0 or a.size == 0:
            raise VehicleDataError(f"{self.name}: field '{where}' must be a non-empty array")
        if not np.all(np.isfinite(a)):
            raise VehicleDataError(f"{self.name}: field '{where}' holds NaN or Inf")
        if length is not None and a.shape[0] != length:
            raise VehicleDataError(f"{self.name}: field '{where}' must have {length} entries (as its breakpoints), got {a.shape[0]}")
        if increasing and (a.ndim != 1 or a.size < 2 or np.any(np.diff(a) <= 0)):
            raise VehicleDataError(f"{self.name}: field '{where}' breakpoints must be strictly increasing")
        return a


def _table(doc, path, n_bp):
    """A coefficient table over given breakpoints; a single value means constant."""
    a = doc.arr(path)
    if a.ndim != 1:
        raise VehicleDataError(f"{doc.name}: field '{path}' must be one-dimensional")
    if a.size == 1:
        return np.full(n_bp, a[0])
    if a.size != n_bp:
        raise VehicleDataError(f"{doc.name}: field '{path}' must have {n_bp} entries (as its breakpoints) or 1, got {a.size}")
    return a


def _filter_sets(doc, name, fname):
    """Breakpoints (s) and section lists of a filter entry: one list of sections (a fixed filter), or
    ``t_s`` with one list of sections per breakpoint (a schedule)."""
    tab = doc.raw(name)
    secs = doc.entry(name)
    if not isinstance(secs, list):
        raise VehicleDataError(f"{fname}: '{name}' must be a list of sections")
    if not (isinstance(tab, dict) and "t_s" in tab):
        return np.array([0.0]), [secs]
    ft = doc.arr(name, key="t_s", increasing=True)
    if len(secs) != ft.size or not all(isinstance(v, list) for v in secs):
        raise VehicleDataError(f"{fname}: '{name}' with t_s must hold one list of sections per breakpoint "
                               f"({ft.size}), got {len(secs)}")
    return ft, secs


# the numbers of each kind of filter section; every one is positive (a damping of zero on the
# denominator would leave an undamped mode in the filter, a negative one an unstable filter), except
# a biquad's numerator damping, whose sign says on which side of the imaginary axis its zeros lie
FILTER_KINDS = {"nmp": ("w_rad_s", "zeta_num", "zeta_den"), "notch": ("w_rad_s", "zeta_num", "zeta_den"),
                "lowpass2": ("w_rad_s", "zeta"), "lead": ("w_rad_s", "w_zero_rad_s", "w_pole_rad_s"),
                "biquad": ("w_num_rad_s", "zeta_num", "w_den_rad_s", "zeta_den")}


def _section_numbers(sec, name):
    """The checked numbers of a filter section (a table with its kind): each finite and positive (a
    notch's or non-minimum-phase section's numerator damping may be zero)."""
    if not isinstance(sec, dict):
        raise VehicleDataError(f"{name}: a filter section is a table with 'kind' and its numbers, got {sec!r}")
    kind = sec.get("kind")
    if kind not in FILTER_KINDS:
        raise VehicleDataError(f"{name}: unknown filter kind {kind!r} ({', '.join(FILTER_KINDS)})")
    out = {}
    for key in FILTER_KINDS[kind]:
        if key not in sec:
            raise VehicleDataError(f"{name}: filter section of kind {kind!r} lacks '{key}'")
        v = sec[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise VehicleDataError(f"{name}: '{key}' of a {kind} section must be a finite number, got {v!r}")
        if kind == "biquad" and key == "zeta_num":
            pass
        elif v < 0 or (v == 0 and key != "zeta_num"):
            raise VehicleDataError(f"{name}: '{key}' of a {kind} section must be "
                                   f"{'>= 0' if key == 'zeta_num' else 'positive'}, got {v!r}")
        out[key] = float(v)
    extra = sorted(set(sec) - set(FILTER_KINDS[kind]) - {"kind", "note"})
    if extra:
        raise VehicleDataError(f"{name}: a {kind} section has no field {extra[0]!r} "
                               f"(it takes {', '.join(FILTER_KINDS[kind])})")
    return kind, out


def section_polynomials(kind, n):
    """(numerator, denominator, pre-warp frequency) of a continuous section: polynomials in s,
    highest power first, each padded to three coefficients; n holds the kind's numbers."""
    if kind == "biquad":
        # unit gain at zero frequency, so that the gains keep their meaning whatever the filter
        wn, wd = n["w_num_rad_s"], n["w_den_rad_s"]
        g = (wd / wn) ** 2
        return [g, g * 2.0 * n["zeta_num"] * wn, g * wn * wn], [1.0, 2.0 * n["zeta_den"] * wd, wd * wd], wd
    w = n["w_rad_s"]
    if kind == "nmp":
        return [1.0, -2.0 * n["zeta_num"] * w, w * w], [1.0, 2.0 * n["zeta_den"] * w, w * w], w
    if kind == "notch":
        return [1.0, 2.0 * n["zeta_num"] * w, w * w], [1.0, 2.0 * n["zeta_den"] * w, w * w], w
    if kind == "lowpass2":
        return [0.0, 0.0, w * w], [1.0, 2.0 * n["zeta"] * w, w * w], w
    # lead: (s/wz + 1)/(s/wp + 1) as a degenerate second-order section
    return [0.0, 1.0 / n["w_zero_rad_s"], 1.0], [0.0, 1.0 / n["w_pole_rad_s"], 1.0], w


def _tustin_sos(sec, dt, name):
    """Continuous second-order section -> discrete (b0 b1 b2 1 a1 a2) by Tustin with pre-warping."""
    kind, n = _section_numbers(sec, name)
    num, den, w = section_polynomials(kind, n)
    for key in ("w_rad_s", "w_num_rad_s", "w_den_rad_s"):
        if key in n and n[key] >= math.pi / dt:
            raise VehicleDataError(f"{name}: filter frequency {key} = {n[key]} rad/s must be below Nyquist "
                                   f"{math.pi / dt:.1f}")
    k = w / math.tan(w * dt / 2.0)  # pre-warp at the section frequency (a biquad's: its poles')
    if num[0] == 0.0 and den[0] == 0.0:
        # first order: map it as such, or the section gets a cancelling pole-zero pair at z = -1
        # (an undamped Nyquist mode in the filter state)
        b = (num[1] * k + num[2], num[2] - num[1] * k, 0.0)
        a = (den[1] * k + den[2], den[2] - den[1] * k, 0.0)
    else:
        b = _bilinear(num, k)
        a = _bilinear(den, k)
    return np.array([b[0] / a[0], b[1] / a[0], b[2] / a[0], 1.0, a[1] / a[0], a[2] / a[0]])


def _bilinear(c, k):
    # c2 s^2 + c1 s + c0 with s = k (1 - z^-1)/(1 + z^-1), times (1 + z^-1)^2
    c2, c1, c0 = c
    return (c2 * k * k + c1 * k + c0, 2.0 * c0 - 2.0 * c2 * k * k, c2 * k * k - c1 * k + c0)


def continuous_filter(sections):
    """Numerator and denominator polynomials (highest power first) of a filter cascade, for analysis."""
    num, den = np.array([1.0]), np.array([1.0])
    for sec in sections:
        n, d, _w = section_polynomials(sec["kind"], sec)
        num, den = np.polymul(num, np.trim_zeros(n, "f")), np.polymul(den, np.trim_zeros(d, "f"))
    return num, den


@dataclass(frozen=True)
class Vehicle:
    """Everything a run needs from the data file."""
    name: str
    path: str
    sha256: str
    plant: PlantParams
    guidance: GuidanceParams
    controller: ControllerParams
    x0: np.ndarray
    dt_frame_s: float
    n_sub: int
    guidance_every: int
    delay_frames: int
    duration_s: float
    filters: dict          # per axis: the continuous sections of each set of the filter schedule
    sensors: dict
    raw: dict
    controller_name: str = "paper"   # which of CONTROLLERS ``controller`` is
    controllers: dict = None         # every option's ControllerParams
    filters_of: dict = None          # every option's ``filters``

    @property
    def data_end_s(self):
        """The last flight time the data tabulate: the thrust table's end and its tail. The model has no
        ground, so a flight much longer would carry the spent stage on into the Earth."""
        pm = self.plant.pm
        return (pm.table.shape[0] - 1) * pm.dtau_s

    @property
    def aft_gyros_fitted(self):
        """Whether the vehicle carries the aft-skirt rate gyros: with a controller that reads them
        (the blended one, beyond the paper); without them their field of sensors/imu is empty."""
        from .fsw.controller import reads_aft_gyros
        return bool(reads_aft_gyros(self.controller))


def _wind(doc, profile, ep_lat_deg=None):
    if profile == "none":
        return still_air()
    if profile not in WIND_PROFILES:
        raise VehicleDataError(f"wind profile must be one of {', '.join(WIND_PROFILES)}, got {profile!r}")
    base = "design"
    alt = doc.arr(f"winds.{base}.alt_ft", increasing=True)
    spd = doc.arr(f"winds.{base}.speed_ft_s", length=alt.size)
    az = math.radians(doc.num(f"winds.{base}.toward_azimuth_deg"))
    cf = doc.num(f"winds.{base}.cross_fraction")
    north = spd * (math.cos(az) + cf * math.cos(az + math.pi / 2))
    east = spd * (math.sin(az) + cf * math.sin(az + math.pi / 2))
    if profile == "gust":
        if doc.entry("winds.gust.base") != base:  # the one profile a gust rides on
            raise VehicleDataError(f"{doc.name}: field 'winds.gust.base' must be {base!r}, "
                                   f"got {doc.entry('winds.gust.base')!r}")
        return WindParams(alt, north, east, doc.num("winds.gust.amp_ft_s"), doc.num("winds.gust.center_ft"),
                          doc.num("winds.gust.half_width_ft", positive=True),
                          math.radians(doc.num("winds.gust.toward_azimuth_deg")))
    return WindParams(alt, north, east, 0.0, 0.0, 1.0, 0.0)


MODE_SHAPES = ("free-free beam",)


def drawing_values(doc):
    """The ``[viewer]`` fields, checked: what the Rerun view draws the bent vehicle with and nothing a
    model reads (``{"iu_station_ft": float, "mode_shape": str}``)."""
    iu = doc.num("viewer.iu_station_ft")
    xg = doc.num("propulsion.gimbal_station_ft", positive=True)
    if not 0.0 <= iu < xg:
        raise VehicleDataError(f"{doc.name}: field 'viewer.iu_station_ft' must be in [0, {xg:g}) ft "
                               f"(from the top, forward of the gimbal), got {iu:g}")
    shape = doc.entry("viewer.mode_shape")
    if shape not in MODE_SHAPES:
        raise VehicleDataError(f"{doc.name}: field 'viewer.mode_shape' must be one of "
                               f"{', '.join(map(repr, MODE_SHAPES))}, got {shape!r}")
    return {"iu_station_ft": iu, "mode_shape": shape}


def sensor_dispersion(veh, seed):
    """The nominal dispersion vector with the [sensors] noise and bias of the vehicle file and the
    noise seed: the instrument unit of ``aresim run --sensor-noise`` and of the node set."""
    from .models import plant
    d = plant.nominal_dispersion()
    s = veh.sensors
    d[plant.D_GYRO_N] = s["gyro_noise_rad_s"]
    d[plant.D_ATT_N] = s["attitude_noise_rad"]
    d[plant.D_BX:plant.D_BZ + 1] = s["gyro_bias_rad_s"]
    d[plant.D_SEED] = seed
    return d


def _reference_layout():
    """The packaged reference vehicle file, parsed: its tables are the fields a vehicle file may have,
    at every depth (``meta`` and the tables of its filter sections, checked by their kind, aside)."""
    if not _LAYOUT:
        _LAYOUT.update(tomllib.loads(DEFAULT_VEHICLE.read_text()))
    return _LAYOUT


_LAYOUT = {}


# fields a vehicle file may add to a table of the reference: a schedule of filter sections
_OPTIONAL = {"filters_pitch": {"t_s"}, "filters_yaw": {"t_s"}}


def _unknown(table, ref, name, dotted):
    """The message for the first key of the table at ``dotted``, or of a table inside it, that the
    reference table ``ref`` does not have, or None."""
    msg = unknown_field(table, set(ref) | _OPTIONAL.get(dotted.rsplit(".", 1)[-1], set()), f"{name} [{dotted}]")
    for key, sub in table.items():
        if msg is not None:
            break
        if isinstance(sub, dict) and isinstance(ref.get(key), dict):
            msg = _unknown(sub, ref[key], name, f"{dotted}.{key}")
    return msg


def _vehicle_name(data, path):
    """``meta.name`` (a string, or a table with its value): a line of printable text, or the file's stem."""
    name = data.get("meta", {}).get("name", path.stem)
    if isinstance(name, dict):
        name = name.get("value", path.stem)
    if not (isinstance(name, str) and name.isprintable() and 0 < len(name) <= 200):
        raise VehicleDataError(f"{path.name}: field 'meta.name' must be one line of printable text, at most 200 "
                               f"characters, got {name!r:.80}")
    return name


def _check_known(data, name):
    layout = _reference_layout()
    msg = unknown_field(data, layout, name)
    for sec, table in data.items():
        if msg is not None:
            break
        if sec != "meta" and isinstance(table, dict) and isinstance(layout.get(sec), dict):
            msg = _unknown(table, layout[sec], name, sec)
    if msg is not None:
        raise VehicleDataError(msg)


def check_duration(veh, duration_s, what="--duration"):
    """VehicleDataError unless a flight of ``duration_s`` is at least one frame and ends within the data
    (``Vehicle.data_end_s``): the one check of every command's flight length."""
    frames = round(duration_s / veh.dt_frame_s)
    if veh.dt_frame_s <= duration_s and abs(frames * veh.dt_frame_s - duration_s) > 1e-9 * max(1.0, duration_s):
        raise VehicleDataError(f"{what} must be a whole number of {veh.dt_frame_s * 1e3:g} ms frames, got {duration_s:g} "
                               f"(the flight would end at {frames * veh.dt_frame_s:g} s)")
    if not veh.dt_frame_s <= duration_s <= veh.data_end_s + 1e-9:
        raise VehicleDataError(f"{what} must be in [{veh.dt_frame_s:g}, {veh.data_end_s:g}] s: at least one frame, "
                               f"and within the vehicle data (the thrust table and its tail; the model has no ground, so the "
                               f"spent stage would fly on into the Earth), "
                               f"got {duration_s:g}")
    return duration_s


def earth_numbers(path=None):
    """The Earth's rate (rad/s), equatorial radius (ft) and flattening of a vehicle file, without
    loading the whole vehicle (for tools that only draw frames, such as the recorder), as a dict."""
    path = Path(path) if path is not None else DEFAULT_VEHICLE
    data, _ = read_toml(path, "vehicle file", VehicleDataError)
    return checked_earth(DataDoc(data, path.name))


def checked_earth(doc):
    """The Earth's rate, radius and flattening, each within what a planet can have (the recorder's
    and the viewer's frames, and the flight, divide by them)."""
    re_ft = doc.num("earth.re_ft", True)
    f = doc.num("earth.flattening", non_negative=True)
    w = doc.num("earth.omega_e_rad_s")
    if not 1e5 <= re_ft <= 1e10:
        raise VehicleDataError(f"{doc.name}: field 'earth.re_ft' must be in [1e5, 1e10] ft, got {re_ft:g}")
    if f >= 0.5:
        raise VehicleDataError(f"{doc.name}: field 'earth.flattening' must be in [0, 0.5), got {f:g}")
    if abs(w) >= 0.01:
        raise VehicleDataError(f"{doc.name}: field 'earth.omega_e_rad_s' must be below 0.01 rad/s in size, got {w:g}")
    return {"omega_e_rad_s": w, "re_ft": re_ft, "flattening": f}


def load(path=None, wind="none", controller=None):
    """Read, check and derive a vehicle. Raises VehicleDataError naming the field on bad data.

    controller: the flight controller option flown (``CONTROLLERS``; default the file's
    ``controller.option``); every option is built and checked, ``with_controller`` switches.
    """
    path = Path(path) if path is not None else DEFAULT_VEHICLE
    data, text = read_toml(path, "vehicle file", VehicleDataError)
    doc = DataDoc(data, path.name)
    _check_known(data, path.name)
    if not isinstance(data.get("meta", {}), dict):
        raise VehicleDataError(f"{path.name}: 'meta' must be a table (name, description), got {data['meta']!r}")
    if "viewer" in data:  # optional: without it the view draws with the reference vehicle's
        drawing_values(doc)

    # Earth; the Greenwich angle at t = 0 puts r(0) at the launch longitude
    r0 = doc.arr("initial.r_eci_ft", shape=(3,))
    lon_deg = doc.num("earth.launch_longitude_deg")
    if not -180.0 <= lon_deg <= 360.0:
        raise VehicleDataError(f"{path.name}: field 'earth.launch_longitude_deg' must be in [-180, 360], got {lon_deg:g}")
    lon0 = math.radians(lon_deg)
    theta_g0 = math.atan2(r0[1], r0[0]) - lon0
    earth = checked_earth(doc)
    if np.linalg.norm(r0) < earth["re_ft"] * (1.0 - earth["flattening"]) - 1e4:
        raise VehicleDataError(f"{path.name}: field 'initial.r_eci_ft' is {np.linalg.norm(r0):.6g} ft from the centre, "
                               f"inside the Earth (polar radius {earth['re_ft'] * (1.0 - earth['flattening']):.6g} ft)")
    for j in ("j2", "j3", "j4"):
        if abs(doc.num(f"earth.{j}")) >= 0.1:
            raise VehicleDataError(f"{path.name}: field 'earth.{j}' must be below 0.1 in size, got {doc.num(f'earth.{j}'):g}")
    ep = EarthParams(doc.num("earth.mu_ft3_s2", True), earth["re_ft"], earth["flattening"],
                     doc.num("earth.j2"), doc.num("earth.j3"), doc.num("earth.j4"), earth["omega_e_rad_s"],
                     theta_g0)

    # aerodynamics
    mach = doc.arr("aero.mach", increasing=True)
    if mach[0] < 0:
        raise VehicleDataError(f"{path.name}: field 'aero.mach' starts below 0, at {mach[0]:g}")
    n = mach.size
    cna = _table(doc, "aero.cn_alpha_per_rad", n)
    xcp = _table(doc, "aero.x_cp_ft", n)
    xa = doc.num("aero.xa_ft")
    span = 2.0 * doc.num("propulsion.gimbal_station_ft", positive=True)
    if not np.all((xcp >= -span) & (xcp <= span)):  # a cp off the body by more than its length: a typo
        raise VehicleDataError(f"{path.name}: field 'aero.x_cp_ft' must lie in [{-span:g}, {span:g}] ft (within twice the "
                               f"gimbal station of the top), got {xcp[np.argmax(np.abs(xcp))]:g}")
    if np.any(cna <= 0) or np.any(_table(doc, "aero.ca", n) < 0):  # lift grows with alpha; drag is not thrust
        raise VehicleDataError(f"{path.name}: 'aero.cn_alpha_per_rad' must be positive and 'aero.ca' >= 0")
    if not 0.0 <= xa <= span:  # the reference point lies on (or near) the vehicle
        raise VehicleDataError(f"{path.name}: field 'aero.xa_ft' must be in [0, {span:g}] ft (twice the gimbal "
                               f"station), got {xa:g}")
    b = doc.num("aero.b_ref_ft", True)
    cmpa = cna * (xa - xcp) / b  # eq. 61 solved for CM_p_alpha
    balt = doc.arr("aero.base_force", key="alt_ft", increasing=True)
    bval = doc.arr("aero.base_force", length=balt.size)
    coeffs = np.column_stack([_table(doc, "aero.ca", n), _table(doc, "aero.cn0", n), cna, -cna,
                              _table(doc, "aero.cm_p0", n), cmpa, -cmpa, _table(doc, "aero.cm_r_beta", n)])
    aero = AeroParams(mach, coeffs, balt, bval, doc.num("aero.s_ref_ft2", True), b, xa)

    # propulsion and mass: mdot = T_vac / (Isp g0); T_vac = mdot Ve + pe Ae at every instant
    t_tab = doc.arr("propulsion.thrust_fraction", key="t_s", increasing=True)
    if t_tab[0] < 0 or t_tab[-1] > 600.0:  # the mass tables are sampled every DTAU_S over it
        raise VehicleDataError(f"{path.name}: field 'propulsion.thrust_fraction.t_s' must lie in [0, 600] s, "
                               f"got {t_tab[0]:g} .. {t_tab[-1]:g}")
    f_tab = doc.arr("propulsion.thrust_fraction", length=t_tab.size)
    if np.any(f_tab < 0) or f_tab.max() <= 0:
        raise VehicleDataError(f"{path.name}: field 'propulsion.thrust_fraction' must be >= 0 with a positive peak")
    tvac_peak = doc.num("propulsion.peak_vacuum_thrust_lbf", True)
    isp = doc.num("propulsion.isp_vacuum_s", True)
    pe_peak = doc.num("propulsion.exit_pressure_peak_psf", non_negative=True)
    ae = doc.num("propulsion.nozzle_exit_area_ft2", True)
    mdot_peak = tvac_peak / (isp * G0_FT_S2)
    ve = (tvac_peak - pe_peak * ae) / mdot_peak
    if ve <= 0:
        raise VehicleDataError(f"{path.name}: 'propulsion.exit_pressure_peak_psf' too large for the vacuum thrust")
    tau = np.arange(0.0, t_tab[-1] + 5.0 + DTAU_S / 2, DTAU_S)
    frac = np.interp(tau, t_tab, f_tab, right=0.0)
    mdot = mdot_peak * frac
    burned = np.concatenate([[0.0], np.cumsum(0.5 * (mdot[1:] + mdot[:-1]) * DTAU_S)])
    m0 = doc.num("mass.liftoff_weight_lbf", True) / G0_FT_S2
    if tvac_peak <= m0 * G0_FT_S2:
        raise VehicleDataError(f"{path.name}: field 'mass.liftoff_weight_lbf' ({m0 * G0_FT_S2:g} lbf) is not below the "
                               f"peak vacuum thrust ({tvac_peak:g} lbf): the vehicle would never leave the pad")
    if burned[-1] >= m0:
        raise VehicleDataError(f"{path.name}: propellant burned ({burned[-1]:.0f} slug) exceeds the liftoff mass")
    fb = burned / burned[-1]
    cg0, cg1 = doc.arr("mass.cg_liftoff_ft", shape=(3,)), doc.arr("mass.cg_burnout_ft", shape=(3,))
    i0, i1 = doc.arr("mass.inertia_liftoff", shape=(6,)), doc.arr("mass.inertia_burnout", shape=(6,))
    if np.any(i0[:3] <= 0) or np.any(i1[:3] <= 0):
        raise VehicleDataError(f"{path.name}: principal moments in 'mass.inertia_*' must be positive")
    for name, i in (("inertia_liftoff", i0), ("inertia_burnout", i1)):
        ixx, iyy, izz = i[:3]
        if ixx + iyy < izz or iyy + izz < ixx or izz + ixx < iyy:  # no body has these moments
            raise VehicleDataError(f"{path.name}: field 'mass.{name}' breaks the triangle inequality of a body's "
                                   f"moments (each at most the sum of the other two): {ixx:g}, {iyy:g}, {izz:g}")
        if np.linalg.eigvalsh(np.array([[ixx, i[3], i[4]], [i[3], iyy, i[5]], [i[4], i[5], izz]])).min() <= 0:
            raise VehicleDataError(f"{path.name}: field 'mass.{name}' is not positive definite (its products of "
                                   f"inertia are too large for its moments)")
    xg = doc.num("propulsion.gimbal_station_ft", positive=True)
    for name, c in (("cg_liftoff_ft", cg0), ("cg_burnout_ft", cg1)):
        if not 0.0 < c[0] < xg:  # the structure frame runs aft from the nose; the engine is at the tail
            raise VehicleDataError(f"{path.name}: field 'mass.{name}' puts the cg at station {c[0]:g} ft, outside "
                                   f"the vehicle (0 to the gimbal at {xg:g} ft)")
    cg = cg0[None, :] + fb[:, None] * (cg1 - cg0)[None, :]
    inertia = i0[None, :] + fb[:, None] * (i1 - i0)[None, :]
    gimbal_limit = doc.num("propulsion.gimbal_limit_deg", True)
    if gimbal_limit > 45.0:
        raise VehicleDataError(f"{path.name}: field 'propulsion.gimbal_limit_deg' must be in (0, 45] deg, got {gimbal_limit:g}")
    table = np.column_stack([mdot, pe_peak * frac, m0 - burned, cg, inertia])
    pm = PropMassParams(DTAU_S, table, ve, ae,
                        doc.num("propulsion.gimbal_station_ft"), math.radians(gimbal_limit),
                        doc.num("propulsion.rcs_torque_max_ftlbf", True))

    # flexible modes
    om = doc.arr("flex.omega_rad_s", shape=(6,))
    if np.any(om <= 0):
        raise VehicleDataError(f"{path.name}: field 'flex.omega_rad_s' must be positive")
    psi_scale = doc.num("flex.psi_scale", True)
    if psi_scale > 1.0:  # a unit factor on slopes in rad/ft (the paper's table is x 1e-3)
        raise VehicleDataError(f"{path.name}: field 'flex.psi_scale' must be in (0, 1], got {psi_scale:g}")
    aft = doc.num("flex.aft_station_ft")
    if not 0.0 <= aft <= pm.xg_ft:
        raise VehicleDataError(f"{path.name}: field 'flex.aft_station_ft' must be in [0, {pm.xg_ft:g}] ft "
                               f"(from the top, not aft of the gimbal), got {aft:g}")
    zeta = doc.arr("flex.zeta", shape=(6,))
    if np.any(zeta < 0):
        raise VehicleDataError(f"{path.name}: field 'flex.zeta' must be >= 0 (a negative damping is a mode that grows)")
    flex = FlexParams(om, zeta, doc.arr("flex.phi", shape=(3, 6)),
                      doc.arr("flex.psi", shape=(3, 6)) * psi_scale, doc.arr("flex.psi_aft", shape=(3, 6)) * psi_scale)

    act = ActuatorParams(doc.num("actuator.wn_rad_s", True), doc.num("actuator.zeta", True),
                         math.radians(doc.num("actuator.rate_limit_deg_s", True)))
    if wind not in WIND_PROFILES:
        raise VehicleDataError(f"wind profile must be one of {', '.join(WIND_PROFILES)}, got {wind!r}")
    _wind(doc, "gust")  # every profile's tables checked, whichever is flown (the gust rides on the design wind)
    plant = PlantParams(ep, build_table(), _wind(doc, wind), aero, pm, flex, act)

    # guidance: launch frame frozen at t = 0, vertical = body x of the liftoff attitude
    q0 = doc.arr("initial.q_bi", shape=(4,))
    if not abs(np.linalg.norm(q0) - 1.0) <= 1e-3:  # normalised below (the paper prints four digits)
        raise VehicleDataError(f"{doc.name}: field 'initial.q_bi' must be a unit quaternion, its norm is "
                               f"{np.linalg.norm(q0):.6g}")
    q0 = q0 / np.linalg.norm(q0)
    from .models.quat import dcm
    up = dcm(q0)[0].copy()
    east = np.cross([0.0, 0.0, 1.0], up)
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    az_deg = doc.num("guidance.launch_azimuth_deg")
    if not -360.0 <= az_deg <= 360.0:
        raise VehicleDataError(f"{path.name}: field 'guidance.launch_azimuth_deg' must be in [-360, 360], got {az_deg:g}")
    az = math.radians(az_deg)
    downrange = math.cos(az) * north + math.sin(az) * east
    tt = doc.arr("guidance.tilt", key="t_s", increasing=True)
    tilt_deg = doc.arr("guidance.tilt", key="value_deg", length=tt.size)
    if not np.all(np.abs(tilt_deg) <= 180.0):
        raise VehicleDataError(f"{path.name}: field 'guidance.tilt.value_deg' must lie in [-180, 180] deg, "
                               f"got {tilt_deg[np.argmax(np.abs(tilt_deg))]:g}")
    tilt = np.radians(tilt_deg)
    gp = GuidanceParams(q0, up, downrange, doc.num("guidance.t_roll_start_s", non_negative=True),
                        doc.num("guidance.t_roll_end_s"), tt, tilt, doc.num("guidance.t_hold_s", non_negative=True))
    if not gp.t_roll_start_s < gp.t_roll_end_s <= 600.0:
        raise VehicleDataError(f"{path.name}: 'guidance.t_roll_start_s' must precede 't_roll_end_s', within 600 s")

    # controller
    rate = doc.num("controller.rate_hz", True)
    frame = doc.num("sim.frame_rate_hz", True)
    if rate != frame:
        raise VehicleDataError(f"{path.name}: 'controller.rate_hz' must equal 'sim.frame_rate_hz' (one control cycle a frame)")
    dt = 1.0 / frame
    int_limit = doc.num("controller.integral_limit_rad_s", True)
    controllers, filters = {}, {}
    for option in CONTROLLERS:
        controllers[option], filters[option] = _controller(doc, CONTROLLER_TABLES[option], dt, int_limit, pm,
                                                           path.name, option != "paper")
    where = "controller option"
    if controller is None:
        controller, where = doc.entry("controller.option"), f"{path.name}: 'controller.option'"
    if controller not in CONTROLLERS:
        raise VehicleDataError(f"{where} must be one of {', '.join(CONTROLLERS)}, got {controller!r}")

    # initial state: on the rotating Earth, v(0) = omega_e x r(0) (eq. 5)
    x0 = np.zeros(lo.N_STATE)
    x0[lo.X_R_ECI_FT] = r0
    x0[lo.X_V_ECI_FT_S] = np.cross([0.0, 0.0, ep.omega_e_rad_s], r0)
    x0[lo.X_Q_BI] = q0
    x0[lo.X_OMEGA_B_RAD_S] = doc.arr("initial.omega_b_rad_s", shape=(3,))

    sensors = {"gyro_noise_rad_s": doc.num("sensors.gyro_noise_rad_s", non_negative=True),  # standard deviations
               "attitude_noise_rad": doc.num("sensors.attitude_noise_rad", non_negative=True),
               "gyro_bias_rad_s": doc.arr("sensors.gyro_bias_rad_s", shape=(3,))}
    if not 1.0 <= frame <= 1000.0:
        raise VehicleDataError(f"{path.name}: 'sim.frame_rate_hz' must be in [1, 1000] Hz, got {frame:g}")
    h = doc.num("sim.integration_step_s", True)
    n_sub = round(dt / h)
    if n_sub < 1 or abs(n_sub * h - dt) > 1e-12:
        raise VehicleDataError(f"{path.name}: 'sim.integration_step_s' must divide the frame ({dt} s)")
    if n_sub > MAX_SUBSTEPS:
        raise VehicleDataError(f"{path.name}: 'sim.integration_step_s' {h:g} s makes {n_sub} steps a frame "
                               f"(at most {MAX_SUBSTEPS})")
    if act.wn_rad_s * h > 2.5:  # RK4 follows a mode only while |lambda h| stays inside its stability region
        raise VehicleDataError(f"{path.name}: field 'actuator.wn_rad_s' must be at most {2.5 / h:.0f} rad/s at the "
                               f"{h:g} s integration step, got {act.wn_rad_s:g}")
    g_rate = doc.num("sim.guidance_rate_hz", True)
    g_every = round(frame / g_rate)
    if g_every < 1 or abs(g_every * g_rate - frame) > 1e-9 * frame:
        raise VehicleDataError(f"{path.name}: 'sim.guidance_rate_hz' must divide the frame rate ({frame:g} Hz) "
                               f"a whole number of times, got {g_rate:g}")
    if not 0.0 < doc.num("sim.duration_s", True) <= 600.0:
        raise VehicleDataError(f"{path.name}: 'sim.duration_s' must be in (0, 600] s")
    delay = doc.num("actuator.transport_delay_s")
    n_delay = round(delay / dt)
    if not 0 <= delay <= 1.0:
        raise VehicleDataError(f"{path.name}: 'actuator.transport_delay_s' must be in [0, 1] s, got {delay:g}")
    if abs(n_delay * dt - delay) > 1e-9:
        raise VehicleDataError(f"{path.name}: 'actuator.transport_delay_s' must be a whole number of frames ({dt} s)")
    veh = Vehicle(_vehicle_name(data, path),
                   str(path), hashlib.sha256(text).hexdigest(), plant, gp, controllers[controller], x0, dt, n_sub,
                   g_every, n_delay, doc.num("sim.duration_s", True), filters[controller], sensors, data, controller,
                   controllers, filters)
    check_duration(veh, veh.duration_s, f"{path.name}: 'sim.duration_s'")
    return veh


def with_controller(veh, option):
    """The vehicle flying controller ``option`` (one of ``CONTROLLERS``) instead of its own."""
    import dataclasses
    if option not in CONTROLLERS:
        raise VehicleDataError(f"controller option must be one of {', '.join(CONTROLLERS)}, got {option!r}")
    return dataclasses.replace(veh, controller=veh.controllers[option], filters=veh.filters_of[option],
                               controller_name=option)


def _controller(doc, prefix, dt, int_limit, pm, fname, blended):
    """ControllerParams and the continuous filter sets of the controller tables under ``prefix``."""
    gt = doc.arr(f"{prefix}.gains", key="t_s", increasing=True)

    def g(key):  # a negative gain turns the loop's feedback into positive feedback
        a = doc.arr(f"{prefix}.gains", key=key, length=gt.size)
        if np.any(a < 0):
            raise VehicleDataError(f"{fname}: field '{prefix}.gains.{key}' must be >= 0, got {a.min():g}")
        return a
    z = np.zeros(gt.size)
    kp = np.stack([g("kp_roll"), g("kp_pitch"), g("kp_yaw")], axis=1)
    ki = np.stack([z, g("ki_pitch"), z], axis=1)
    kd = np.stack([g("kd_roll"), g("kd_pitch"), g("kd_yaw")], axis=1)
    filters = {}
    sos = {}
    sched = {}
    for axis in ("pitch", "yaw"):
        name = f"{prefix}.filters_{axis}"
        ft, sets = _filter_sets(doc, name, fname)
        filters[axis] = sets
        sched[axis] = ft
        tabs = []
        for k, secs in enumerate(sets):
            where = f"{fname}: {name}" + (f" set {k}" if ft.size > 1 else "")
            rows = [_tustin_sos(s, dt, f"{where}[{i}]") for i, s in enumerate(secs)]
            tabs.append(np.array(rows) if rows else np.array([[1.0, 0, 0, 1.0, 0, 0]]))
        if len({t.shape for t in tabs}) != 1:
            raise VehicleDataError(f"{fname}: every set of '{name}' must have the same number of sections")
        sos[axis] = np.stack(tabs)
    if not np.array_equal(sched["pitch"], sched["yaw"]):
        raise VehicleDataError(f"{fname}: '{prefix}.filters_pitch' and 'filters_yaw' must share their t_s")
    w_rate, w_att, leak = np.zeros((gt.size, 3)), np.zeros((gt.size, 3)), 1.0
    diff = np.array([[[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]]])  # a pass-through section
    if blended:
        # scheduled with the gains: the gains set how far a mode's residue in the blend lifts the loop
        w_rate = np.stack([z, g("blend_rate_pitch"), g("blend_rate_yaw")], axis=1)
        w_att = np.stack([z, g("blend_att_pitch"), g("blend_att_yaw")], axis=1)
        tau = doc.num(f"{prefix}.slope_leak_tau_s", True)
        leak = math.exp(-dt / tau)
        secs = doc.entry(f"{prefix}.filter_difference")
        if not isinstance(secs, list):
            raise VehicleDataError(f"{fname}: '{prefix}.filter_difference' must be a list of sections")
        filters["difference"] = secs
        if secs:
            diff = np.array([[_tustin_sos(sec, dt, f"{fname}: {prefix}.filter_difference[{i}]")
                              for i, sec in enumerate(secs)]])
    cp = ControllerParams(dt, gt, kp, ki, kd, sched["pitch"], sos["pitch"], sos["yaw"], int_limit, pm.delta_max_rad,
                          pm.rcs_max_ftlbf, w_rate, w_att, leak, diff)
    return cp, filters
