"""Filling numba's on-disk cache with every compiled entry point the tool uses, ahead of use.

A cold cache costs about half a minute of compilation; ``make`` pays it once at install
(``aresim compile``) and any command that finds the cache cold says so on stderr before paying it.
Each target calls its entry point with the argument types the real callers use, so that the cached
signature is the one they look up. The cache folder is keyed by the compiled sources
(``aresim._numba_cache_dir``), so an edit of them makes the cache cold again.
"""
import time
from pathlib import Path

import numpy as np


def _vehicle():
    from . import vehicle
    from .models.plant import nominal_dispersion
    return vehicle.load(), nominal_dispersion()


def _flight(veh, d):
    from .flight import impairments, simulate
    from .models.layout import N_INPUT
    simulate(veh, 2 * veh.dt_frame_s, d)
    simulate(veh, 2 * veh.dt_frame_s, d, progress=lambda t, dur: None)
    # the doublet and timing-effect analyses: the same loop with an impaired link
    simulate(veh, 2 * veh.dt_frame_s, d, impair=impairments(np.zeros((2, N_INPUT)), extra_delay_frames=1, loss=0.5))


def _node_steps(veh, d):
    # the single-frame step functions the nodes dispatch from Python, as nodes/*.py warm them
    from .flight import dynamics_frame
    from .fsw.controller import controller_step, initial_state
    from .fsw.guidance import guidance_step
    from .fsw.sensors import sensor_sample
    from .models import layout as lo
    from .models.plant import outputs
    x = veh.x0.copy()
    u = np.zeros(lo.N_INPUT)
    dynamics_frame(veh.plant, d, 0, veh.dt_frame_s, veh.n_sub, x, np.zeros((veh.delay_frames, lo.N_INPUT)), u)
    outputs(veh.plant, d, 0.0, x, u)
    imu = sensor_sample(veh.plant.flex.psi, veh.plant.flex.psi_aft, d, 0, x)
    guidance_step(veh.guidance, 0.0)
    cp = veh.controller
    controller_step(cp, initial_state(cp), 0.0, imu, x[lo.X_Q_BI].copy())


def _montecarlo(veh, d):
    from .analysis.montecarlo import warm_up
    warm_up()


def _checkcases(veh, d):
    from .checkcases.config import load_case
    from .checkcases.dynamics import run
    for n in (1, 2):  # the sphere and the brick
        s = load_case(n)
        run(s.params, s.x0, s.dt_out_s, 1, 1)


def _linearizer(veh, d):
    from .analysis import linear
    linear.numeric_model(veh, 1.0, linear.operating_point(veh, 1.0))


TARGETS = (
    ("in-process flight", _flight),
    ("node step functions", _node_steps),
    ("Monte Carlo batch kernel", _montecarlo),
    ("NESC check-case core", _checkcases),
    ("linearizer", _linearizer),
)


def _marker():
    import numba
    return Path(numba.config.CACHE_DIR) / "complete"


def is_warm():
    """True if ``compile_all`` has filled the current cache folder."""
    return _marker().is_file()


def compile_all(say):
    """Compile (or load) every target, calling ``say(line)`` before and after each; returns seconds."""
    veh, d = _vehicle()
    t0 = time.perf_counter()
    for i, (label, fn) in enumerate(TARGETS, 1):
        t = time.perf_counter()
        say(f"aresim: compiling {label} ({i}/{len(TARGETS)})...")
        fn(veh, d)
        say(f"aresim: compiled {label} in {time.perf_counter() - t:.1f} s")
    total = time.perf_counter() - t0
    marker = _marker()
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text(f"{total:.1f} s\n")
    return total


def ensure_compiled(say):
    """Fill the cache if it is cold, saying so first; a warm cache costs one stat."""
    if is_warm():
        return
    import numba

    import aresim
    where = numba.config.CACHE_DIR if aresim.CACHE_UNWRITABLE is None else (
        f"{numba.config.CACHE_DIR}, as {aresim.CACHE_UNWRITABLE} cannot be written")
    say(f"aresim: the compiled code is not cached yet (first use after installing or editing the models); "
        f"compiling once, 1-3 minutes, into {where}")
    compile_all(say)
