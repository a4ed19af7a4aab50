"""Verification of the 6-DOF core against the NESC atmospheric check-cases 1-10 (NASA/TM-2015-218675).

The sphere and brick of the check-cases fly on the same equations of motion, gravitation, geodesy,
atmosphere and wind code as the Ares-I (``aresim.models``); this package adds only what the
check-case vehicles need (a drag and rate-damping force model), the case set-up read from
``aresim/data/nesc/*.toml``, the NESC output columns, and the comparison with the reference sims.

Modules
-------
frames     geodetic position and 3-2-1 Euler angles relative to local north-east-down
dynamics   the check-case plant: derivative, RK4 run, NESC output columns (numba)
config     TOML case and vehicle files -> parameter tuples and initial state
reference  the reference CSVs and where they live (``ARESIM_NESC_DIR``)
compare    envelope of the reference sims, deviations, tolerances
dml        minimal DAVE-ML reader (constants), to check the TOML values against the models
validate   fly one case and judge it (used by the CLI and the tests)
plots      overlays of ours on the references
report     the tables of docs/checkcases.md (``python -m aresim.checkcases.report``)
"""
