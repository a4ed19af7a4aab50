"""The vehicle data file: provenance everywhere, and bad data refused with the field named."""
import re
import tomllib

import numpy as np
import pytest

from aresim import vehicle
from aresim.vehicle import DEFAULT_VEHICLE, VehicleDataError

TEXT = DEFAULT_VEHICLE.read_text()


def _entries(node, path=""):
    """Every entry (a table with 'source'); a bare value outside one comes back without a source."""
    if isinstance(node, dict) and ("source" in node or "value" in node):
        yield path, node
    elif isinstance(node, dict):
        for k, v in node.items():
            yield from _entries(v, f"{path}.{k}" if path else k)
    else:
        yield path, {}


def test_every_entry_has_a_source():
    data = tomllib.loads(TEXT)
    n = 0
    for path, node in _entries({k: v for k, v in data.items() if k != "meta"}):
        assert str(node.get("source", "")).strip(), path
        n += 1
    assert n > 60


def _load_modified(tmp_path, old, new):
    assert old in TEXT, old
    p = tmp_path / "bad.toml"
    p.write_text(TEXT.replace(old, new, 1))
    return vehicle.load(p)


@pytest.mark.parametrize("old,new,field", [
    ('j2 = { value = 1.082631e-3, source = "paper, nomenclature" }', "", "earth.j2"),
    ("mach = { value = [0.0, 0.5, 0.8,", "mach = { value = [0.0, 0.9, 0.8,", "aero.mach"),
    ('re_ft = { value = 20925646.0', 're_ft = { value = nan', "earth.re_ft"),
    ("omega_rad_s = { value = [6.0, 6.0, 14.2, 14.2, 27.2, 27.2]", "omega_rad_s = { value = [6.0, 6.0, 14.2]", "flex.omega_rad_s"),
    ("ca = { value = [0.37, 0.35,", "ca = { value = [0.35,", "aero.ca"),
    ('xa_ft = { value = 275.6, source = "paper, nomenclature (aero reference point)" }', "xa_ft = { value = 275.6 }", "aero.xa_ft"),
    ('integration_step_s = { value = 0.01', 'integration_step_s = { value = 0.003', "sim.integration_step_s"),
    # values that would hang a run or divide by zero in the frame loop
    ('integration_step_s = { value = 0.01', 'integration_step_s = { value = 1e-8', "sim.integration_step_s"),
    ('guidance_rate_hz = { value = 10.0', 'guidance_rate_hz = { value = 1000.0', "sim.guidance_rate_hz"),
    ('guidance_rate_hz = { value = 10.0', 'guidance_rate_hz = { value = 7.0', "sim.guidance_rate_hz"),
    ('duration_s = { value = 128.0', 'duration_s = { value = 1e9', "sim.duration_s"),
    ('gimbal_limit_deg = { value = 10.0', 'gimbal_limit_deg = { value = 1e9', "propulsion.gimbal_limit_deg"),
    ('isp_vacuum_s = { value', 'isp_vacum_s = { value', "did you mean 'isp_vacuum_s'?"),
    # the wind tables are checked whichever profile is flown (vehicle.load flies still air here)
    ("speed_ft_s = { value = [0.0, 0.0, 45.0,", "speed_ft_s = { value = [0.0, 45.0,", "winds.design.speed_ft_s"),
    ("alt_ft = { value = [0.0, 1000.0, 10000.0,", "alt_ft = { value = [0.0, 10000.0, 1000.0,", "winds.design.alt_ft"),
    # a filter schedule needs one list of sections per breakpoint, and increasing breakpoints
    ("[controller.filters_pitch]\n", "[controller.filters_pitch]\nt_s = [0.0, 50.0]\n", "controller.filters_pitch"),
    ("[controller.filters_pitch]\n", "[controller.filters_pitch]\nt_s = [50.0, 0.0]\n", "controller.filters_pitch.t_s"),
    ('option = { value = "paper"', 'option = { value = "pid"', "bad.toml: 'controller.option' must be one of"),
    # a zero or mistyped attitude (normalised at load, so only a norm near 1 is a typing slip)
    ("q_bi = { value = [0.3594, -0.6089, -0.3625, 0.6072]", "q_bi = { value = [0.0, 0.0, 0.0, 0.0]",
     "field 'initial.q_bi' must be a unit quaternion, its norm is 0"),
    ("q_bi = { value = [0.3594, -0.6089, -0.3625, 0.6072]", "q_bi = { value = [0.3594, -0.6089, -0.3625, 0.7072]",
     "field 'initial.q_bi' must be a unit quaternion"),
    # a standard deviation is not negative
    ("gyro_noise_rad_s = { value = 2.0e-5", "gyro_noise_rad_s = { value = -2.0e-5",
     "field 'sensors.gyro_noise_rad_s' must be >= 0"),
    # filter sections: a table of its kind's numbers, each finite and positive
    ('{ kind = "lowpass2", w_rad_s = 3.1685, zeta = 0.30001 }', "1",
     "controller.blended.filters_pitch set 0[0]: a filter section is a table with 'kind'"),
    ("zeta = 0.30001 }", "zeta = nan }", "'zeta' of a lowpass2 section must be a finite number, got nan"),
    ("zeta = 0.30001 }", "zeta = -0.9 }", "'zeta' of a lowpass2 section must be positive"),
    ("w_rad_s = 3.1685,", "w_rad_s = true,", "'w_rad_s' of a lowpass2 section must be a finite number, got True"),
    ("w_zero_rad_s = 2.6543,", "w_zero_rad_s = 0.0,",
     "controller.blended.filters_pitch set 0[3]: 'w_zero_rad_s' of a lead section must be positive"),
    ('kind = "lowpass2"', 'kind = "bogus"', "unknown filter kind 'bogus'"),
    ("zeta_den = 1.9663 }", "zeta_den = 1.9663, zeta = 1 }", "a notch section has no field 'zeta'"),
    # values no vehicle or planet has
    ('duration_s = { value = 128.0', 'duration_s = { value = 600.0', "'sim.duration_s' must be in [0.01, 133] s"),
    ("r_eci_ft = { value = [-8.7899e4, -1.8385e7, 9.9605e6]", "r_eci_ft = { value = [1000.0, 0.0, 0.0]",
     "field 'initial.r_eci_ft' is 1000 ft from the centre, inside the Earth"),
    ("r_eci_ft = { value = [-8.7899e4, -1.8385e7, 9.9605e6]", 'r_eci_ft = { value = ["-8.7899e4", -1.8385e7, 9.9605e6]',
     "field 'initial.r_eci_ft' must be an array of numbers"),
    ("flattening = { value = 0.0033528131778969143", "flattening = { value = 1.0", "'earth.flattening' must be in [0, 0.5)"),
    ("liftoff_weight_lbf = { value = 2.0e6", "liftoff_weight_lbf = { value = 9.0e6", "the vehicle would never leave the pad"),
    ('transport_delay_s = { value = 0.01', 'transport_delay_s = { value = 1e7', "'actuator.transport_delay_s' must be in [0, 1] s"),
    ("thrust_fraction = { t_s = [0.0, 1.0,", "thrust_fraction = { t_s = [-5.0, 1.0,", "'propulsion.thrust_fraction.t_s' must lie in [0, 600] s"),
    ('gimbal_station_ft = { value = 264.47', 'gimbal_station_ft = { value = -10.0', "'propulsion.gimbal_station_ft' must be positive"),
    ('t_hold_s = { value = 130.0', 't_hold_s = { value = -130.0', "'guidance.t_hold_s' must be >= 0"),
    ('source = "paper, nomenclature" }', 'source = 5 }', "has no 'source' (provenance)"),
    ("zeta = { value = [0.005, 0.005,", "zeta = { value = [-0.005, 0.005,", "'flex.zeta' must be >= 0"),
    ('[meta]\nname = "Ares-I reference model (AIAA 2008-6620), first-stage ascent"\nversion = 1\n', 'meta = "x"\n',
     "'meta' must be a table"),
    ("kp_pitch = [0.1502", "kp_pitch = [-0.1502", "field 'controller.gains.kp_pitch' must be >= 0"),
    ("ca = { value = [0.37,", "ca = { value = [-0.37,", "'aero.cn_alpha_per_rad' must be positive and 'aero.ca' >= 0"),
    ('xa_ft = { value = 275.6', 'xa_ft = { value = 1e7', "field 'aero.xa_ft' must be in [0, 528.94] ft"),
    ('launch_azimuth_deg = { value = 45.0', 'launch_azimuth_deg = { value = 1e300', "'guidance.launch_azimuth_deg' must be in [-360, 360]"),
    # moments no body has, and a cg outside the vehicle
    ("inertia_liftoff = { value = [1.2634e6, 2.8797e8, 2.8798e8,", "inertia_liftoff = { value = [1.2634e6, 2.8797e8, 1e3,",
     "field 'mass.inertia_liftoff' breaks the triangle inequality"),
    ("inertia_burnout = { value = [0.45e6, 0.95e8, 0.95e8, -0.57e3,", "inertia_burnout = { value = [0.45e6, 0.95e8, 0.95e8, -1e8,",
     "field 'mass.inertia_burnout' is not positive definite"),
    ("cg_burnout_ft = { value = [216.0,", "cg_burnout_ft = { value = [-216.0,", "field 'mass.cg_burnout_ft' puts the cg at"),
    # numbers that read but no vehicle has, and keys in nested tables the format does not know
    ("x_cp_ft = { value = [90.5,", "x_cp_ft = { value = [1e300,", "field 'aero.x_cp_ft' must lie in [-528.94, 528.94] ft"),
    ("launch_longitude_deg = { value = -80.6,", "launch_longitude_deg = { value = 400.0,",
     "field 'earth.launch_longitude_deg' must be in [-180, 360], got 400"),
    ("[flex.psi_scale]\nvalue = 1.0e-3", "[flex.psi_scale]\nvalue = 1e300", "field 'flex.psi_scale' must be in (0, 1]"),
    ("wn_rad_s = { value = 70.0,", "wn_rad_s = { value = 1e9,", "field 'actuator.wn_rad_s' must be at most 250 rad/s"),
    ("value_deg = [0.0, 0.0, 3.5,", "value_deg = [0.0, 0.0, 1e6,", "field 'guidance.tilt.value_deg' must lie in [-180, 180]"),
    ('name = "Ares-I reference', 'name = "Ares\\nI reference', "field 'meta.name' must be one line of printable text"),
    ("[controller.filters_pitch]\n", "[controller.filters_pitch]\nzz = 1\n", "[controller.filters_pitch]: unknown field 'zz'"),
    ("liftoff_weight_lbf = { value = 2.0e6,", 'liftoff_weight_lbf = { value = 2.0e6, unit = "kg",',
     "[mass.liftoff_weight_lbf]: unknown field 'unit'"),
])
def test_bad_data_is_refused_naming_the_field(tmp_path, old, new, field):
    with pytest.raises(VehicleDataError, match=re.escape(field)):
        _load_modified(tmp_path, old, new)


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(VehicleDataError, match="cannot read"):
        vehicle.load(tmp_path / "missing.toml")
    p = tmp_path / "x.toml"
    p.write_text("[earth\n")
    with pytest.raises(VehicleDataError, match="not valid TOML"):
        vehicle.load(p)
    import os
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # read, it would block for ever: every configuration file is read by read_toml
    with pytest.raises(VehicleDataError, match="cannot read vehicle file .*fifo.toml: not a regular file"):
        vehicle.load(fifo)
    from aresim.analysis.campaign import CampaignError, load_campaign
    camp = tmp_path / "camp.toml"
    camp.write_text((vehicle.DEFAULT_VEHICLE.parent / "campaign_reference.toml").read_text()
                    .replace('vehicle = "ares_i.toml"', f'vehicle = "{fifo}"'))
    with pytest.raises(CampaignError, match="cannot read vehicle file .*fifo.toml: not a regular file"):
        load_campaign(camp)


