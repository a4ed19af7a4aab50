"""Monte Carlo campaign files: the dispersions (each with its distribution), the requirements with
their limits, and the random draws that make run k of a campaign the same flight everywhere.

A campaign is defined by its file and a seed. Run k's dispersion vector is drawn from streams that
depend on (seed, k) only:

    ss = np.random.SeedSequence([seed, k])
    streams = ss.spawn(N_DISP)          # one child per entry of plant.DISP_NAMES, in that order
    d[i] = draw of parameter i from np.random.Generator(np.random.PCG64(streams[i]))

so run k is independent of the batch size, of the chunking, of the host, and of which other
parameters are dispersed (adding a dispersion does not change the draws of the others).
Parameters the file does not disperse keep their ``plant.nominal_dispersion()`` value (scales 1,
offsets 0, sensor noise and bias off).
"""
from __future__ import annotations

import hashlib
import math
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..fields import check_fields, not_regular, read_toml
from ..models.plant import DISP_NAMES, N_DISP, nominal_dispersion

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
MAX_RUNS = 1_000_000  # runs of one campaign: the summary row and dispersions of each are held in memory
REFERENCE_CAMPAIGN = DATA_DIR / "campaign_reference.toml"
DISTRIBUTIONS = ("normal", "uniform", "triangular", "constant", "seed")
SEED_MAX = 2 ** 31 - 1  # noise seeds stay exact in the float dispersion vector

# parameters whose value must stay strictly positive (multiplicative scales) or non-negative
_POSITIVE = {"ca_scale", "cn_scale", "thrust_scale", "burn_rate_scale", "bend_freq_scale", "bend_damp_scale",
             "act_wn_scale", "act_zeta_scale"}
_NON_NEGATIVE = {"wind_scale", "gyro_noise_rad_s", "att_noise_rad"}
# the largest size a dispersed value may reach (an untruncated normal: its mean +- 6 sigma), in d
# units: a campaign may fly into failure (its report counts the runs lost), but beyond these the
# value is no longer a dispersion of a vehicle (a cg off the axis by a third of its length)
_LARGEST = {"ca_scale": 10.0, "cn_scale": 10.0, "cp_shift_ft": 100.0, "thrust_scale": 10.0, "burn_rate_scale": 10.0,
            "cg_y_ft": 100.0, "cg_z_ft": 100.0, "misalign_y_rad": math.radians(45.0), "misalign_z_rad": math.radians(45.0),
            "bend_freq_scale": 10.0, "bend_damp_scale": 100.0, "act_wn_scale": 10.0, "act_zeta_scale": 10.0,
            "wind_scale": 10.0, "wind_dir_offset_rad": 2.0 * math.pi, "gust_extra_ft_s": 500.0,
            "gyro_noise_rad_s": 0.1, "att_noise_rad": 0.1, "gyro_bias_x_rad_s": 0.1, "gyro_bias_y_rad_s": 0.1,
            "gyro_bias_z_rad_s": 0.1}
# keys of each distribution: required, optional
_KEYS = {
    "normal": ({"mean", "sigma"}, {"truncate_sigma"}),
    "uniform": ({"low", "high"}, set()),
    "triangular": ({"low", "mode", "high"}, set()),
    "constant": ({"value"}, set()),
    "seed": (set(), set()),
}
_COMMON = {"dist", "unit", "source"}


class CampaignError(ValueError):
    """A campaign file is unreadable or holds a bad entry; the message names the entry."""


