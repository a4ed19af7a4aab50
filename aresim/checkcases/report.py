"""The validation tables of docs/checkcases.md: ``python -m aresim.checkcases.report``.

Prints Markdown: per case and group the largest deviation outside the envelope and the widest
band (spread of the reference sims), against the full envelope, without the flagged sims, and
against the envelope of the columns as the sims wrote them (before ``reference.complete``).
"""
import platform

from .compare import GROUPS, LATLON, compare_case
from .config import CASE_NUMBERS
from .validate import evaluate

SHOWN = (("altitude", "ft"), ("position", "ft"), ("velocity", "ft/s"), ("euler", "deg"), ("rates", "deg/s"))


def _g(x):
    if x is None:
        return "–"
    return "0" if x == 0.0 else f"{x:.2g}"


def _group(results, group, re_ft):
    """(largest deviation, widest band) over a group's columns; lat/lon in ft; None if absent."""
    rs = [results[c] for c in GROUPS[group] if c in results]
    if not rs:
        return None, None
    k = 3.141592653589793 / 180.0 * re_ft
    dev = max(r.max_dev * (k if r.column in LATLON else 1.0) for r in rs)
    band = max(r.max_band * (k if r.column in LATLON else 1.0) for r in rs)
    return dev, band


def table(evaluated, which):
    head = "| case | " + " | ".join(f"{g} ({u}): deviation / spread" for g, u in SHOWN) + " | all outputs |"
    rows = [head, "|" + "---|" * (len(SHOWN) + 2)]
    for r in evaluated:
        res = getattr(r, which) if which in ("full", "core") else compare_case(r.rec, r.raw_ref, False)
        re_ft = r.setup.params.earth.re_ft
        cells = []
        for g, _ in SHOWN:
            dev, band = _group(res, g, re_ft)
            cells.append("–" if dev is None else f"{_g(dev)} / {_g(band)}")
        bad = [f"{c.column} {c.max_dev:.2g} (margin {c.margin_at_max:.2g})" for c in res.values() if not c.passed]
        verdict = f"pass ({len(res)} outputs)" if not bad else "outside: " + "; ".join(bad)
        rows.append(f"| {r.setup.number} | " + " | ".join(cells) + f" | {verdict} |")
    return "\n".join(rows)


def main():
    from dataclasses import dataclass

    from .reference import load_reference

    @dataclass
    class _R:
        setup: object
        rec: object
        run_time_s: float
        full: dict
        core: dict
        raw_ref: object

    ev = []
    for n in CASE_NUMBERS:
        r = evaluate(n)
        ev.append(_R(r.setup, r.rec, r.run_time_s, r.full, r.core, load_reference(n)))
    print("### Full envelope (all reference sims)\n")
    print(table(ev, "full"))
    print("\n### Without the flagged sims (compare.OUTLIERS)\n")
    print(table(ev, "core"))
    print("\n### Columns as the sims wrote them (no completion by identities)\n")
    print(table(ev, "raw"))
    print("\n### Run time (RK4, 0.005 s step, 6000 steps; numba compile excluded)\n")
    print("| case | " + " | ".join(str(r.setup.number) for r in ev) + " |")
    print("|" + "---|" * (len(ev) + 1))
    print("| s | " + " | ".join(f"{r.run_time_s:.3f}" for r in ev) + " |")
    print(f"\n({platform.processor() or platform.machine()}, Python {platform.python_version()})")


if __name__ == "__main__":
    main()
