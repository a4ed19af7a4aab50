"""Monte Carlo campaigns (issue 8): reproducible draws, batch run k == single run k bit for bit,
result files, CLI. Short flights and few runs keep this fast; the 1,000-run speed is in
bench/bench_montecarlo.py and the Dask path in test_montecarlo_dask.py."""
import io
import json
import math
import os
import shutil

import numpy as np
import pytest

from aresim.analysis import montecarlo as mc
from aresim.analysis.campaign import REFERENCE_CAMPAIGN, CampaignError, load_campaign
from aresim.analysis.summary import SUMMARY_FIELDS
from aresim.flight import simulate
from aresim.models.plant import DISP_NAMES, N_DISP, nominal_dispersion
from aresim.models import layout as lo

T_S = 4.0  # seconds of flight in these tests


@pytest.fixture(scope="module")
def camp():
    return load_campaign()


@pytest.fixture(scope="module")
def batch(camp):
    # runs 0..4 flown as batches of two on two threads
    return mc.run_campaign(camp, runs=5, seed=11, duration_s=T_S, threads=2, chunk=2, progress=False)


def _same(a, b):
    """Equal dicts, float fields bit for bit (NaN equal to NaN, and to JSON's null for it)."""
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        x = math.nan if x is None and isinstance(y, float) else x
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), k
        else:
            assert x == y and type(x) is type(y), (k, x, y)


def _write_campaign(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ---------------------------------------------------------------------------------- draws

def test_reference_campaign_disperses_every_group(camp):
    names = {d.name for d in camp.dispersions}
    for group in (("ca_scale", "cn_scale", "cp_shift_ft"), ("thrust_scale", "burn_rate_scale"), ("mass_add_slug",),
                  ("cg_y_ft", "cg_z_ft"), ("misalign_y_rad", "misalign_z_rad"), ("bend_freq_scale", "bend_damp_scale"),
                  ("act_wn_scale", "act_zeta_scale"), ("gyro_noise_rad_s", "att_noise_rad", "gyro_bias_x_rad_s"),
                  ("wind_scale", "wind_dir_offset_rad", "gust_extra_ft_s"), ("noise_seed",)):
        assert set(group) <= names, group
    reqs = {r.metric: r for r in camp.requirements}
    assert reqs["qbar_max_psf"].max == 750.0
    assert {"gimbal_max_deg", "att_err_max_deg", "alpha_max_deg"} <= reqs.keys()
    assert camp.wind == "gust"


def test_run_k_independent_of_batch(camp):
    many = camp.draws(5, 12)
    assert many.shape == (12, N_DISP)
    for k in (0, 7, 11):
        assert np.array_equal(camp.draw(5, k), many[k])
    assert np.array_equal(camp.draws(5, [11, 7]), many[[11, 7]])
    assert not np.array_equal(camp.draw(5, 0), camp.draw(6, 0))
    assert not np.array_equal(many[0], many[1])
    # the documented recipe reproduces a draw outside the package
    k, i = 7, DISP_NAMES.index("thrust_scale")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([5, k]).spawn(N_DISP)[i]))
    disp = next(d for d in camp.dispersions if d.name == "thrust_scale")
    mean, sigma = disp.p("mean"), disp.p("sigma")
    z = rng.standard_normal()
    while abs(z) > disp.p("truncate_sigma"):
        z = rng.standard_normal()
    assert many[k, i] == mean + sigma * z


def test_undispersed_entries_stay_nominal(tmp_path):
    c = load_campaign(_write_campaign(tmp_path, '[dispersions]\nca_scale = { dist = "uniform", low = 0.9, high = 1.1 }\n'))
    d = c.draw(1, 3)
    nom = nominal_dispersion()
    i = DISP_NAMES.index("ca_scale")
    assert 0.9 <= d[i] <= 1.1 and d[i] != nom[i]
    assert np.array_equal(np.delete(d, i), np.delete(nom, i))