@dataclass(frozen=True)
class Dispersion:
    """One dispersed parameter: ``name`` is an entry of ``plant.DISP_NAMES``; values in the d units
    (``unit = "deg"`` in the file converts degrees to the radians of a *_rad or *_rad_s entry)."""
    name: str
    index: int
    dist: str
    params: tuple  # (key, value) pairs in d units
    source: str = ""

    def p(self, key, default=None):
        return dict(self.params).get(key, default)

    def support(self):
        """(low, high) of the values this dispersion can take."""
        if self.dist == "normal":
            t = self.p("truncate_sigma")
            if t is None:
                return -math.inf, math.inf
            return self.p("mean") - t * self.p("sigma"), self.p("mean") + t * self.p("sigma")
        if self.dist in ("uniform", "triangular"):
            return self.p("low"), self.p("high")
        if self.dist == "constant":
            return self.p("value"), self.p("value")
        return 0.0, float(SEED_MAX)

    def sample(self, rng):
        if self.dist == "normal":
            mean, sigma, t = self.p("mean"), self.p("sigma"), self.p("truncate_sigma")
            z = rng.standard_normal()
            if t is not None:
                tries = 0
                while abs(z) > t:  # truncated normal: redraw outside mean +- t sigma
                    z = rng.standard_normal()
                    tries += 1
                    if tries > 100000:
                        raise CampaignError(f"dispersion '{self.name}': truncation at {t} sigma rejects every draw")
            return mean + sigma * z
        if self.dist == "uniform":
            return rng.uniform(self.p("low"), self.p("high"))
        if self.dist == "triangular":
            lo, mo, hi = self.p("low"), self.p("mode"), self.p("high")
            return lo if lo == hi else rng.triangular(lo, mo, hi)
        if self.dist == "constant":
            return self.p("value")
        return float(rng.integers(0, SEED_MAX))  # seed


@dataclass(frozen=True)
class Requirement:
    """A limit on one summary field: value <= max and/or value >= min."""
    metric: str
    max: float | None
    min: float | None
    source: str = ""

    def excess(self, values):
        """How far each value is past the nearer limit, in the field's units: positive past it (the
        run fails), negative inside (the margin left), +inf for a value that is not a number. With
        both limits, the one the value is closer to or beyond counts."""
        v = np.asarray(values, dtype=float)
        ex = np.full(v.shape, -np.inf)
        if self.max is not None:
            ex = np.maximum(ex, v - self.max)
        if self.min is not None:
            ex = np.maximum(ex, self.min - v)
        return np.where(np.isfinite(v), ex, np.inf)

    def ok(self, values):
        """Whether each value meets the requirement: a number within its limits."""
        return self.excess(values) <= 0.0

    def describe(self):
        parts = []
        if self.min is not None:
            parts.append(f">= {self.min:g}")
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        return f"{self.metric} " + " and ".join(parts)


