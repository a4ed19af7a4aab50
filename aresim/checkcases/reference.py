"""The NESC reference trajectories: where they live and how to read them.

The trajectories ship with the package (``aresim/data/nesc/reference``, gzip-compressed, with their
source and SHA-256 sums in its README); the environment variable ``ARESIM_NESC_DIR`` points the
comparison at another copy, plain or compressed.
"""
import csv
import gzip
import io
import math
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ENV_VAR = "ARESIM_NESC_DIR"
SHIPPED = Path(__file__).resolve().parents[1] / "data" / "nesc" / "reference"
N_ROWS = 301  # t = 0.0, 0.1, ... 30.0 s


def nesc_dir():
    """Path of the NESC reference folder (it may not exist; see ``available``)."""
    env = os.environ.get(ENV_VAR)
    return Path(env) if env else SHIPPED


def available():
    """(True, path) if the reference folder holds the check-case data, else (False, reason)."""
    d = nesc_dir()
    if not d.is_dir():
        return False, f"NESC reference data not found at {d} (set {ENV_VAR} to the folder holding Atmos_01_*)"
    if not any(d.glob("Atmos_01_*")):
        return False, f"{d} holds no Atmos_01_* folder (set {ENV_VAR} to the NESC check-case folder)"
    return True, d


@dataclass(frozen=True)
class Reference:
    """The reference sims of one case.

    Attributes
    ----------
    time_s : ndarray (301,)
    sims : dict
        sim id ('01', '02', ...) -> {column name: ndarray (301,)}; each sim has its own columns.
    """
    number: int
    folder: Path
    time_s: np.ndarray
    sims: dict

    def providers(self, column, exclude=()):
        """Sim ids that write ``column``, less those in ``exclude``."""
        return [s for s in sorted(self.sims) if column in self.sims[s] and s not in exclude]

    derived: tuple = ()  # (sim id, column, identity) of every value completed by ``complete``

    def stack(self, column, exclude=()):
        """(sim ids, array (n_sims, 301)) of ``column``."""
        ids = self.providers(column, exclude)
        return ids, np.array([self.sims[s][column] for s in ids])


def read_bytes(path):
    """The published bytes of a reference file, whether stored plain or as ``.gz``. A damaged gzip
    stream is a ValueError naming the file."""
    path = Path(path)
    if path.suffix != ".gz":
        return path.read_bytes()
    try:
        return gzip.decompress(path.read_bytes())
    except (EOFError, OSError, zlib.error) as e:
        raise ValueError(f"{path}: not a readable gzip file ({e})") from None


def _read_csv(path):
    try:
        rows = list(csv.reader(io.StringIO(read_bytes(path).decode("ascii"), newline="")))
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not an ASCII CSV file ({e.reason} at byte {e.start})") from None
    if not rows:
        raise ValueError(f"{path}: empty CSV file")
    header = [h.strip() for h in rows[0]]
    data = []
    for line, r in enumerate(rows[1:], start=2):
        if not r:
            continue
        try:
            row = [float(v) for v in r]
        except ValueError as e:
            raise ValueError(f"{path}, line {line}: {e}") from None
        bad = next((i for i, v in enumerate(row) if not math.isfinite(v)), None)
        if bad is not None:  # the published sims hold none: a damaged file, not a simulator failure
            name = header[bad] if bad < len(header) else f"column {bad + 1}"
            raise ValueError(f"{path}, line {line}: {name} is {r[bad].strip()!r}, not a finite number")
        data.append(row)
        if len(r) != len(header):
            raise ValueError(f"{path}, line {line}: {len(r)} values for {len(header)} columns")
    data = np.array(data, dtype=float).reshape(-1, len(header))
    return {name: data[:, i] for i, name in enumerate(header)}


