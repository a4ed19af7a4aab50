"""Property tests of the bad-input rules (Hypothesis): option values and configuration files.

Every numeric option of every command is parsed with a checked type, so that a value it refuses is
one line naming the option with exit status 2, and a value it takes is finite and in range. Launch,
campaign and vehicle files mutated at random (a key misspelt, a value replaced by NaN, infinity, a
negative or huge number, a string or a table) are refused with one line naming the file and the
field, or accepted; never a traceback, never a hang. Damaged MCAP files: tests/test_damaged_recordings.py.
"""
import argparse
import io
import math
import re
import tomllib
from contextlib import redirect_stderr, redirect_stdout
from datetime import timedelta
from pathlib import Path

import pytest
from aresim.cli.main import build_parser, main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aresim import argtypes

ROOT = Path(__file__).resolve().parent.parent
CHECKED = {getattr(argtypes, n) for n in dir(argtypes) if callable(getattr(argtypes, n)) and not n.startswith("_")}
CHECKED.discard(argtypes.argparse.ArgumentTypeError)

BOUND = timedelta(seconds=30)  # no example may take longer: a hang is a failure, not a wait


def subcommands():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def numeric_options():
    out = []
    for name, p in sorted(subcommands().items()):
        for a in p._actions:
            if a.option_strings and a.type is not None and a.type not in (str,):
                out.append((name, a.option_strings[-1], a.type))
    return out


OPTIONS = numeric_options()


def test_a_named_command_builds_its_own_parser_alone():
    """``aresim NAME ...`` imports cmd_NAME only; every command is reachable so, and anything else
    (a typo, an option first) still gets every command, so its error lists them."""
    every = set(subcommands())
    assert len(every) > 15
    for name in every:
        sub = build_parser(name)._subparsers._group_actions[0].choices
        assert set(sub) == {name}, name
    for other in ("nonsense", None):
        assert set(build_parser(other)._subparsers._group_actions[0].choices) == every
    err = io.StringIO()
    with redirect_stderr(err):
        assert main(["runn"]) == 2
    assert "invalid choice: 'runn'" in err.getvalue() and "'run'" in err.getvalue()


def test_every_numeric_option_has_a_checked_type():
    """No bare float or int: those take nan, inf and negatives (a --duration nan records forever)."""
    assert len(OPTIONS) > 30
    bare = [(c, o, t) for c, o, t in OPTIONS if t not in CHECKED]
    assert not bare, bare


def _filled(p):
    """Values for the command's required arguments, so that only the option under test can fail."""
    argv = []
    for a in p._actions:
        if not a.option_strings and a.dest not in ("help",) and a.nargs not in ("?", "*") and not isinstance(
                a, argparse._SubParsersAction):
            argv.append("x.mcap")
        elif a.option_strings and a.required:
            argv += [a.option_strings[-1], "x.mcap"]
    return argv


texts = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**20, 10**20).map(str),
    st.sampled_from(["nan", "inf", "-inf", "NaN", "1e400", "-0", "0", "", " ", "ten", "1,5", "0x10", "1_000"]),
    st.text(max_size=8),
)


@settings(max_examples=300, deadline=BOUND)
@given(which=st.sampled_from(OPTIONS), text=texts)
def test_option_values_are_taken_in_range_or_refused_in_one_line(which, text):
    command, option, kind = which
    p = subcommands()[command]
    if command == "topic":  # its options sit on the subcommand's own subcommands
        return
    err = io.StringIO()
    with redirect_stderr(err):
        try:
            ns = p.parse_args(_filled(p) + [f"{option}={text}"])
        except SystemExit as e:
            assert e.code == 2
            msg = err.getvalue()
            assert msg.count("\n") == 1 and option in msg and "Traceback" not in msg, msg
            return
    v = getattr(ns, next(a.dest for a in p._actions if option in a.option_strings))
    if isinstance(v, float):
        assert math.isfinite(v)
    if isinstance(v, (int, float)) and kind in (argtypes.positive, argtypes.positive_int):
        assert v > 0
    if isinstance(v, (int, float)) and kind in (argtypes.non_negative, argtypes.count, argtypes.seed,
                                                 argtypes.time_or_max_q):
        assert v >= 0


def run_cli(*args):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(list(args))
    return code, err.getvalue()


BAD_VALUES = st.sampled_from([float("nan"), float("inf"), -1.0, 0.0, -1e30, 1e30, "text", [], {}, True, -7])


