"""NESC atmospheric check-cases 1-10 against the envelope of the reference sims (issue 7).

Pass rule (aresim/checkcases/compare.py, docs/checkcases.md): at every reference time (0-30 s every
0.1 s) each output lies in [min - m, max + m] of the reference sims, m = max(0.1 x band width,
floor). Judged twice per case: against all sims, and without the sims flagged in
``compare.OUTLIERS``. Per-case tolerances that follow from the reference spread (the margin at the
widest point of the band, CASES.md section 5), stated here so that a change shows in review:

    case 1  altitude band 0.002 ft (floors rule: 0.01 ft, 1e-3 ft/s, 1e-3 deg)
    case 2  Euler band 3.7 deg with sim_02, 0.01 deg without (margin 1e-3 deg); rates 0.005 deg/s
    case 3  Euler band 0.65 deg (margin up to 0.065 deg); rates band 0.074 deg/s (damping-rate choice)
    case 4  altitude band 18.1 ft with sim_02, 0.011 ft without (margin 0.01 ft)
    case 5  as case 4 (18.2 ft / 0.011 ft)
    case 6-8 altitude band 0.9 ft (margin 0.09 ft); V_D band 0.14 ft/s
    case 9-10 altitude band 4.3 ft (margin 0.43 ft); position 4.9 ft; pitch 4.3e-4 deg (case 10)

The reference data ship in ``aresim/data/nesc/reference`` (``$ARESIM_NESC_DIR`` overrides it).
"""
import dataclasses
import math

import numpy as np
import pytest

from aresim.checkcases import compare
from aresim.checkcases.config import CASE_NUMBERS, DATA_DIR, fly, load_case
from aresim.checkcases.dynamics import COL, COLUMNS
from aresim.checkcases.frames import dcm_from_euler321, euler321_from_dcm
from aresim.checkcases.reference import available, complete, load_reference, nesc_dir
from aresim.checkcases.validate import evaluate
from aresim.models.atmosphere import atmos
from aresim.models.earth import gravity_eci
from aresim.models.quat import euler123, from_dcm
from aresim.checkcases import layout as cl

RUN_LIMIT_S = 5.0  # issue 7: each case under 5 s (numba compile excluded: validate.timed_fly warms up)


@pytest.fixture(scope="module")
def results():
    """Every case flown once and compared (about 0.1 s a case once compiled)."""
    return {n: evaluate(n) for n in CASE_NUMBERS}


def _failures(res):
    return [f"{c.column}: {c.max_dev:.3g} outside at t = {c.t_max_dev_s:.1f} s, margin {c.margin_at_max:.3g}, "
            f"sims {' '.join(c.sims)}" for c in res.values() if not c.passed]


# ---------------------------------------------------------------------------------------------
# the check-cases themselves

@pytest.mark.parametrize("number", CASE_NUMBERS)
def test_case_inside_full_envelope(results, number):
    r = results[number]
    assert len(r.full) >= 30, "fewer compared columns than the references carry"
    assert _failures(r.full) == []


@pytest.mark.parametrize("number", CASE_NUMBERS)
def test_case_inside_envelope_without_outliers(results, number):
    assert _failures(results[number].core) == []


@pytest.mark.parametrize("number", CASE_NUMBERS)
def test_case_run_time(results, number):
    assert results[number].run_time_s < RUN_LIMIT_S


def test_headline_values_at_30s(results):
    # CASES.md section 3, "check values from the data at t = 30 s" (medians of the sims)
    end = {n: r.rec[-1] for n, r in results.items()}
    assert end[1][COL["altitudeMsl_ft"]] == pytest.approx(15598.904, abs=0.002)
    assert end[1][COL["feVelocity_ft_s_Z"]] == pytest.approx(960.293, abs=0.001)
    assert end[1][COL["feVelocity_ft_s_Y"]] == pytest.approx(2.101, abs=0.001)
    assert end[4][COL["altitudeMsl_ft"]] == pytest.approx(16231.31, abs=0.011)
    assert end[6][COL["altitudeMsl_ft"]] == pytest.approx(16284.45, abs=0.9)
    assert end[9][COL["longitude_deg"]] == pytest.approx(0.061643, abs=1.4e-5)
    assert end[10][COL["latitude_deg"]] == pytest.approx(0.062123, abs=1.4e-5)
    # case 10: Coriolis drift of about 28.7 ft west at 30 s
    assert math.radians(end[10][COL["longitude_deg"]]) * 20925646.33 == pytest.approx(-28.7, abs=0.1)


