"""Fly a check-case and judge it against the reference envelope: the one call the CLI and tests use."""
import time
from dataclasses import dataclass

import numpy as np

from .compare import compare_case, group_summary
from .config import fly, load_case
from .dynamics import COLUMNS
from .reference import complete, load_reference


@dataclass(frozen=True)
class CaseResult:
    """A flown case and its comparison.

    Attributes
    ----------
    setup : config.CaseSetup
    rec : ndarray (301, N_COL)
        Our run in the NESC columns.
    run_time_s : float
        Wall time of the integration alone (numba compile excluded: a warm-up call runs first).
    ref : reference.Reference or None
        Reference sims, completed by ``reference.complete``; None when the data are absent.
    full, core : dict or None
        column -> compare.ColumnResult against the full envelope and without the flagged sims.
    """
    setup: object
    rec: np.ndarray
    run_time_s: float
    ref: object = None
    full: dict = None
    core: dict = None

    @property
    def passed(self):
        return all(r.passed for res in (self.full, self.core) for r in res.values())

    def summary(self, which="full"):
        """Per group: (largest deviation outside the band, passed?); see ``compare.group_summary``."""
        return group_summary(self.full if which == "full" else self.core, self.setup.params.earth.re_ft)


def timed_fly(setup):
    """(rows, seconds) of one run; a first short run triggers (or loads) the numba compile."""
    from .dynamics import run
    run(setup.params, setup.x0, setup.dt_out_s, 1, 1)
    t0 = time.perf_counter()
    rec = fly(setup)
    return rec, time.perf_counter() - t0


def evaluate(number, damping_rates=None, with_reference=True):
    """Fly case ``number`` and, if ``with_reference``, compare it with the completed references."""
    setup = load_case(number, damping_rates=damping_rates)
    rec, dt = timed_fly(setup)
    if not with_reference:
        return CaseResult(setup, rec, dt)
    ref = complete(load_reference(number), setup.params.earth.omega_e_rad_s)
    return CaseResult(setup, rec, dt, ref, compare_case(rec, ref, False), compare_case(rec, ref, True))


def write_csv(path, rec):
    """Write a run with the NESC header (column names carry the units)."""
    np.savetxt(path, rec, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.12g")
