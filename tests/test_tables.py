"""The table look-ups of the hot path: one bracket search shared by several tables gives np.interp's
bits, and the packed aerodynamic and propulsion tables hold the data file's columns."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from aresim import vehicle
from aresim.models.vehicle_models import AERO_COLUMNS, PROP_COLUMNS, interp_at, search

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@st.composite
def table(draw):
    bp = np.unique(np.array(draw(st.lists(finite, min_size=1, max_size=12)), dtype=float))
    fv = np.array(draw(st.lists(finite, min_size=bp.size, max_size=bp.size)), dtype=float)
    return bp, fv


@settings(max_examples=300, deadline=None)
@given(table(), st.one_of(finite, st.sampled_from([np.nan, -1e300, 1e300])), st.integers(0, 11))
def test_one_search_gives_np_interp_bits(tab, x, k):
    bp, fv = tab
    for v in (x, bp[k % bp.size]):   # anywhere, and exactly on a breakpoint
        want = np.interp(v, bp, fv)
        got = interp_at(bp, fv, search(bp, v), v)
        assert np.array_equal(np.float64(got), np.float64(want), equal_nan=True), (v, got, want)


def test_packed_tables_keep_their_columns():
    veh = vehicle.load()
    ap, pm = veh.plant.aero, veh.plant.pm
    assert ap.coeffs.shape == (ap.mach.size, len(AERO_COLUMNS)) and ap.coeffs.flags.c_contiguous
    # eq. 61 as the loader solves it, and the mirror symmetry of the yaw columns
    cna, cmpa = ap.coeffs[:, AERO_COLUMNS.index("cn_alpha")], ap.coeffs[:, AERO_COLUMNS.index("cm_p_alpha")]
    np.testing.assert_array_equal(ap.coeffs[:, AERO_COLUMNS.index("cy_beta")], -cna)
    np.testing.assert_array_equal(ap.coeffs[:, AERO_COLUMNS.index("cm_y_beta")], -cmpa)
    assert pm.table.shape[1] == len(PROP_COLUMNS) and pm.table.flags.c_contiguous
    assert pm.cg_ft.shape == (pm.table.shape[0], 3) and pm.inertia.shape == (pm.table.shape[0], 6)
    # the mass falls by the propellant the flow burns (trapezoids on the burn-time grid)
    burned = np.sum(0.5 * (pm.mdot_slug_s[1:] + pm.mdot_slug_s[:-1]) * pm.dtau_s)
    assert abs((pm.mass_slug[0] - pm.mass_slug[-1]) - burned) < 1e-9 * pm.mass_slug[0]
