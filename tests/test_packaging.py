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


def test_numba_flies_without_importing_scipy_linalg_and_scipy_linalg_still_imports():
    code = ("import sys\nfrom aresim import vehicle\nfrom aresim.flight import simulate\n"
            "veh = vehicle.load()\nf = simulate(veh, 0.05)\n"
            "print('scipy.linalg' in sys.modules)\n"
            "import scipy.linalg\nprint(float(scipy.linalg.solve([[2.0]], [4.0])[0]))\n"
            "import numba.np.arraymath as a\nprint(a._HAVE_BLAS)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "2.0", "False"]
