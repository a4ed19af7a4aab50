"""The named layouts of the model's arrays: they tile their arrays, the vehicle/state message maps onto
them, and no code outside the layout modules indexes a state or output array by a bare number."""
import ast
from pathlib import Path

import pytest

from aresim.checkcases import layout as cl
from aresim.messages import from_model
from aresim.messages.types import VEHICLE_CONDITION, VEHICLE_STATE
from aresim.models import layout as lo

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("aresim", "nodes", "recording", "launch", "messages", "aresim_cli", "bench", "tests")
LAYOUT_MODULES = {Path("aresim/models/layout.py"), Path("aresim/checkcases/layout.py")}


def _indices(ix):
    return list(range(ix.start, ix.stop)) if isinstance(ix, slice) else [ix]


def _assert_tiles(fields, n):
    covered = [i for _name, ix in fields for i in _indices(ix)]
    assert covered == list(range(n)), f"{[name for name, _ in fields]} do not tile 0 .. {n - 1} in order: {covered}"
    names = [name for name, _ in fields]
    assert len(set(names)) == len(names)


@pytest.mark.parametrize("fields, n", [
    (lo.STATE_FIELDS, lo.N_STATE), (lo.IMU_FIELDS, lo.N_IMU), (lo.AN_FIELDS, lo.N_AN_FLEX),
    (lo.CARRY_FIELDS, lo.N_CARRY), (cl.STATE_FIELDS, cl.N_STATE),
], ids=["plant state", "IU measurement", "analytic coordinates", "frame-loop carry", "check-case state"])
def test_named_ranges_tile_their_array(fields, n):
    _assert_tiles(fields, n)


def test_a_gap_or_an_overlap_fails_the_tiling_check():
    with pytest.raises(AssertionError):
        _assert_tiles((("a", slice(0, 3)), ("b", slice(4, 6))), 6)
    with pytest.raises(AssertionError):
        _assert_tiles((("a", slice(0, 3)), ("b", slice(2, 6))), 6)


def test_every_output_has_its_named_index():
    assert lo.N_OUT == len(lo.OUTPUT_NAMES) == len(set(lo.OUTPUT_NAMES))
    for i, name in enumerate(lo.OUTPUT_NAMES):
        assert getattr(lo, "Y_" + name.upper()) == i, name


def test_the_rigid_body_part_is_one_layout_for_both_models():
    # the shared equations of motion (models.eom) write the rigid-body derivative of either state
    ares = dict(lo.STATE_FIELDS)
    for name, ix in cl.STATE_FIELDS:
        assert ares[name] == ix, name
    assert lo.X_RIGID == slice(0, cl.N_STATE)


def test_vehicle_state_and_condition_messages_map_onto_the_named_ranges():
    state = {f.name: f for f in VEHICLE_STATE.body}
    condition = {f.name: f for f in VEHICLE_CONDITION.body}
    named = dict(lo.STATE_FIELDS)
    published = dict(from_model.VEHICLE_STATE_FIELDS)
    outputs = dict(from_model.VEHICLE_CONDITION_FIELDS)
    # every field after the header comes from a named part of x (state) or y (condition), and nothing else
    assert list(state) == list(published) and list(condition) == list(outputs)
    for name, ix in published.items():
        assert named[name] == ix, f"{name} is published from x[{ix}], the layout names it elsewhere"
    for proto, fields in ((state, published), (condition, outputs)):
        for name, ix in fields.items():
            n = len(_indices(ix))
            assert proto[name].count == (n if isinstance(ix, slice) else 0), (name, proto[name].count, n)
    # the output ranges carry the components the outputs name, in order
    for name, ix in outputs.items():
        if isinstance(ix, slice):
            parts = lo.OUTPUT_NAMES[ix]
            assert len({p.split("_")[0] for p in parts}) == 1 or name == "inertia_slugft2", (name, parts)
    unpublished = set(named) - set(published)
    assert unpublished == {"delta_y_rate_rad_s", "delta_z_rate_rad_s"}


# --------------------------------------------------------------------------------------------- no bare numbers

VECTORS = {"x", "xx", "xd", "xp", "xm", "x0", "x1", "y", "y1"}   # one state or one output vector
RECORDS = {"rec_x", "rec_y", "xs"}                               # frames x state (or outputs)
RECORD_OWNERS = {"f", "fa", "fb", "flight", "nominal_flight"}                # Flight objects: .x and .y are records


def _kind(node):
    """'vector', 'records' or None for the array a subscript indexes."""
    v = node.value
    if isinstance(v, ast.Name):
        return "vector" if v.id in VECTORS else "records" if v.id in RECORDS else None
    if isinstance(v, ast.Attribute):
        if isinstance(v.value, ast.Name) and v.value.id in RECORD_OWNERS and v.attr in ("x", "y"):
            return "records"
        return "vector" if v.attr in VECTORS else None
    return None


def _has_number(node):
    """True if an index expression holds an integer literal (5, 6:10, [25, 27], 13 + k, -1); a
    subscript inside it indexes another array and is looked at on its own."""
    if isinstance(node, ast.Constant):
        return type(node.value) is int
    return not isinstance(node, ast.Subscript) and any(_has_number(n) for n in ast.iter_child_nodes(node))


def bare_indices(source, filename="<source>"):
    """(line, text) of every subscript of a state/output array by a bare integer; and how many such
    arrays' subscripts were looked at."""
    hits, seen = [], 0
    for node in ast.walk(ast.parse(source, filename)):
        if not isinstance(node, ast.Subscript):
            continue
        kind = _kind(node)
        if kind is None:
            continue
        seen += 1
        parts = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
        if kind == "records":
            parts = parts[1:]  # the first axis counts frames
        if any(_has_number(p) for p in parts):
            hits.append((node.lineno, ast.get_source_segment(source, node)))
    return sorted(hits), seen


PLANTED = '''
q = x[6:10]
x0[25] = 0.0
g = np.abs(f.x[:, [25, 27]])
eta = rec_x[k, 13:19]
m = y[14]
w = self.x[10 + i]
v = op.x[3:6]
'''
CLEAN = '''
q = x[lo.X_Q_BI]
f.x[0] = veh.x0
s = rec_x[k0 + 1]
g = np.abs(f.x[:, [lo.X_DELTA_Y_RAD, lo.X_DELTA_Z_RAD]])
m = y[lo.Y_MASS_SLUG]
for i in range(n):
    x[i] += h
'''


def test_the_scan_finds_every_planted_bare_index():
    hits, seen = bare_indices(PLANTED)
    assert [line for line, _ in hits] == list(range(2, 9)), hits
    assert seen == 7
    assert bare_indices(CLEAN)[0] == []


def test_no_code_indexes_a_state_or_output_array_by_a_bare_number():
    files = sorted(p for d in SCANNED for p in (ROOT / d).rglob("*.py") if p.relative_to(ROOT) not in LAYOUT_MODULES)
    assert len(files) > 80
    found, seen = [], 0
    for p in files:
        hits, n = bare_indices(p.read_text(), str(p))
        seen += n
        found += [f"{p.relative_to(ROOT)}:{line}: {text}" for line, text in hits]
    assert seen > 150, f"only {seen} subscripts of state/output arrays seen: the scan no longer looks at them"
    assert not found, "index by the names of aresim.models.layout (or aresim.checkcases.layout):\n" + "\n".join(found)