def test_adding_a_dispersion_leaves_the_others(tmp_path):
    one = '[dispersions]\nca_scale = { dist = "normal", mean = 1.0, sigma = 0.05, truncate_sigma = 3.0 }\n'
    two = one + 'cg_y_ft = { dist = "uniform", low = -0.2, high = 0.2 }\n'
    a = load_campaign(_write_campaign(tmp_path, one, "a.toml")).draws(3, 6)
    b = load_campaign(_write_campaign(tmp_path, two, "b.toml")).draws(3, 6)
    i, j = DISP_NAMES.index("ca_scale"), DISP_NAMES.index("cg_y_ft")
    assert np.array_equal(a[:, i], b[:, i])
    assert not np.array_equal(a[:, j], b[:, j])


def test_distributions_and_units(tmp_path):
    text = """[campaign]
wind = "gust"
[dispersions]
ca_scale = { dist = "normal", mean = 1.0, sigma = 0.1, truncate_sigma = 1.0 }
cn_scale = { dist = "triangular", low = 0.8, mode = 1.0, high = 1.3 }
misalign_y_rad = { dist = "uniform", low = -0.5, high = 0.5, unit = "deg" }
misalign_z_rad = { dist = "constant", value = 0.25, unit = "deg" }
gust_extra_ft_s = { dist = "uniform", low = -30.0, high = 15.0 }
noise_seed = { dist = "seed" }
"""
    c = load_campaign(_write_campaign(tmp_path, text))
    d = c.draws(2, 400)
    col = {n: d[:, DISP_NAMES.index(n)] for n in DISP_NAMES}
    assert col["ca_scale"].min() >= 0.9 and col["ca_scale"].max() <= 1.1
    assert abs(col["ca_scale"].mean() - 1.0) < 0.01
    assert col["cn_scale"].min() >= 0.8 and col["cn_scale"].max() <= 1.3
    assert np.all(np.abs(col["misalign_y_rad"]) <= math.radians(0.5))
    assert np.all(col["misalign_z_rad"] == math.radians(0.25))
    seeds = col["noise_seed"]
    assert np.all(seeds == np.floor(seeds)) and len(set(seeds)) == seeds.size


@pytest.mark.parametrize("body, words", [
    ('[dispersions]\nca_scal = { dist = "normal", mean = 1.0, sigma = 0.1 }\n', ["unknown field 'ca_scal'", "did you mean 'ca_scale'?"]),
    ('[dispersions]\nca_scale = { dist = "gauss", mean = 1.0, sigma = 0.1 }\n', ["dispersions.ca_scale.dist"]),
    ('[dispersions]\nca_scale = { dist = "normal", mean = 1.0 }\n', ["dispersions.ca_scale", "sigma"]),
    ('[dispersions]\nca_scale = { dist = "normal", mean = 1.0, sigma = 0.1 }\n', ["ca_scale", "positive"]),
    ('[dispersions]\ncg_y_ft = { dist = "uniform", low = 1.0, high = 0.0 }\n', ["cg_y_ft", "low <= high"]),
    ('[dispersions]\ncg_y_ft = { dist = "uniform", low = 0.0, high = 1.0, unit = "deg" }\n', ["cg_y_ft.unit"]),
    ('[campaign]\nwind = "design"\n[dispersions]\ngust_extra_ft_s = { dist = "uniform", low = 0.0, high = 1.0 }\n',
     ["gust_extra_ft_s", "gust"]),
    ('[requirements]\nqbar_peak = { max = 700.0 }\n', ["[requirements]: unknown field 'qbar_peak'"]),
    ('[dispersions]\nca_scale = { dist = "normal", mean = 1.0, sigma = 0.1, truncate_sigma = 1e-300 }\n',
     ["'dispersions.ca_scale.truncate_sigma' must be at least 0.1"]),
    ('[campaign]\nseed = 18446744073709551616\n', ["'campaign.seed' must be in [0, 2**63)"]),
    ('[dispersions]\ncg_y_ft = { dist = "normal", mean = 1000.0, sigma = 0.1, truncate_sigma = 3.0 }\n',
     ["'dispersions.cg_y_ft' can reach 1000.3", "beyond 100 it is no longer a dispersion of a vehicle"]),
    ('[dispersions]\nmisalign_y_rad = { dist = "normal", mean = 90.0, sigma = 0.1, unit = "deg" }\n',
     ["'dispersions.misalign_y_rad' can reach 1.58"]),
    ('[campaign]\nrun = 5\n', ["[campaign]: unknown field 'run' (did you mean 'runs'?)"]),
    ('[dispersions]\nca_scale = { dist = "normal", mean = 1.0, sigam = 0.1 }\n', ["did you mean 'sigma'?"]),
    ('[requirements]\nqbar_max_psf = { limit = 700.0 }\n', ["requirements.qbar_max_psf"]),
    ('[campaign]\nvehicle = "nope.toml"\n', ["nope.toml"]),
    ('[campaign\n', ["not valid TOML"]),
    ('# nothing\n', ["no [campaign], [dispersions] or [requirements] table: not a campaign file"]),
    ('[campaign]\nname = ""\n', ["'campaign.name' names the result folder", "got ''"]),
    ('[campaign]\nname = "../../etc/x"\n', ["'campaign.name' names the result folder", "got '../../etc/x'"]),
])
def test_bad_campaign_files_name_the_entry(tmp_path, body, words):
    with pytest.raises(CampaignError) as e:
        load_campaign(_write_campaign(tmp_path, body))
    for w in words:
        assert w in str(e.value)


