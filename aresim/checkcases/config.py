"""Read the check-case data files (``aresim/data/nesc/*.toml``) into parameter tuples and a state.

Every number comes from a file entry with a ``source``; this module only converts units and frames
(geodetic position and NED velocity to ECI, Euler angles to the quaternion C^{B/I}).
"""
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..models.atmosphere import build_table
from ..models.earth import EarthParams, ecef_to_eci, ned_to_eci
from ..models.eom import inertia_matrix
from ..models.quat import from_dcm
from ..models.wind import WindParams
from ..fields import read_toml
from ..vehicle import VehicleDataError, DataDoc
from . import layout as lo
from .dynamics import BodyParams, CaseParams
from .frames import dcm_from_euler321, geodetic_to_ecef

DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "nesc"
CASE_NUMBERS = tuple(range(1, 11))
DAMPING_RATES = ("inertial", "earth")


@dataclass(frozen=True)
class CaseSetup:
    """Everything needed to fly one check-case.

    Attributes
    ----------
    number : int
        NESC case number (1-10).
    folder : str
        Name of the reference folder, e.g. ``Atmos_01_DroppedSphere``.
    title : str
        What the case checks.
    params : CaseParams
        Planet, atmosphere, wind and vehicle tuples for ``dynamics.run``.
    x0 : ndarray (13,)
        Initial state (ECI position, velocity, quaternion C^{B/I}, body rates rad/s).
    dt_out_s : float
        Output interval.
    n_sub : int
        RK4 steps per output interval.
    n_out : int
        Number of output intervals (rows - 1).
    """
    number: int
    folder: str
    title: str
    earth_name: str
    vehicle_name: str
    params: CaseParams
    x0: np.ndarray
    dt_out_s: float
    n_sub: int
    n_out: int


def _read(path):
    return DataDoc(read_toml(path, "", VehicleDataError)[0], path.name)


def _bool(doc, path):
    v = doc.entry(path)
    if not isinstance(v, bool):
        raise VehicleDataError(f"{doc.name}: field '{path}' must be true or false, got {v!r}")
    return v


def earth_params(name, data_dir=DATA_DIR):
    """The ``EarthParams`` of the planet model ``name`` in earth.toml."""
    doc = _read(Path(data_dir) / "earth.toml")
    if name not in doc.data:
        raise VehicleDataError(f"earth.toml: no planet model '{name}'")
    n = name + "."
    return EarthParams(doc.num(n + "mu_ft3_s2", True), doc.num(n + "re_ft", True), doc.num(n + "flattening"),
                       doc.num(n + "j2"), doc.num(n + "j3"), doc.num(n + "j4"), doc.num(n + "omega_e_rad_s"),
                       doc.num(n + "theta_g0_rad"))


def body_params(vehicle, drag, damping, damp_earth_rates, data_dir=DATA_DIR):
    """The ``BodyParams`` of ``vehicle`` (sphere.toml / brick.toml) with the case's aero switches."""
    doc = _read(Path(data_dir) / f"{vehicle}.toml")
    ii = doc.arr("mass.inertia_slug_ft2", shape=(6,))
    if np.any(ii[:3] <= 0):
        raise VehicleDataError(f"{doc.name}: principal moments in 'mass.inertia_slug_ft2' must be positive")
    cg = doc.arr("mass.cg_offset_ft", shape=(3,))
    if np.any(cg != 0.0):
        # the force model puts the aero reference point at the cg; the NESC vehicles have it there
        raise VehicleDataError(f"{doc.name}: 'mass.cg_offset_ft' must be zero (moment reference point at the cg)")
    dmp = 1.0 if damping else 0.0
    return BodyParams(doc.num("mass.mass_slug", True), inertia_matrix(*ii), doc.num("aero.s_ref_ft2", True),
                      doc.num("aero.b_ref_ft"), doc.num("aero.c_ref_ft"),
                      doc.num("aero.cd") if drag else 0.0,
                      dmp * doc.num("aero.cl_p_per_rad"), dmp * doc.num("aero.cl_r_per_rad"),
                      dmp * doc.num("aero.cm_q_per_rad"), dmp * doc.num("aero.cn_p_per_rad"),
                      dmp * doc.num("aero.cn_r_per_rad"), bool(damp_earth_rates))