def test_a_gust_rides_on_the_design_profile_only(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(TEXT.replace('base = { value = "design"', 'base = { value = "nosuch"', 1))
    for wind in vehicle.WIND_PROFILES:  # refused whichever profile is flown: the file is checked whole
        with pytest.raises(VehicleDataError, match="field 'winds.gust.base' must be 'design', got 'nosuch'"):
            vehicle.load(p, wind=wind)


def test_unknown_wind_profile():
    with pytest.raises(VehicleDataError, match="wind profile"):
        vehicle.load(wind="hurricane")


def _scheduled(text, axis, second=None):
    """The vehicle text with filters_<axis> turned into a two-set schedule at 0 and 60 s (the data's
    sections, then ``second`` or the same again)."""
    head = f"[controller.filters_{axis}]\n"
    i = text.index(head)
    j = text.index("value = [", i)
    k = text.index("}]", j) + 2
    secs = text[j + len("value = "):k]
    return text[:j] + f"t_s = [0.0, 60.0]\nvalue = [{secs}, {second or secs}]" + text[k:]


def test_filter_schedule_loads_and_is_checked(tmp_path):
    p = tmp_path / "sched.toml"
    one = vehicle.load()
    p.write_text(_scheduled(_scheduled(TEXT, "pitch"), "yaw"))
    veh = vehicle.load(p)
    cp = veh.controller
    assert cp.filter_t_s.tolist() == [0.0, 60.0]
    assert cp.sos_pitch.shape == (2,) + one.controller.sos_pitch.shape[1:]
    assert np.array_equal(cp.sos_pitch[1], one.controller.sos_pitch[0])
    p.write_text(_scheduled(TEXT, "pitch"))  # yaw keeps a fixed filter: the breakpoints differ
    with pytest.raises(VehicleDataError, match="must share their t_s"):
        vehicle.load(p)
    p.write_text(_scheduled(_scheduled(TEXT, "pitch", '[{ kind = "lowpass2", w_rad_s = 20.0, zeta = 0.9 }]'), "yaw"))
    with pytest.raises(VehicleDataError, match="same number of sections"):
        vehicle.load(p)
    p.write_text(_scheduled(_scheduled(TEXT, "pitch", '[{ kind = "lowpass2", w_rad_s = 20.0 }]'), "yaw"))
    with pytest.raises(VehicleDataError, match=re.escape("controller.filters_pitch set 1[0]")):
        vehicle.load(p)


IU_LINE = 'iu_station_ft = { value = 75.0'
SHAPE_LINE = 'mode_shape = { value = "free-free beam"'


@pytest.mark.parametrize("old,new,message", [
    (IU_LINE, 'iu_station_ft = { value = 300.0', "'viewer.iu_station_ft' must be in [0, 264.47) ft"),
    (IU_LINE, 'iu_station_ft = { value = -1.0', "'viewer.iu_station_ft' must be in [0, 264.47) ft"),
    (IU_LINE, 'iu_station_ft = { value = nan', "'viewer.iu_station_ft' is not finite"),
    (IU_LINE, 'iu_station_ft = { value = "top"', "'viewer.iu_station_ft' must be a number"),
    (SHAPE_LINE, 'mode_shape = { value = "cantilever"', "'viewer.mode_shape' must be one of 'free-free beam'"),
    (IU_LINE, 'iu_statoin_ft = { value = 75.0', "did you mean 'iu_station_ft'?"),
])
def test_bad_drawing_values_are_refused_in_one_line_with_status_2(tmp_path, old, new, message):
    """The [viewer] keys (the Rerun drawing's assumptions) are checked like every other field: by the
    loader, and by the command line as one line with exit status 2."""
    import io
    from contextlib import redirect_stderr

    from aresim.cli.main import main
    with pytest.raises(VehicleDataError, match=re.escape(message)):
        _load_modified(tmp_path, old, new)
    err = io.StringIO()
    with redirect_stderr(err):
        code = main(["run", "--vehicle", str(tmp_path / "bad.toml"), "--duration", "0.1",
                     "--out", str(tmp_path / "x.mcap")])
    assert code == 2
    assert err.getvalue().count("\n") == 1 and message in err.getvalue(), err.getvalue()


def test_the_drawing_reads_its_assumptions_from_the_vehicle_file():
    """The instrument unit's station and the mode shape of the bent line come from [viewer] (each
    marked 'assumed' in its source); a file without them draws with the reference vehicle's."""
    from aresim.recording.vehicle_scene import BentShape, free_free_roots, vehicle_drawing, vehicle_flex
    data = tomllib.loads(TEXT)
    for key in ("iu_station_ft", "mode_shape"):
        assert data["viewer"][key]["source"].startswith("assumed: "), key
    assert vehicle_drawing() == {"iu_station_ft": 75.0, "mode_shape": "free-free beam"}
    moved = TEXT.replace(IU_LINE, 'iu_station_ft = { value = 120.0').encode()
    assert vehicle_drawing(moved)["iu_station_ft"] == 120.0
    without = TEXT[:TEXT.index("[viewer]")].encode()
    assert vehicle_drawing(without)["iu_station_ft"] == 75.0
    vehicle.load()  # and the reference file loads with them
    # the IU point lies on the drawn line at its station: x = cg station - 120 ft
    bent = BentShape(*vehicle_flex(), iu_station_ft=vehicle_drawing(moved)["iu_station_ft"])
    assert bent.iu_point([1.0] * 6)[0] == pytest.approx(bent.cg_station_ft - 120.0, abs=1e-4)  # float32 line
    # the beam's roots solve cos x cosh x = 1 (the free-free frequency equation)
    import math
    for x, ref in zip(free_free_roots(), (4.7300408, 7.8532046, 10.9956078)):
        assert x == pytest.approx(ref, abs=1e-7) and abs(math.cos(x) * math.cosh(x) - 1.0) < 1e-9


def test_biquad_section_has_unit_dc_gain_and_its_continuous_response_at_its_poles():
    """A biquad's zeros and poles each have their own frequency and damping, its gain at zero frequency
    is 1 (the gains keep their meaning), a negative numerator damping puts its zeros in the right half
    plane, and the Tustin map pre-warps at the poles' frequency, where the discrete response equals
    the continuous one."""
    dt = 0.01
    sec = {"kind": "biquad", "w_num_rad_s": 6.0, "zeta_num": -0.05, "w_den_rad_s": 11.0, "zeta_den": 0.3}
    b0, b1, b2, a0, a1, a2 = vehicle._tustin_sos(sec, dt, "t")
    assert (b0 + b1 + b2) / (a0 + a1 + a2) == pytest.approx(1.0, rel=1e-12)
    z = np.exp(1j * 11.0 * dt)
    disc = (b0 + b1 / z + b2 / z ** 2) / (a0 + a1 / z + a2 / z ** 2)
    num, den = vehicle.continuous_filter([sec])
    cont = np.polyval(num, 11.0j) / np.polyval(den, 11.0j)
    assert disc == pytest.approx(cont, rel=1e-9)
    assert np.roots([b0, b1, b2]).real.min() > 0 and abs(np.roots([b0, b1, b2])).min() > 1.0  # z outside |z| = 1
    assert abs(np.roots([a0, a1, a2])).max() < 1.0
    with pytest.raises(VehicleDataError, match="'zeta_den' of a biquad section must be positive"):
        vehicle._tustin_sos(dict(sec, zeta_den=-0.3), dt, "t")
    with pytest.raises(VehicleDataError, match="must be below Nyquist"):
        vehicle._tustin_sos(dict(sec, w_num_rad_s=400.0), dt, "t")