@pytest.mark.parametrize("body, words", [
    ('[requirements]\nqbar_max_psf = { max = 750.0, min = 900.0 }\n', ["min 900 above max 750: no run could pass"]),
    ('[requirements]\nqbar_max_psf = { max = -750.0 }\n',
     ["'requirements.qbar_max_psf.max' is -750, but qbar_max_psf is a magnitude (>= 0): no run could pass"]),
    ('[report]\npercentiles = []\n', ["'report.percentiles' must be a non-empty list"]),
    ('[campaign]\nintegration_step_s = 1e-9\n', ["into 1 to 1000 steps"]),
    ('[dispersions]\nthrust_scale = { dist = "uniform", low = 0.1, high = 1.0 }\n',
     ["'dispersions.thrust_scale' can draw 0.1, below 0.667"]),
    ('[dispersions]\nmass_add_slug = { dist = "normal", mean = -1e6, sigma = 1.0, truncate_sigma = 3.0 }\n',
     ["'dispersions.mass_add_slug' can draw", "more than half the vehicle's least mass"]),
])
def test_campaigns_no_run_could_fly_or_pass_are_refused(tmp_path, body, words):
    with pytest.raises(CampaignError) as e:
        load_campaign(_write_campaign(tmp_path, body)).load_vehicle()
    for w in words:
        assert w in str(e.value)


def test_draw_rejects_bad_seed(camp):
    for bad in (-1, 1.5, True):
        with pytest.raises(CampaignError):
            camp.draw(bad, 0)


# ---------------------------------------------------------------------------------- batch == single

def test_batch_run_k_equals_single_run_k(camp, batch):
    rows = batch.rows()
    assert [r["run"] for r in rows] == [0, 1, 2, 3, 4]
    for k in (0, 3, 4):
        veh, d = mc.case_dispersion(camp, 11, k)
        assert np.array_equal(d, batch.dmat[k])
        flight = simulate(veh, mc.case_duration(camp, veh, T_S), d)
        _same(mc.summary_row(veh, flight, d, k, camp), rows[k])
    # aresim run flies in chunks when it shows progress: the same bits
    veh, d = mc.case_dispersion(camp, 11, 1)
    chunked = simulate(veh, T_S, d, progress=lambda t, total: None, chunk_s=0.7)
    _same(mc.summary_row(veh, chunked, d, 1, camp), rows[1])
    # the summary reads like the flight
    veh, d = mc.case_dispersion(camp, 11, 0)
    f = simulate(veh, T_S, d)
    r = rows[0]
    assert r["qbar_max_psf"] == f.y[:, lo.Y_QBAR_PSF].max()
    assert r["gimbal_max_deg"] == max(np.abs(f.x[:, lo.X_DELTA_Y_RAD]).max(), np.abs(f.x[:, lo.X_DELTA_Z_RAD]).max()) * (180.0 / math.pi)
    assert r["eta_max"] == np.abs(f.x[:, lo.X_ETA]).max()
    assert r["burnout_t_s"] == T_S and r["burnout_alt_ft"] == f.y[-1, lo.Y_ALTITUDE_FT]