def test_case3_with_earth_relative_damping_also_inside():
    # the alternative reading of the damping rates (sim_05, sim_06) must also lie in the band
    r = evaluate(3, damping_rates="earth")
    assert _failures(r.full) == []
    assert _failures(r.core) == []
    # and it is a different answer: the final inertial rates tend to the Earth rate in body axes
    p_inertial = evaluate(3).rec[-1, COL["bodyAngularRateWrtEi_deg_s_Pitch"]]
    p_earth = r.rec[-1, COL["bodyAngularRateWrtEi_deg_s_Pitch"]]
    assert abs(p_inertial) < 1e-4 and p_earth == pytest.approx(0.00379, abs=1e-5)


# ---------------------------------------------------------------------------------------------
# the comparison has teeth: a wrong model falls outside

def _modified(number, earth=None, body=None):
    s = load_case(number)
    p = s.params
    if earth:
        p = p._replace(earth=p.earth._replace(**earth))
    if body:
        p = p._replace(body=p.body._replace(**body))
    return dataclasses.replace(s, params=p)


def _fly_compare(setup):
    ref = complete(load_reference(setup.number), setup.params.earth.omega_e_rad_s)
    return compare.compare_case(fly(setup), ref, False)


def test_point_mass_gravity_fails_case1():
    res = _fly_compare(_modified(1, earth={"j2": 0.0}))
    assert res["altitudeMsl_ft"].max_dev == pytest.approx(23.4, abs=0.1)  # J2 matters 23 ft in 30 s
    assert not res["feVelocity_ft_s_Z"].passed


def test_paper_earth_rate_fails_case1():
    # 7.2921e-5 rad/s (the Ares-I paper's rounding) instead of 7.292115e-5: eastward drift too small
    res = _fly_compare(_modified(1, earth={"omega_e_rad_s": 7.2921e-5}))
    assert not res["feVelocity_ft_s_Y"].passed


def test_half_percent_drag_fails_case6():
    res = _fly_compare(_modified(6, body={"cd": 0.1005}))
    assert res["altitudeMsl_ft"].max_dev > 2.0


def test_inertia_error_fails_case2():
    s = load_case(2)
    inertia = s.params.body.inertia_slug_ft2.copy()
    inertia[1, 1] *= 1.001
    res = _fly_compare(_modified(2, body={"inertia_slug_ft2": inertia}))
    assert res["bodyAngularRateWrtEi_deg_s_Roll"].max_dev > 0.1
    assert not res["eulerAngle_deg_Roll"].passed


def test_damping_error_fails_case3():
    res = _fly_compare(_modified(3, body={"cm_q": -1.05}))
    assert res["eulerAngle_deg_Yaw"].max_dev > 0.1


def test_envelope_rule_on_synthetic_data():
    from aresim.checkcases.reference import Reference
    t = np.arange(3) * 0.1
    ref = Reference(1, None, t, {"a": {"eulerAngle_deg_Yaw": np.array([179.9, 179.9, 179.9]),
                                       "altitudeMsl_ft": np.array([100.0, 100.0, 100.0])},
                                 "b": {"eulerAngle_deg_Yaw": np.array([-179.9, -179.9, -179.9]),
                                       "altitudeMsl_ft": np.array([101.0, 101.0, 101.0])}})
    # the yaw band straddles +-180 deg: 180 is inside, 170 is 9.9 deg outside
    assert compare.compare_column(np.full(3, 180.0), ref, "eulerAngle_deg_Yaw").max_dev == 0.0
    r = compare.compare_column(np.full(3, 170.0), ref, "eulerAngle_deg_Yaw")
    assert r.max_dev == pytest.approx(9.9) and not r.passed
    # margin = 0.1 x band (1 ft): 101.09 passes, 101.11 fails, and excluding sim b narrows the band
    assert compare.compare_column(np.full(3, 101.09), ref, "altitudeMsl_ft").passed
    assert not compare.compare_column(np.full(3, 101.11), ref, "altitudeMsl_ft").passed
    assert not compare.compare_column(np.full(3, 100.5), ref, "altitudeMsl_ft", exclude=("b",)).passed


