"""Side by side with JSBSim: its Ares-class J246 ascent and aresim's in-process ascent, alternately.

    python bench/vs_jsbsim.py [--rounds 5] [--jsbsim-env .venv-jsbsim]

JSBSim (pip ``jsbsim``, its bundled aircraft and scripts) runs in an environment of its own, which the
script creates on first use (``python -m venv`` and ``pip install jsbsim==1.3.3``), so that the
project's locked environment never holds it. Each round runs both in fresh processes, one after the
other, so that the machine's state is shared fairly:

- JSBSim: ``scripts/J2461.xml`` (the J246 on LC39, 120 Hz, its own integrators) flown to 130 s of sim
  time; the loop time counts ``FGFDMExec.run`` only (the XML is loaded before).
- aresim: the reference ascent, 128 s at 100 Hz frames (RK4 at 10 ms, bending, actuator, sensors,
  guidance, controller), ``aresim.flight.simulate`` after one warm-up flight.

Prints each round's real-time factors, the medians and their ratio (aresim / JSBSim), and a JSON line.
The two vehicles are not the same model: JSBSim's J246 is a rigid body with its own aerodynamics; the
comparison is of what each tool does per second of flight on this machine.
"""
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
JSBSIM = "jsbsim==1.3.3"
T_JSBSIM_S = 130.0

JSBSIM_RUN = r'''
import json, time
t0 = time.perf_counter()
import jsbsim
fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
fdm.set_debug_level(0)
fdm.load_script("scripts/J2461.xml")
fdm.run_ic()
t1 = time.perf_counter()
while fdm.get_sim_time() < %(t)r:
    fdm.run()
t2 = time.perf_counter()
print(json.dumps({"sim_s": fdm.get_sim_time(), "loop_s": t2 - t1, "process_s": t2 - t0,
                  "altitude_ft": fdm["position/h-sl-ft"]}))
'''

ARESIM_RUN = r'''
import json, time
t0 = time.perf_counter()
from aresim import vehicle
from aresim.flight import simulate
veh = vehicle.load()
simulate(veh, 1.0)  # warm: numba's cache loaded, arrays touched
t1 = time.perf_counter()
f = simulate(veh)
t2 = time.perf_counter()
from aresim.models import layout as lo
print(json.dumps({"sim_s": float(f.t_s[-1]), "loop_s": t2 - t1, "process_s": t2 - t0,
                  "altitude_ft": float(f.y[-1, lo.Y_ALTITUDE_FT])}))
'''


def ensure_env(env):
    """The JSBSim environment's python, created (with pip install) when missing."""
    py = env / "bin" / "python"
    if py.exists() and subprocess.run([str(py), "-c", "import jsbsim"], capture_output=True).returncode == 0:
        return py
    print(f"vs_jsbsim: creating {env} with {JSBSIM} (once)", file=sys.stderr, flush=True)
    subprocess.run([sys.executable, "-m", "venv", str(env)], check=True)
    p = subprocess.run([str(py), "-m", "pip", "install", "-q", JSBSIM], capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"vs_jsbsim: cannot install {JSBSIM} into {env}: {p.stderr.strip().splitlines()[-1:]}")
    return py


def one(py, code):
    p = subprocess.run([str(py), "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=600)
    if p.returncode != 0:
        sys.exit(f"vs_jsbsim: a run failed: {p.stderr.strip().splitlines()[-1:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None):
    from aresim.argtypes import Parser, positive_int
    ap = Parser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=positive_int, default=5, help="alternating rounds (default 5)")
    ap.add_argument("--jsbsim-env", type=Path, default=ROOT / ".venv-jsbsim", help="JSBSim's environment")
    a = ap.parse_args(argv)
    if not 1 <= a.rounds <= 100:
        sys.exit("vs_jsbsim: --rounds must be in 1..100")
    jpy = ensure_env(a.jsbsim_env)
    rows = []
    for k in range(a.rounds):
        j = one(jpy, JSBSIM_RUN % {"t": T_JSBSIM_S})
        r = one(sys.executable, ARESIM_RUN)
        rows.append((j, r))
        print(f"round {k + 1}: JSBSim {j['sim_s'] / j['loop_s']:7.0f}x (loop {j['loop_s']:.3f} s, process "
              f"{j['process_s']:.2f} s)   aresim {r['sim_s'] / r['loop_s']:7.0f}x (loop {r['loop_s']:.3f} s, "
              f"process {r['process_s']:.2f} s)", flush=True)
        time.sleep(0.2)
    jr = statistics.median(j["sim_s"] / j["loop_s"] for j, _ in rows)
    ar = statistics.median(r["sim_s"] / r["loop_s"] for _, r in rows)
    jp = statistics.median(j["process_s"] for j, _ in rows)
    ap_ = statistics.median(r["process_s"] for _, r in rows)
    print(f"median real-time factor: JSBSim {jr:.0f}x, aresim {ar:.0f}x; aresim / JSBSim = {ar / jr:.2f} "
          f"(whole process: JSBSim {jp:.2f} s, aresim {ap_:.2f} s)")
    print(json.dumps({"jsbsim_rtf": jr, "aresim_rtf": ar, "ratio": ar / jr, "jsbsim_process_s": jp,
                      "aresim_process_s": ap_, "rounds": a.rounds, "jsbsim": JSBSIM}))


if __name__ == "__main__":
    main()