def initial_state(ep, lat_deg, lon_deg, altitude_ft, v_ned_ft_s, euler_321_deg, omega_b_deg_s):
    """Initial state x0 (13,) from the NESC initial conditions.

    Parameters
    ----------
    ep : EarthParams
    lat_deg, lon_deg, altitude_ft : float
        Geodetic position.
    v_ned_ft_s : array (3,)
        Velocity relative to the Earth, local NED.
    euler_321_deg : array (3,)
        Yaw, pitch, roll from local NED to body.
    omega_b_deg_s : array (3,)
        Body rates relative to inertial space.
    """
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    r_eci = ecef_to_eci(ep, geodetic_to_ecef(ep.re_ft, ep.flattening, lat, lon, altitude_ft), 0.0)
    c_in = ned_to_eci(ep, lat, lon, 0.0)  # C^{I/NED}
    v_eci = c_in @ np.asarray(v_ned_ft_s, float) + np.cross([0.0, 0.0, ep.omega_e_rad_s], r_eci)
    yaw, pitch, roll = np.radians(np.asarray(euler_321_deg, float))
    c_bi = dcm_from_euler321(yaw, pitch, roll) @ c_in.T  # C^{B/I} = C^{B/NED} C^{NED/I}
    x0 = np.zeros(lo.N_STATE)
    x0[lo.X_R_ECI_FT] = r_eci
    x0[lo.X_V_ECI_FT_S] = v_eci
    x0[lo.X_Q_BI] = from_dcm(c_bi)
    x0[lo.X_OMEGA_B_RAD_S] = np.radians(np.asarray(omega_b_deg_s, float))
    return x0


@lru_cache(maxsize=1)
def _atmosphere():
    return build_table()  # about 0.1 s; shared by every case


def load_case(number, damping_rates=None, integration_step_s=None, data_dir=DATA_DIR):
    """Set up check-case ``number`` from the data files.

    Parameters
    ----------
    number : int
        1 to 10.
    damping_rates : {"inertial", "earth"}, optional
        Override the case's choice of body rates fed to the rate damping (case 3).
    integration_step_s : float, optional
        Override the RK4 step (must divide the output interval).

    Returns
    -------
    CaseSetup
    """
    if number not in CASE_NUMBERS:
        raise ValueError(f"check-case number must be 1 to 10, got {number}")
    data_dir = Path(data_dir)
    doc = _read(data_dir / "cases.toml")
    c = f"case_{number:02d}."
    earth_name = str(doc.raw(c + "earth"))
    vehicle = str(doc.raw(c + "vehicle"))
    ep = earth_params(earth_name, data_dir)
    rates = damping_rates
    if rates is None:
        rates = doc.entry(c + "damping_rates") if "damping_rates" in doc.data[f"case_{number:02d}"] else "inertial"
    if rates not in DAMPING_RATES:
        raise VehicleDataError(f"cases.toml: '{c}damping_rates' must be one of {', '.join(DAMPING_RATES)}, got {rates!r}")
    body = body_params(vehicle, _bool(doc, c + "drag"), _bool(doc, c + "rate_damping"), rates == "earth", data_dir)
    alt = doc.arr(c + "wind_alt_ft", increasing=True)
    wind = WindParams(alt, doc.arr(c + "wind_north_ft_s", length=alt.size), doc.arr(c + "wind_east_ft_s", length=alt.size),
                      0.0, 0.0, 1.0, 0.0)
    x0 = initial_state(ep, doc.num(c + "latitude_deg"), doc.num(c + "longitude_deg"), doc.num(c + "altitude_ft"),
                       doc.arr(c + "v_ned_ft_s", shape=(3,)), doc.arr(c + "euler_321_deg", shape=(3,)),
                       doc.arr(c + "omega_b_deg_s", shape=(3,)))
    dt_out = doc.num("run.output_interval_s", True)
    h = doc.num("run.integration_step_s", True) if integration_step_s is None else float(integration_step_s)
    n_sub = round(dt_out / h)
    if n_sub < 1 or abs(n_sub * h - dt_out) > 1e-12:
        raise VehicleDataError(f"cases.toml: integration step {h} s must divide the output interval {dt_out} s")
    n_out = round(doc.num("run.duration_s", True) / dt_out)
    return CaseSetup(number, str(doc.raw(c + "folder")), str(doc.raw(c + "title")), earth_name, vehicle,
                     CaseParams(ep, _atmosphere(), wind, body), x0, dt_out, n_sub, n_out)


def fly(setup):
    """Fly a ``CaseSetup``; returns the (n_out + 1, N_COL) array of NESC columns."""
    from .dynamics import run
    return run(setup.params, setup.x0, setup.dt_out_s, setup.n_sub, setup.n_out)