# ---------------------------------------------------------------------------------------------
# inputs, conventions and the reference completion

def test_vehicle_files_match_daveml():
    import tomllib
    from aresim.checkcases.dml import constants
    models = nesc_dir() / "models"
    for vehicle in ("sphere", "brick"):
        doc = tomllib.loads((DATA_DIR / f"{vehicle}.toml").read_text())
        m = {**constants(models / doc["meta"]["inertia_dml"]), **constants(models / doc["meta"]["aero_dml"])}
        assert doc["mass"]["mass_slug"]["value"] == m["XMASS"]
        assert doc["mass"]["inertia_slug_ft2"]["value"] == [m["XIXX"], m["XIYY"], m["XIZZ"], m["XIXY"], m["XIZX"], m["XIYZ"]]
        assert doc["mass"]["cg_offset_ft"]["value"] == [m["DXCG"], m["DYCG"], m["DZCG"]]
        a = doc["aero"]
        assert a["s_ref_ft2"]["value"] == m["SWING"]
        assert a["cd"]["value"] == m["CD"]
        if vehicle == "brick":
            assert (a["b_ref_ft"]["value"], a["c_ref_ft"]["value"]) == (m["BSPAN"], m["CBAR"])
            assert [a[k]["value"] for k in ("cl_p_per_rad", "cl_r_per_rad", "cm_q_per_rad", "cn_p_per_rad", "cn_r_per_rad")] \
                == [m["CLP_DAMPING"], m["CLR_DAMPING"], m["CMQ_DAMPING"], m["CNP_DAMPING"], m["CNR_DAMPING"]]
        else:
            assert all(m[k] == 0.0 for k in ("CL", "CY", "Cl", "Cm", "Cn"))


def test_identities():
    """The identities ``reference.complete`` uses hold on the sims that write both sides."""
    for n in (1, 5, 9, 10):
        ref = load_reference(n)
        t = ref.time_s
        w = load_case(n).params.earth.omega_e_rad_s
        s6 = ref.sims["06"]
        c, s = np.cos(w * t), np.sin(w * t)
        assert np.abs(c * s6["eiPosition_ft_X"] + s * s6["eiPosition_ft_Y"] - s6["gePosition_ft_X"]).max() < 1e-7
        assert np.abs(-s * s6["eiPosition_ft_X"] + c * s6["eiPosition_ft_Y"] - s6["gePosition_ft_Y"]).max() < 1e-7
        for sid in ref.providers("trueAirspeed_nmi_h", exclude=("06",)):
            x = ref.sims[sid]
            tas = x["mach"] * x["speedOfSound_ft_s"] * 3600.0 / 6076.115485564304
            assert np.abs(tas - x["trueAirspeed_nmi_h"]).max() < 1e-6 * max(1.0, x["trueAirspeed_nmi_h"].max())
        for sid in ref.providers("dynamicPressure_lbf_ft2"):
            x = ref.sims[sid]
            q = 0.5 * x["airDensity_slug_ft3"] * (x["mach"] * x["speedOfSound_ft_s"]) ** 2
            assert np.abs(q - x["dynamicPressure_lbf_ft2"]).max() < 1e-6
        for sid in ref.providers("altitudeRateWrtMsl_ft_min"):
            x = ref.sims[sid]
            # sim_01 in case 10: 0.03 ft/min, as its local vertical there is the radial one (CASES.md section 6)
            tol = 0.05 if (n, sid) == (10, "01") else 1e-4
            assert np.abs(x["altitudeRateWrtMsl_ft_min"] + 60.0 * x["feVelocity_ft_s_Z"]).max() < tol
        # sim_06's TAS column is the flagged exception (compare.OUTLIERS): 1.21e-5 low
        x = ref.sims["06"]
        k = slice(1, None)
        ratio = x["trueAirspeed_nmi_h"][k] / (x["mach"][k] * x["speedOfSound_ft_s"][k] * 3600.0 / 6076.115485564304)
        assert ratio == pytest.approx(np.full(ratio.size, 0.99998789), abs=2e-8)
    completed = complete(load_reference(9), 7.292115e-5)
    assert ("04", "gePosition_ft_X") in {(d[0], d[1]) for d in completed.derived}
    assert "gePosition_ft_X" not in load_reference(9).sims["04"]