def test_chunking_and_threads_do_not_change_results(camp, batch):
    alone = mc.run_campaign(camp, runs=2, first=3, seed=11, duration_s=T_S, threads=1, chunk=1, progress=False)
    assert list(alone.runs) == [3, 4]
    assert alone.summaries.tobytes() == batch.summaries[3:5].tobytes()
    assert np.array_equal(alone.dmat, batch.dmat[3:5])


def test_runs_differ_and_progress_reports(camp):
    seen = []
    res = mc.run_campaign(camp, runs=3, seed=2, duration_s=1.0, threads=2, chunk=1,
                          progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (3, 3) and len(seen) == 3
    q = res.column("qbar_max_psf")
    alpha = [SUMMARY_FIELDS.index(f) for f in mc.ALPHA_FIELDS]
    assert len(set(q)) == 3 and np.all(np.isfinite(np.delete(res.summaries, alpha, axis=1)))


# ---------------------------------------------------------------------------------- results

def test_results_files(tmp_path, batch):
    st, files = mc.write_results(batch, tmp_path / "out")
    rows, meta = mc.read_runs(tmp_path / "out" / "runs.parquet")
    assert len(rows) == 5
    for col in ("run", "qbar_max_psf", "alpha_max_deg", "gimbal_max_deg", "eta_max", "att_err_max_deg",
                "qbar_alpha_max_psf_deg", "burnout_alt_ft", "pass", "disp_thrust_scale"):
        assert col in rows[0]
    for got, want in zip(rows, batch.rows()):
        _same(got, want)
    assert meta["seed"] == "11" and meta["n_runs"] == "5" and meta["duration_s"] == repr(T_S)
    assert meta["campaign_sha256"] == batch.campaign.sha256 and meta["campaign_toml"] == batch.campaign.text
    assert json.loads(meta["summary_fields"]) == list(SUMMARY_FIELDS)
    doc = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert doc["n_runs"] == 5 and {r["metric"] for r in doc["requirements"]} == {r.metric for r in batch.campaign.requirements}
    q = doc["fields"]["qbar_max_psf"]
    assert q["max"] == max(r["qbar_max_psf"] for r in rows) and "p50" in q["percentiles"]
    worst = next(r for r in doc["requirements"] if r["metric"] == "qbar_max_psf")["worst"]
    assert worst[0]["run"] == q["max_run"]
    assert (tmp_path / "out" / "report.txt").read_text().startswith("Monte Carlo campaign")
    pngs = sorted(p.name for p in (tmp_path / "out" / "plots").glob("*.png"))
    assert "hist_qbar_max_psf.png" in pngs and any(p.startswith("scatter_") for p in pngs)
    mc.write_results(batch, tmp_path / "out", plots=False)  # the same folder again: no earlier figure stays
    assert list((tmp_path / "out" / "plots").glob("*.png")) == []


def test_requirements_decide_pass(tmp_path, batch):
    rows = batch.rows()
    for r in rows:
        fails = set(r["failed"].split(",")) - {""}
        assert r["pass"] == (not fails)
        for req in batch.campaign.requirements:
            assert (req.metric in fails) == (not (r[req.metric] <= req.max))


def test_case_summary_json(tmp_path, camp, batch):
    veh, d = mc.case_dispersion(camp, 11, 2)
    f = simulate(veh, T_S, d)
    row = mc.summary_row(veh, f, d, 2, camp)
    path = mc.write_case_summary(tmp_path / "s.json", row, camp, 11, T_S)
    doc = json.loads(path.read_text())
    _same({k: v for k, v in doc["row"].items()}, batch.rows()[2])
    assert doc["meta"]["seed"] == 11 and doc["meta"]["campaign_sha256"] == camp.sha256


# ---------------------------------------------------------------------------------- CLI

def test_cli_montecarlo(tmp_path, capsys):
    from aresim.cli.main import main
    out = tmp_path / "mc"
    assert main(["montecarlo", "--runs", "3", "--seed", "11", "--duration", str(T_S), "--out", str(out),
                 "--no-plots", "--quiet"]) == 0
    rows, meta = mc.read_runs(out / "runs.parquet")
    assert [r["run"] for r in rows] == [0, 1, 2]
    assert "aresim montecarlo" in meta["command"]
    # same campaign, same seed: the batch above flew the same runs 0..2
    camp = load_campaign()
    b = mc.run_campaign(camp, runs=3, seed=11, duration_s=T_S, threads=1, progress=False)
    for got, want in zip(rows, b.rows()):
        _same(got, want)
    assert "requirement" in capsys.readouterr().out


def test_cli_montecarlo_campaign_file_and_errors(tmp_path, capsys):
    from aresim.cli.main import main
    local = tmp_path / "camp.toml"
    shutil.copy(REFERENCE_CAMPAIGN, local)  # vehicle = "ares_i.toml" falls back to the data directory
    assert main(["montecarlo", str(local), "--runs", "1", "--duration", "0.5", "--out", str(tmp_path / "o"),
                 "--no-plots", "--quiet", "--check"]) in (0, 1)
    assert main(["montecarlo", str(tmp_path / "missing.toml"), "--runs", "1", "--out", str(tmp_path / "x")]) == 2
    assert "cannot read campaign file" in capsys.readouterr().err
    assert main(["montecarlo", "--runs", "0", "--out", str(tmp_path / "x")]) == 2
    assert main(["montecarlo", "--runs", "1", "--scheduler", "localhost:1", "--out", str(tmp_path / "x")]) == 2


def test_cli_run_case_matches_batch(tmp_path, batch):
    from aresim.cli.main import build_parser, main
    if "--campaign" not in build_parser()._subparsers._group_actions[0].choices["run"].format_help():
        pytest.skip("aresim run has no --campaign yet (cmd_run.py patch of issue 8 not applied)")
    out = tmp_path / "case.json"
    assert main(["run", "--case", "3", "--seed", "11", "--duration", str(T_S), "--no-record",
                 "--summary", str(out)]) == 0
    _same(json.loads(out.read_text())["row"], batch.rows()[3])
    # the campaign sets the wind: one given as well is refused, the default design wind is not one
    assert main(["run", "--case", "3", "--wind", "design", "--no-record"]) == 2


def test_kernel_cache_is_keyed_on_the_physics_sources():
    # numba's cache checks only the cached function's own file: the kernel carries a hash of the
    # flight loop, models, flight software and summary sources as a closure constant (cache key)
    cells = [c.cell_contents for c in mc.fly_batch.py_func.__closure__]
    assert mc.SOURCE_STAMP in cells and mc.source_stamp() == mc.SOURCE_STAMP


def test_lost_flights_fail_whatever_the_campaign_asks(tmp_path):
    """A campaign with no requirements and an absurd lateral cg: every run ends below ground with
    its attitude lost, and none passes (no empty PASS)."""
    from aresim.analysis.campaign import DATA_DIR
    f = _write_campaign(tmp_path, f'[campaign]\nname = "absurd"\nvehicle = "{DATA_DIR / "ares_i.toml"}"\n'
                                  '[dispersions]\ncg_y_ft = { dist = "uniform", low = 30.0, high = 40.0 }\n')
    res = mc.run_campaign(load_campaign(f), runs=3, seed=1, duration_s=60.0, threads=1, progress=False)
    st = mc.statistics(res)
    assert st["below_ground_runs"] == [0, 1, 2] and st["lost_control_runs"] == [0, 1, 2], st
    assert st["n_pass"] == 0 and not st["campaign_pass"]
    text = mc.report_text(st)
    assert "ended below ground" in text and "sets no requirements" in text and "FAIL" in text


# ---------------------------------------------------------------------------------- alpha floor

def test_alpha_without_a_frame_above_the_qbar_floor_is_not_measured_and_fails(tmp_path, camp):
    """A 1 s flight peaks below the reference campaign's 25 psf floor: alpha, beta and total angle
    of attack are NaN (not 0) and the alpha requirement fails; with a floor of 0 they are measured."""
    res = mc.run_campaign(camp, runs=2, seed=2, duration_s=1.0, threads=1, progress=False)
    assert res.column("qbar_max_psf").max() < camp.alpha_qbar_min_psf
    for f in mc.ALPHA_FIELDS:
        assert np.all(np.isnan(res.column(f))), f
    for row in res.rows():
        assert not row["pass"] and "alpha_max_deg" in row["failed"].split(",")
    st = mc.statistics(res)
    req = next(r for r in st["requirements"] if r["metric"] == "alpha_max_deg")
    assert req["n_fail"] == 2 and req["n_nan"] == 2 and req["fail_runs"] == [0, 1] and not req["pass"]
    assert st["fields"]["alpha_max_deg"] == {"n": 0}
    assert "2 run(s) without a frame at qbar >= 25 psf: alpha_max_deg not measured" in mc.report_text(st)
    import dataclasses
    floor0 = mc.run_campaign(dataclasses.replace(camp, alpha_qbar_min_psf=0.0), runs=2, seed=2, duration_s=1.0,
                             threads=1, progress=False)
    a = floor0.column("alpha_max_deg")
    assert np.all(np.isfinite(a)) and np.all(a > 0.0)


# ---------------------------------------------------------------------------------- statistics

def _synthetic(tmp_path, alt_ft, controller="paper"):
    """Results whose burnout altitudes are alt_ft (every other field 0), under a campaign requiring
    3050 ft <= burnout_alt_ft <= 1e6 ft."""
    import dataclasses
    from aresim.analysis.campaign import DATA_DIR
    f = _write_campaign(tmp_path, f'[campaign]\nname = "minmax"\nvehicle = "{DATA_DIR / "ares_i.toml"}"\n'
                                  '[requirements]\nburnout_alt_ft = { min = 3050.0, max = 1.0e6 }\n'
                                  '[report]\nworst = 3\n')
    c = dataclasses.replace(load_campaign(f), controller=controller)
    n = len(alt_ft)
    summ = np.zeros((n, len(SUMMARY_FIELDS)))
    summ[:, SUMMARY_FIELDS.index("burnout_alt_ft")] = alt_ft
    return mc.Results(c, 1, np.arange(n, dtype=np.int64), np.zeros((n, N_DISP)), summ, 10.0, 1000, 1.0, "test")


def test_worst_runs_rank_by_the_nearer_limit_of_a_min_and_max_requirement(tmp_path):
    res = _synthetic(tmp_path, [5000.0, 2000.0, 3100.0, 1000.0, 4000.0, 1.0e6 + 10.0])
    st = mc.statistics(res)
    req = st["requirements"][0]
    # 1000 ft is 2050 ft below the min, 2000 ft 1050 ft below, 1e6 + 10 ft 10 ft above the max
    assert [w["run"] for w in req["worst"]] == [3, 1, 5]
    assert [w["excess"] for w in req["worst"]] == [2050.0, 1050.0, 10.0]
    assert req["fail_runs"] == [1, 3, 5] and req["n_fail"] == 3
    text = mc.report_text(st)
    assert "#3 (1000), #1 (2000), #5 (1e+06)" in text
    # all failing: the margin inside counts too (3100 ft is 50 ft above the min, the nearest passing run)
    st = mc.statistics(_synthetic(tmp_path, [5000.0, 3100.0, 4000.0]))
    assert [(w["run"], w["excess"]) for w in st["requirements"][0]["worst"]] == [(1, -50.0), (2, -950.0), (0, -1950.0)]


def test_fail_runs_lists_every_failing_run(tmp_path):
    alt = np.full(250, 5000.0)
    alt[::2] = 100.0  # 125 failures, more than any cut would keep
    req = mc.statistics(_synthetic(tmp_path, alt))["requirements"][0]
    assert req["n_fail"] == 125 and req["fail_runs"] == list(range(0, 250, 2))


def test_summary_and_report_name_the_controller(tmp_path):
    res = _synthetic(tmp_path, [5000.0, 4000.0], controller="blended")
    st, _ = mc.write_results(res, tmp_path / "out", plots=False)
    doc = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert doc["controller"] == "blended" and doc["vehicle_sha256"] == res.campaign.vehicle_sha256
    first = (tmp_path / "out" / "report.txt").read_text().splitlines()[0]
    assert "blended controller" in first and "ares_i.toml" in first


# ---------------------------------------------------------------------------------- result files

@pytest.mark.parametrize("make, words", [
    (lambda o: (o / "summary.json").mkdir(), "summary.json there is a directory"),
    (lambda o: os.mkfifo(o / "runs.parquet"), "runs.parquet there is not a regular file"),
    (lambda o: os.mkfifo(o / "report.txt"), "report.txt there is not a regular file"),
    (lambda o: (o / "plots").write_text(""), "plots there is not a directory"),
    (lambda o: (o / "plots" / "hist_qbar_max_psf.png").mkdir(parents=True), "plots/hist_qbar_max_psf.png there is a directory"),
    (lambda o: (o / "runs.parquet.part").mkdir(), "runs.parquet.part there is a directory"),
])
def test_result_name_taken_by_a_non_file_is_refused_before_flying(tmp_path, capsys, make, words):
    from aresim.cli.main import main
    out = tmp_path / "mc"
    out.mkdir()
    make(out)
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    assert main(["montecarlo", "--runs", "2", "--duration", "0.5", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before


def test_interrupted_plotting_leaves_no_cut_file_and_no_summary(tmp_path, batch, monkeypatch):
    """A Ctrl-C while the figures are drawn (the third one here, half written): every file left is
    whole, and summary.json, written last, is absent, the earlier set's one included."""
    import matplotlib.figure
    import pyarrow.parquet as pq
    out = tmp_path / "out"
    mc.write_results(batch, out, plots=False)
    assert (out / "summary.json").exists()
    real = matplotlib.figure.Figure.savefig
    calls = []

    def cut(self, fname, **kw):
        calls.append(fname)
        if len(calls) == 3:
            data = io.BytesIO()
            real(self, data, format="png")
            if hasattr(fname, "write"):
                fname.write(data.getvalue()[:124])
            else:
                with open(fname, "wb") as f:
                    f.write(data.getvalue()[:124])
            raise KeyboardInterrupt
        return real(self, fname, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", cut)
    with pytest.raises(KeyboardInterrupt):
        mc.write_results(batch, out)
    assert not (out / "summary.json").exists()
    assert pq.read_table(out / "runs.parquet").num_rows == 5
    pngs = sorted((out / "plots").iterdir())
    assert len(pngs) == 2 and all(p.read_bytes().startswith(b"\x89PNG") and p.stat().st_size > 1000 for p in pngs)


@pytest.mark.parametrize("threads", [1, 2])
def test_ctrl_c_stops_a_large_batch_within_a_flight(camp, threads):
    """A batch of 60 burnout flights (several seconds of compiled work) ends within a fraction of a
    second of a Ctrl-C: the batch is flown a run per compiled call, between which it checks."""
    import signal
    import threading
    import time
    mc.warm_up(camp)
    sent = []

    def interrupt():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(0.5, interrupt)
    # Python's own SIGINT handler, as in a terminal: a test run in the background inherits SIGINT ignored
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    t0 = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            mc.fly_runs(camp, 3, np.arange(60 * threads), threads=threads, batch=60)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    stopped_s = time.perf_counter()
    assert sent and stopped_s - sent[0] < 1.0, (stopped_s - sent[0], stopped_s - t0)
    # and the split changes no bit: the first three runs of a 60-run batch as flown alone
    _, one = mc.fly_runs(camp, 3, [0, 1, 2], duration_s=T_S, threads=1, batch=1)
    _, big = mc.fly_runs(camp, 3, np.arange(60), duration_s=T_S, threads=1, batch=60)
    assert one.tobytes() == big[:3].tobytes()
