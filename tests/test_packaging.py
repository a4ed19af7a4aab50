"""The installed distribution is one import package, aresim: no generic top-level names."""
import subprocess
import sys


def test_only_aresim_is_importable_outside_the_repository(tmp_path):
    code = ("import importlib.util as u, aresim.launch.launcher, aresim.nodes.common, aresim.cli.main\n"
            "print(' '.join(n for n in ('launch', 'nodes', 'messages', 'recording', 'aresim_cli')"
            " if u.find_spec(n) is not None))")
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == ""