def test_initial_states_match_cases_md():
    # CASES.md section 3, "equivalent inertial state" (ECI = ECEF at t = 0)
    expect = {1: ((20955646.33, 0, 0), (0, 1528.1098, 0)), 4: ((20932254.53, 0, 0), (0, 0, 0)),
              5: ((20932254.53, 0, 0), (0, 1526.4041, 0)), 9: ((20925646.33, 0, 0), (1000, 2525.9222, 0)),
              10: ((20925646.33, 0, 0), (1000, 1525.9222, 1000))}
    for n, (r, v) in expect.items():
        x0 = load_case(n).x0
        assert x0[cl.X_R_ECI_FT] == pytest.approx(r, abs=0.006)
        assert x0[cl.X_V_ECI_FT_S] == pytest.approx(v, abs=1e-4)
    # case 9 heads east: body x east, body y south, so the Earth rate shows as -omega on q
    rec = fly(load_case(9))
    assert rec[0, COL["eulerAngle_deg_Yaw"]] == pytest.approx(90.0, abs=1e-12)
    assert rec[0, COL["feVelocity_ft_s_Y"]] == pytest.approx(1000.0, abs=1e-9)


def test_shared_atmosphere_and_gravity_check_values():
    """CASES.md section 1 check values, on the shared Ares-I models the check-cases fly."""
    s = load_case(1)
    tab, ep = s.params.atm, s.params.earth
    for h, rho, p, a in ((0.0, 2.376892e-3, 2116.217, 1116.450), (10000.0, 1.755550e-3, 1455.602, 1077.405),
                         (30000.0, 8.906857e-4, 629.668, 994.850)):
        r_, p_, a_ = atmos(tab, h)
        assert r_ == pytest.approx(rho, rel=2e-6) and p_ == pytest.approx(p, rel=2e-6) and a_ == pytest.approx(a, abs=1e-3)
    assert np.linalg.norm(gravity_eci(ep, np.array([ep.re_ft + 30000.0, 0.0, 0.0]))) == pytest.approx(32.1065360, abs=2e-7)
    assert np.linalg.norm(gravity_eci(ep, np.array([ep.re_ft, 0.0, 0.0]))) == pytest.approx(32.1988102, abs=2e-7)
    e4 = load_case(4).params.earth
    assert np.linalg.norm(gravity_eci(e4, np.array([e4.re_ft + 30000.0, 0.0, 0.0]))) == pytest.approx(32.1263121, abs=2e-7)


def test_euler321_round_trip_and_shared_extraction():
    rng = np.random.default_rng(7)
    for _ in range(50):
        yaw, roll = rng.uniform(-math.pi, math.pi, 2)
        pitch = rng.uniform(-1.5, 1.5)
        c = dcm_from_euler321(yaw, pitch, roll)
        assert c @ c.T == pytest.approx(np.eye(3), abs=1e-14)
        assert euler321_from_dcm(c) == pytest.approx([yaw, pitch, roll], abs=1e-12)
        # quat.euler123 (the paper's C1(phi) C2(theta) C3(psi)) is the same matrix: same angles
        assert euler123(from_dcm(c)) == pytest.approx([roll, pitch, yaw], abs=1e-12)


@pytest.mark.parametrize("number", (3, 9))
def test_step_converged(number):
    """Halving the RK4 step changes no compared output by more than 1e-4 of its margin floor."""
    a = fly(load_case(number))
    b = fly(load_case(number, integration_step_s=0.0025))
    worst = max(np.abs(a[:, COL[c]] - b[:, COL[c]]).max() / compare.FLOORS[c] for c in compare.COMPARED)
    assert worst < 1e-4