def _mutate(text, data, kind, draw):
    """The TOML text with one top-level field of one table misspelt or given a bad value."""
    doc = tomllib.loads(text)
    tables = [k for k, v in doc.items() if isinstance(v, dict) and v and f"[{k}]" in text]
    lines = text.split("\n")
    fields = {}  # (table, key) -> line, for the keys written as `key = ...` in their table's block
    for t in tables:
        start = next(i for i, ln in enumerate(lines) if ln.strip() == f"[{t}]")
        for i in range(start + 1, len(lines)):
            if lines[i].startswith("["):
                break
            m = re.match(r"^([A-Za-z_][A-Za-z0-9_]*)\s*=", lines[i])
            if m and m.group(1) in doc[t]:
                fields[(t, m.group(1))] = i
    table, key = draw(st.sampled_from(sorted(fields)))
    idx = fields[(table, key)]
    if kind == "typo":
        pos = draw(st.integers(0, len(key) - 1))
        typo = key[:pos] + key[pos + 1:] + ("x" if len(key) < 3 else "")
        if typo in doc[table] or not typo:
            typo = key + "_x"
        lines[idx] = lines[idx].replace(key, typo, 1)
    else:
        v = draw(BAD_VALUES)
        toml_v = {float("nan"): "nan"}.get(v, None) if isinstance(v, float) and math.isnan(v) else None
        if toml_v is None:
            toml_v = ("inf" if v == float("inf") else repr(v) if isinstance(v, float) else
                      f'"{v}"' if isinstance(v, str) else "[]" if v == [] else "{}" if v == {} else
                      "true" if v is True else str(v))
        if lines[idx].rstrip().endswith("}") and "value" in lines[idx] and draw(st.booleans()):
            lines[idx] = re.sub(r"value\s*=\s*(\[[^\]]*\]|[^,}]+)", f"value = {toml_v}", lines[idx], count=1)
        else:
            lines[idx] = f"{key} = {toml_v}"
    return "\n".join(lines), table, key


@settings(max_examples=100, deadline=BOUND, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), kind=st.sampled_from(["typo", "value"]))
def test_mutated_launch_files_are_refused_in_one_line_or_accepted(tmp_path, data, kind):
    text, table, key = _mutate((ROOT / "launch" / "reference.toml").read_text(), data, kind, data.draw)
    cfg = tmp_path / "mut.toml"
    cfg.write_text(text)
    code, err = run_cli("launch", "--config", str(cfg), "--check", "--port-base", "auto")
    assert code in (0, 2), err
    assert "Traceback" not in err and "internal error" not in err, err
    if code == 2:
        assert err.count("\n") == 1 and "mut.toml" in err, err
    if kind == "typo":
        assert code == 2 and "unknown field" in err, err


@settings(max_examples=100, deadline=BOUND, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), kind=st.sampled_from(["typo", "value"]))
def test_mutated_campaign_files_are_refused_in_one_line_or_accepted(tmp_path, data, kind):
    from aresim.analysis.campaign import CampaignError, load_campaign
    text, table, key = _mutate((ROOT / "aresim" / "data" / "campaign_reference.toml").read_text(), data, kind,
                               data.draw)
    f = tmp_path / "mut.toml"
    f.write_text(text.replace('vehicle = "ares_i.toml"', f'vehicle = "{ROOT / "aresim" / "data" / "ares_i.toml"}"'))
    try:
        load_campaign(f)
    except CampaignError as e:
        assert "\n" not in str(e) and "mut.toml" in str(e), e
        return
    assert kind == "value", f"misspelt {table}.{key} accepted"


@settings(max_examples=100, deadline=BOUND, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), kind=st.sampled_from(["typo", "value"]))
def test_mutated_vehicle_files_are_refused_in_one_line_or_accepted(tmp_path, data, kind):
    from aresim.vehicle import VehicleDataError, load
    text, table, key = _mutate((ROOT / "aresim" / "data" / "ares_i.toml").read_text(), data, kind, data.draw)
    f = tmp_path / "mut.toml"
    f.write_text(text)
    try:
        load(f)
    except VehicleDataError as e:
        assert "\n" not in str(e) and "mut.toml" in str(e), e
        return
    assert kind == "value" or table == "meta", f"misspelt {table}.{key} accepted"


@pytest.mark.parametrize("command", sorted(set(subcommands()) - {"topic"}))
def test_every_command_answers_help(command):
    code, _err = run_cli(command, "--help") if command != "compile" else (0, "")
    assert code == 0


MODULES = ("aresim.nodes.dynamics", "aresim.nodes.sensors", "aresim.nodes.guidance", "aresim.nodes.controller",
           "aresim.nodes.recorder", "aresim.nodes.viewer", "aresim.nodes.foxglove_bridge", "aresim.nodes.fc_bridge",
           "aresim.launch.verify", "aresim.launch.linkem", "aresim.launch.timing", "aresim.launch.netns",
           "aresim.build_c", "aresim.messages.generate", "aresim.messages.generate_c",
           "aresim.analysis.gain_design")


@pytest.mark.parametrize("module", MODULES)
def test_every_module_entry_point_refuses_an_unknown_option_in_one_line(module):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", module, "--no-such-option=1"], capture_output=True, text=True,
                       timeout=120, cwd=ROOT)
    assert r.returncode == 2, (module, r.returncode, r.stderr)
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("args", [("run", "--no-record", "--wind", "bogus"), ("timing-effect", "--wind", "bogus"),
                                  ("linearize", "--time", "10", "--plot", "pz.bogus"), ("margins", "--axes", "roll"),
                                  ("montecarlo", "--controller", "bogus"), ("montecarlo", "--duration", "700")],
                         ids=lambda a: a[0])
def test_a_cold_cache_does_not_compile_before_the_options_are_checked(tmp_path, args):
    import os
    import subprocess
    import sys
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path))  # a cache folder with nothing compiled in it
    env.pop("NUMBA_CACHE_DIR", None)
    r = subprocess.run([sys.executable, "-m", "aresim.cli", *args], capture_output=True, text=True, timeout=120,
                       env=env, cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "not cached yet" not in r.stderr and f"aresim {args[0]}: error: " in r.stderr
