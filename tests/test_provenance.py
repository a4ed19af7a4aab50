"""What result files say of their inputs: file names and SHA-256, commands with relative paths."""
import hashlib

from aresim.provenance import command_line, file_ref, portable_path


def test_file_ref_is_name_and_sha256(tmp_path):
    f = tmp_path / "sub" / "v.toml"
    f.parent.mkdir()
    f.write_bytes(b"abc")
    assert file_ref(f) == ("v.toml", hashlib.sha256(b"abc").hexdigest())
    assert file_ref(str(f), b"xyz") == ("v.toml", hashlib.sha256(b"xyz").hexdigest())


def test_command_line_has_no_absolute_path(tmp_path):
    cwd = tmp_path / "work"
    argv = ["/usr/bin/python3", "--out", str(cwd / "rec" / "a.mcap"), f"--plots={cwd}/figs",
            "--rerun", f"save:{tmp_path}/elsewhere/b.rrd", "relative/c.toml", "--duration", "3"]
    line = command_line(argv, "aresim", cwd=cwd)
    assert line == "aresim --out rec/a.mcap --plots=figs --rerun save:b.rrd relative/c.toml --duration 3"
    assert str(tmp_path) not in line
    assert portable_path("x/y", cwd) == "x/y"
    assert command_line(["/opt/bin/aresim", "run"]) == "aresim run"
    assert command_line(["aresim", "run", "--out", "a b.mcap"]) == "aresim run --out 'a b.mcap'"