def test_columns_are_the_nesc_names():
    assert COLUMNS[0] == "time" and len(COLUMNS) == 37 and len(set(COLUMNS)) == 37
    assert set(compare.COMPARED) == set(COLUMNS) - {"time"}


# ---------------------------------------------------------------------------------------------
# command line

def test_cli_rejects_bad_case_number(capsys):
    from aresim.cli.main import main
    for bad in ("0", "11", "x"):
        assert main(["checkcase", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err and "1 to 10" in err
    assert main(["checkcase"]) == 2
    assert main(["checkcase", "3", "--all"]) == 2
    capsys.readouterr()
    assert main(["checkcase", "1", "--damping-rates", "earth"]) == 2  # an option of case 3 alone
    assert "case 1 has none" in capsys.readouterr().err


def test_cli_writes_nesc_csv(tmp_path, capsys):
    from aresim.cli.main import main
    out = tmp_path / "case6.csv"
    rc = main(["checkcase", "6", "--out", str(out)])
    assert rc == 0
    header = out.read_text().splitlines()[0].split(",")
    assert header == list(COLUMNS)
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (301, len(COLUMNS))
    assert data[0, COL["altitudeMsl_ft"]] == pytest.approx(30000.0, abs=1e-6)
    assert data[-1, COL["time"]] == pytest.approx(30.0)
    assert "pass  pass" in capsys.readouterr().out


def test_cli_plots(tmp_path):
    from aresim.cli.main import main
    assert main(["checkcase", "1", "--plots", str(tmp_path), "--out", str(tmp_path / "c1.csv")]) == 0
    for name in ("checkcase_01.png", "checkcase_01_dev.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_shipped_reference_is_the_published_data():
    """Every shipped file, decompressed, has the SHA-256 of its published original."""
    import hashlib
    from aresim.checkcases.reference import SHIPPED, read_bytes
    assert available() == (True, SHIPPED)
    sums = [line.split() for line in (SHIPPED / "SHA256SUMS").read_text().splitlines()]
    assert len(sums) == 48  # 44 trajectories of cases 1-10 and 4 DAVE-ML models
    for digest, name in sums:
        stored = SHIPPED / name if (SHIPPED / name).exists() else SHIPPED / (name + ".gz")
        assert hashlib.sha256(read_bytes(stored)).hexdigest() == digest, name
    assert sum(len(load_reference(n).sims) for n in CASE_NUMBERS) == 44


def test_missing_reference_is_reported(tmp_path, monkeypatch, capsys):
    from aresim.cli.main import main
    monkeypatch.setenv("ARESIM_NESC_DIR", str(tmp_path / "nowhere"))
    ok, why = available()
    assert not ok and "ARESIM_NESC_DIR" in why
    assert main(["checkcase", "1", "--plots", str(tmp_path / "p")]) == 2
    assert main(["checkcase", "--all"]) == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("damage, words", [
    ("cut", "not a readable gzip file"),
    ("garbage", "line 10: could not convert string to float"),
    ("binary", "not an ASCII CSV file"),
    ("nan", "line 10: time is 'nan', not a finite number"),
])
def test_damaged_reference_data_is_one_line_naming_the_file(tmp_path, monkeypatch, capsys, damage, words):
    import gzip
    import shutil

    from aresim.checkcases.reference import SHIPPED
    from aresim.cli.main import main
    root = tmp_path / "ref"
    shutil.copytree(SHIPPED, root)
    f = sorted((root / "Atmos_01_DroppedSphere").glob("*.csv.gz"))[0]
    if damage == "cut":
        f.write_bytes(f.read_bytes()[:100])
    else:
        lines = gzip.decompress(f.read_bytes()).split(b"\n")
        first = lines[9].split(b",")
        lines[9] = {"garbage": b"1.5garbage," + lines[9], "binary": b"\xff\xfe" + lines[9],
                    "nan": b",".join([b"nan"] + first[1:])}[damage]
        f.write_bytes(gzip.compress(b"\n".join(lines)))
    monkeypatch.setenv("ARESIM_NESC_DIR", str(root))
    assert main(["checkcase", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f.name in err and words in err, err