def load_reference(number, root=None):
    """Read every sim of case ``number`` (columns by header name, as the sims differ).

    Raises
    ------
    FileNotFoundError
        If the case folder or its CSVs are missing.
    """
    root = Path(root) if root is not None else nesc_dir()
    folders = sorted(root.glob(f"Atmos_{number:02d}_*"))
    if not folders:
        raise FileNotFoundError(f"no Atmos_{number:02d}_* folder in {root}")
    folder = folders[0]
    sims = {}
    t_ref = np.round(np.arange(N_ROWS) * 0.1, 10)
    for path in sorted(folder.glob(f"Atmos_{number:02d}_sim_*.csv*")):
        if path.suffix not in (".csv", ".gz"):
            continue
        cols = _read_csv(path)
        t = cols["time"]
        # every sim writes t = 0.0 ... 30.0 every 0.1 s (sim_06 ends at 30.00000000001368)
        if t.shape != t_ref.shape or np.max(np.abs(t - t_ref)) > 1e-6:
            raise ValueError(f"{path.name}: times are not 0.0 to 30.0 s every 0.1 s")
        sims[path.name.split(".")[0].rsplit("_", 1)[1]] = cols
    if not sims:
        raise FileNotFoundError(f"no Atmos_{number:02d}_sim_*.csv in {folder}")
    return Reference(number, folder, t_ref, sims)


KT_PER_FT_S = 3600.0 / 6076.115485564304  # 1 nmi = 1852 m exactly

# Exact identities that fill a column a sim does not write from columns it does write, so that a
# column's band is not narrowed just because the sim we agree with left it out (sim_04 writes no
# ECEF position, TAS or altitude rate; sim_01 and sim_03 no ECI position; sim_02 no q-bar).
# Each was checked on the sims that write both sides (tests/test_checkcases.py::test_identities):
IDENTITIES = {
    "gePosition_ft": "ECEF = R3(omega_e t) ECI (sim_06 writes both: 2e-8 ft)",
    "eiPosition_ft": "ECI = R3(-omega_e t) ECEF (sim_06 writes both: 2e-8 ft)",
    "trueAirspeed_nmi_h": "TAS = mach x speed of sound (sim_01, sim_02: 1e-9 relative)",
    "dynamicPressure_lbf_ft2": "q-bar = rho (mach a)^2 / 2 (sim_01, sim_04, sim_06: 4e-8 psf)",
    "altitudeRateWrtMsl_ft_min": "altitude rate = -60 V_D (sim_01, 02, 03, 06: 6e-6 ft/min; sim_01 case 10: 0.03)",
}


def _rotate_z(x, y, angle):
    c, s = np.cos(angle), np.sin(angle)
    return c * x + s * y, -s * x + c * y


def complete(ref, omega_e_rad_s):
    """A copy of ``ref`` with the columns of ``IDENTITIES`` filled in where a sim lacks them.

    Parameters
    ----------
    ref : Reference
    omega_e_rad_s : float
        Earth rotation rate of the case (0 for the non-rotating case 4), for ECEF <-> ECI.
    """
    ang = omega_e_rad_s * ref.time_s
    sims = {}
    derived = []
    for sid, cols in ref.sims.items():
        c = dict(cols)

        def put(name, value, key):
            c[name] = value
            derived.append((sid, name, IDENTITIES[key]))

        if "eiPosition_ft_X" in c and "gePosition_ft_X" not in c:
            gx, gy = _rotate_z(c["eiPosition_ft_X"], c["eiPosition_ft_Y"], ang)
            for ax, v in (("X", gx), ("Y", gy), ("Z", c["eiPosition_ft_Z"])):
                put(f"gePosition_ft_{ax}", v, "gePosition_ft")
        if "gePosition_ft_X" in c and "eiPosition_ft_X" not in c:
            ex, ey = _rotate_z(c["gePosition_ft_X"], c["gePosition_ft_Y"], -ang)
            for ax, v in (("X", ex), ("Y", ey), ("Z", c["gePosition_ft_Z"])):
                put(f"eiPosition_ft_{ax}", v, "eiPosition_ft")
        if "mach" in c:
            tas_ft_s = c["mach"] * c["speedOfSound_ft_s"]
            if "trueAirspeed_nmi_h" not in c:
                put("trueAirspeed_nmi_h", tas_ft_s * KT_PER_FT_S, "trueAirspeed_nmi_h")
            if "dynamicPressure_lbf_ft2" not in c:
                put("dynamicPressure_lbf_ft2", 0.5 * c["airDensity_slug_ft3"] * tas_ft_s ** 2, "dynamicPressure_lbf_ft2")
        if "altitudeRateWrtMsl_ft_min" not in c:
            put("altitudeRateWrtMsl_ft_min", -60.0 * c["feVelocity_ft_s_Z"], "altitudeRateWrtMsl_ft_min")
        sims[sid] = c
    return Reference(ref.number, ref.folder, ref.time_s, sims, tuple(derived))