@dataclass(frozen=True)
class Campaign:
    """A parsed campaign file. Picklable, and self-contained: it carries the text of its vehicle file,
    so a remote worker flies exactly the vehicle the campaign was read with."""
    name: str
    description: str
    path: str
    text: str
    sha256: str
    vehicle_path: str
    vehicle_bytes: bytes = field(repr=False)
    vehicle_sha256: str
    wind: str
    duration_s: float | None
    integration_step_s: float | None
    dispersions: tuple
    requirements: tuple
    pass_fraction: float
    alpha_qbar_min_psf: float
    default_runs: int
    default_seed: int
    percentiles: tuple
    n_worst: int
    scatter: tuple
    controller: str = "paper"  # the flight-controller option flown (vehicle.CONTROLLERS)

    # ---- the vehicle
    def load_vehicle(self):
        """The campaign's vehicle (with the campaign's wind profile), checked against its sha256."""
        from ..vehicle import MAX_SUBSTEPS
        veh = _vehicle(self.vehicle_path, self.vehicle_bytes, self.vehicle_sha256, self.wind, self.controller)
        m_min = float(veh.plant.pm.mass_slug.min())
        lift = veh.raw["mass"]["liftoff_weight_lbf"]["value"] / veh.raw["propulsion"]["peak_vacuum_thrust_lbf"]["value"]
        for disp in self.dispersions:  # an added mass may be negative, but never the whole of the vehicle
            if disp.name == "mass_add_slug" and not disp.support()[0] > -0.5 * m_min:
                raise CampaignError(f"{self.path}: 'dispersions.mass_add_slug' can draw {disp.support()[0]:g} slug, "
                                    f"more than half the vehicle's least mass ({m_min:.0f} slug) taken away")
            if disp.name == "thrust_scale" and not disp.support()[0] > lift:  # below it the vehicle never lifts off
                raise CampaignError(f"{self.path}: 'dispersions.thrust_scale' can draw {disp.support()[0]:g}, below "
                                    f"{lift:.3f} (the liftoff weight over the peak vacuum thrust)")
        if self.integration_step_s is None:
            return veh
        import dataclasses
        n = round(veh.dt_frame_s / self.integration_step_s)
        if n < 1 or n > MAX_SUBSTEPS or abs(n * self.integration_step_s - veh.dt_frame_s) > 1e-12:
            raise CampaignError(f"{self.path}: 'campaign.integration_step_s' must divide the vehicle's "
                                f"{veh.dt_frame_s * 1e3:g} ms frame into 1 to {MAX_SUBSTEPS} steps")
        return dataclasses.replace(veh, n_sub=n)

    # ---- the draws
    def draw(self, seed, k):
        """Dispersion vector of run k: ``plant.nominal_dispersion()`` with the dispersed entries drawn."""
        seed, k = _check_int(seed, "seed"), _check_int(k, "run index")
        d = nominal_dispersion()
        for disp in self.dispersions:
            if disp.dist == "constant":
                d[disp.index] = disp.p("value")
                continue
            # child disp.index of SeedSequence([seed, k]), i.e. SeedSequence([seed, k]).spawn(N_DISP)[disp.index]
            stream = np.random.SeedSequence([seed, k], spawn_key=(disp.index,))
            d[disp.index] = disp.sample(np.random.Generator(np.random.PCG64(stream)))
        return d

    def draws(self, seed, runs):
        """Rows of dispersion vectors for the run indices ``runs`` (an int n means 0 .. n - 1)."""
        idx = np.arange(runs) if np.isscalar(runs) else np.asarray(runs, dtype=np.int64)
        out = np.empty((idx.size, N_DISP))
        for j, k in enumerate(idx):
            out[j] = self.draw(seed, int(k))
        return out

    def metadata(self):
        """Key facts for result files (all strings)."""
        return {"campaign_name": self.name, "campaign_file": Path(self.path).name, "campaign_sha256": self.sha256,
                "vehicle_file": Path(self.vehicle_path).name, "vehicle_sha256": self.vehicle_sha256,
                "wind": self.wind, "controller": self.controller}


_VEHICLE_CACHE = {}


def _vehicle(path, data, sha, wind, controller="paper"):
    key = (sha, wind, controller)
    veh = _VEHICLE_CACHE.get(key)
    if veh is not None:
        return veh
    from .. import vehicle
    p = Path(path)
    if p.is_file() and hashlib.sha256(p.read_bytes()).hexdigest() == sha:
        veh = vehicle.load(p, wind=wind, controller=controller)
    else:  # elsewhere (a cluster worker) or edited since: fly the bytes the campaign was read with
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / p.name
            f.write_bytes(data)
            veh = vehicle.load(f, wind=wind, controller=controller)
    if veh.sha256 != sha:
        raise CampaignError(f"vehicle file {path} changed while loading (sha256 mismatch)")
    _VEHICLE_CACHE[key] = veh
    return veh


def _check_int(v, what):
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or not 0 <= v < 2 ** 63:
        raise CampaignError(f"{what} must be an integer in [0, 2**63), got {v!r}")
    return int(v)


def _num(name, where, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise CampaignError(f"{name}: '{where}' must be a finite number, got {v!r}")
    return float(v)


def _dispersion(fname, name, spec):
    where = f"dispersions.{name}"
    check_fields({name: 0}, DISP_NAMES, f"{fname} [dispersions]", CampaignError)
    if not isinstance(spec, dict):
        raise CampaignError(f"{fname}: '{where}' must be a table with 'dist'")
    dist = spec.get("dist")
    if dist not in DISTRIBUTIONS:
        raise CampaignError(f"{fname}: '{where}.dist' must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    req, opt = _KEYS[dist]
    check_fields(spec, req | opt | _COMMON, f"{fname} [{where}] ({dist})", CampaignError)
    missing = req - spec.keys()
    if missing:
        raise CampaignError(f"{fname}: '{where}' ({dist}) lacks {', '.join(sorted(missing))}")
    unit = spec.get("unit")
    factor = 1.0
    if unit is not None:
        if unit != "deg" or not (name.endswith("_rad") or name.endswith("_rad_s")):
            raise CampaignError(f"{fname}: '{where}.unit' may only be \"deg\", on a *_rad or *_rad_s entry")
        factor = math.pi / 180.0
    params = {}
    for key in sorted(req | (opt & spec.keys())):
        v = _num(fname, f"{where}.{key}", spec[key])
        params[key] = v if key == "truncate_sigma" else v * factor
    if dist == "normal":
        if params["sigma"] < 0:
            raise CampaignError(f"{fname}: '{where}.sigma' must be >= 0")
        if "truncate_sigma" in params and params["truncate_sigma"] < 0.1:  # redrawn outside: 8 % of draws kept at 0.1
            raise CampaignError(f"{fname}: '{where}.truncate_sigma' must be at least 0.1 (a narrower normal is "
                                f"a constant: use dist = \"constant\")")
    if dist in ("uniform", "triangular") and not params["low"] <= params["high"]:
        raise CampaignError(f"{fname}: '{where}' needs low <= high")
    if dist == "triangular" and not params["low"] <= params["mode"] <= params["high"]:
        raise CampaignError(f"{fname}: '{where}' needs low <= mode <= high")
    if name == "noise_seed":
        if dist == "constant":
            v = params["value"]
            if v != int(v) or not 0 <= v <= SEED_MAX:
                raise CampaignError(f"{fname}: '{where}.value' must be an integer in [0, {SEED_MAX}]")
        elif dist != "seed":
            raise CampaignError(f"{fname}: '{where}' must be dist = \"seed\" (a fresh seed per run) or \"constant\"")
    elif dist == "seed":
        raise CampaignError(f"{fname}: '{where}': dist = \"seed\" is for noise_seed only")
    d = Dispersion(name, DISP_NAMES.index(name), dist, tuple(sorted(params.items())), str(spec.get("source", "")))
    lo, hi = d.support()
    if name in _POSITIVE and not lo > 0:
        raise CampaignError(f"{fname}: '{where}' can draw {lo:g}; a scale factor must stay positive "
                            "(truncate the normal or raise the lower bound)")
    if name in _NON_NEGATIVE and not lo >= 0:
        raise CampaignError(f"{fname}: '{where}' can draw {lo:g}; this parameter must stay >= 0")
    if name in _LARGEST:
        if dist == "normal" and "truncate_sigma" not in params:
            lo, hi = params["mean"] - 6.0 * params["sigma"], params["mean"] + 6.0 * params["sigma"]
        big = max(abs(lo), abs(hi))
        if big > _LARGEST[name]:
            raise CampaignError(f"{fname}: '{where}' can reach {big:g} (in {'rad' if name.endswith(('_rad', '_rad_s')) else 'its units'}); "
                                f"beyond {_LARGEST[name]:g} it is no longer a dispersion of a vehicle")
    return d


def load_campaign(path=None):
    """Read and check a campaign file (default: the shipped reference campaign)."""
    from .summary import SIGNED_FIELDS, SUMMARY_FIELDS
    from ..vehicle import DEFAULT_VEHICLE, WIND_PROFILES

    path = Path(path) if path is not None else REFERENCE_CAMPAIGN
    data, raw = read_toml(path, "campaign file", CampaignError)
    fname, text = path.name, raw.decode("utf-8")

    check_fields(data, {"campaign", "dispersions", "requirements", "summary", "report"}, fname, CampaignError)
    if not data:  # an empty file is a mistake, not a campaign of nominal flights
        raise CampaignError(f"{fname}: no [campaign], [dispersions] or [requirements] table: not a campaign file")
    c = data.get("campaign", {})
    if not isinstance(c, dict):
        raise CampaignError(f"{fname}: 'campaign' must be a table")
    check_fields(c, {"name", "description", "vehicle", "wind", "duration_s", "integration_step_s", "pass_fraction",
                     "runs", "seed"}, f"{fname} [campaign]", CampaignError)

    name = c.get("name", path.stem)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}", name):
        raise CampaignError(f"{fname}: 'campaign.name' names the result folder: letters, digits, '.', '_' "
                            f"and '-', at most 64, got {name!r}")

    # vehicle: relative to the campaign file, then to the packaged data directory
    vname = c.get("vehicle")
    if vname is None:
        vpath = DEFAULT_VEHICLE
    else:
        if not isinstance(vname, str) or not vname:
            raise CampaignError(f"{fname}: 'campaign.vehicle' must be a file name")
        vpath = Path(vname)
        if not vpath.is_absolute():
            cand = [path.parent / vpath, DATA_DIR / vpath]
            vpath = next((p for p in cand if p.is_file()), cand[0])
    if not_regular(vpath):
        raise CampaignError(f"{fname}: cannot read vehicle file {vpath}: not a regular file (a device or a pipe)")
    try:
        vbytes = Path(vpath).read_bytes()
    except OSError as e:
        raise CampaignError(f"{fname}: cannot read vehicle file {vpath}: {e.strerror}") from None
    wind = c.get("wind", "none")
    if wind not in WIND_PROFILES:
        raise CampaignError(f"{fname}: 'campaign.wind' must be one of {', '.join(WIND_PROFILES)}, got {wind!r}")
    duration = c.get("duration_s")
    if duration is not None:
        duration = _num(fname, "campaign.duration_s", duration)
        if not 0 < duration <= 600:
            raise CampaignError(f"{fname}: 'campaign.duration_s' must be in (0, 600]")
    step = c.get("integration_step_s")
    if step is not None:
        step = _num(fname, "campaign.integration_step_s", step)
        if not step > 0:
            raise CampaignError(f"{fname}: 'campaign.integration_step_s' must be positive")
    pass_fraction = _num(fname, "campaign.pass_fraction", c.get("pass_fraction", 1.0))
    if not 0 < pass_fraction <= 1:
        raise CampaignError(f"{fname}: 'campaign.pass_fraction' must be in (0, 1]")
    runs = c.get("runs", 1000)
    seed = c.get("seed", 1)
    for key, v in (("runs", runs), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, int) or v < (1 if key == "runs" else 0):
            raise CampaignError(f"{fname}: 'campaign.{key}' must be a {'positive' if key == 'runs' else 'non-negative'} integer")
    if runs > MAX_RUNS:
        raise CampaignError(f"{fname}: 'campaign.runs' must be at most {MAX_RUNS:,} (fly more as several campaigns)")
    if seed >= 2 ** 63:  # as --seed
        raise CampaignError(f"{fname}: 'campaign.seed' must be in [0, 2**63), got {seed}")

    disp = data.get("dispersions", {})
    if not isinstance(disp, dict):
        raise CampaignError(f"{fname}: 'dispersions' must be a table")
    dispersions = tuple(sorted((_dispersion(fname, n, s) for n, s in disp.items()), key=lambda x: x.index))
    if wind != "gust" and any(d.name == "gust_extra_ft_s" for d in dispersions):
        raise CampaignError(f"{fname}: 'dispersions.gust_extra_ft_s' needs campaign.wind = \"gust\" (no gust shape otherwise)")
    if wind == "none" and any(d.name in ("wind_scale", "wind_dir_offset_rad") for d in dispersions):
        raise CampaignError(f"{fname}: wind dispersions need campaign.wind = \"design\" or \"gust\"")

    reqs = []
    rq = data.get("requirements", {})
    if not isinstance(rq, dict):
        raise CampaignError(f"{fname}: 'requirements' must be a table")
    for metric, spec in rq.items():
        where = f"requirements.{metric}"
        check_fields({metric: 0}, SUMMARY_FIELDS, f"{fname} [requirements]", CampaignError)
        if not isinstance(spec, dict) or not ({"max", "min"} & spec.keys()):
            raise CampaignError(f"{fname}: '{where}' must be a table with 'max' and/or 'min'")
        check_fields(spec, {"max", "min", "source"}, f"{fname} [{where}]", CampaignError)
        hi = _num(fname, f"{where}.max", spec["max"]) if "max" in spec else None
        lo = _num(fname, f"{where}.min", spec["min"]) if "min" in spec else None
        if hi is not None and lo is not None and lo > hi:
            raise CampaignError(f"{fname}: '{where}' has min {lo:g} above max {hi:g}: no run could pass")
        if hi is not None and hi < 0 and metric not in SIGNED_FIELDS:
            raise CampaignError(f"{fname}: '{where}.max' is {hi:g}, but {metric} is a magnitude (>= 0): no run could pass")
        reqs.append(Requirement(metric, hi, lo, str(spec.get("source", ""))))

    s = data.get("summary", {})
    if not isinstance(s, dict):
        raise CampaignError(f"{fname}: 'summary' must be a table")
    check_fields(s, {"alpha_qbar_min_psf", "source"}, f"{fname} [summary]", CampaignError)
    alpha_floor = _num(fname, "summary.alpha_qbar_min_psf", s.get("alpha_qbar_min_psf", 0.0))
    if alpha_floor < 0 or s.keys() - {"alpha_qbar_min_psf", "source"}:
        raise CampaignError(f"{fname}: 'summary' takes alpha_qbar_min_psf (>= 0) only")

    r = data.get("report", {})
    if not isinstance(r, dict):
        raise CampaignError(f"{fname}: 'report' must be a table")
    check_fields(r, {"percentiles", "worst", "scatter"}, f"{fname} [report]", CampaignError)
    pct = r.get("percentiles", [0.135, 1.0, 5.0, 50.0, 95.0, 99.0, 99.865])
    if not isinstance(pct, list) or not pct or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                            and 0 <= v <= 100 for v in pct):
        raise CampaignError(f"{fname}: 'report.percentiles' must be a non-empty list of numbers in [0, 100]")
    n_worst = r.get("worst", 5)
    if isinstance(n_worst, bool) or not isinstance(n_worst, int) or n_worst < 1:
        raise CampaignError(f"{fname}: 'report.worst' must be a positive integer")
    scatter = r.get("scatter", [])
    columns = set(SUMMARY_FIELDS) | set(DISP_NAMES)
    if not isinstance(scatter, list) or not all(isinstance(p, list) and len(p) == 2 and all(v in columns for v in p)
                                                for p in scatter):
        raise CampaignError(f"{fname}: 'report.scatter' must be a list of [x, y] pairs of dispersion or summary names")

    return Campaign(
        name=name, description=str(c.get("description", "")), path=str(path),
        text=text, sha256=hashlib.sha256(raw).hexdigest(), vehicle_path=str(vpath), vehicle_bytes=vbytes,
        vehicle_sha256=hashlib.sha256(vbytes).hexdigest(), wind=wind, duration_s=duration,
        integration_step_s=step, dispersions=dispersions, requirements=tuple(reqs), pass_fraction=pass_fraction,
        alpha_qbar_min_psf=alpha_floor, default_runs=runs, default_seed=seed,
        percentiles=tuple(float(v) for v in pct), n_worst=n_worst, scatter=tuple(tuple(p) for p in scatter))
