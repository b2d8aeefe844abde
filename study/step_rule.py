"""What LF_DEM's step rule alone changes: the points two studies share, side by side.

    .venv/bin/python study/step_rule.py study/data/paper_lfdem_rule study/data/paper

The first folder ran with the rule alone (`error_tol = 0`), the second with the stability
control (docs/physics.md "Time-step convergence"); both are sweep folders or their compact
copies. For every point id in both: η_r and ⟨Z⟩ with their block errors, ⟨n⟩, ⟨f_3⟩, steps per
unit strain, and the difference in units of the combined error, z = (b − a)/√(σ_a² + σ_b²).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from shearnet.sweep.point import finished_results

#: (key in the result's averages, column title, error key or None)
COLUMNS = (("viscosity", "η_r", "viscosity_err"), ("Z", "⟨Z⟩", "Z_err"), ("n", "⟨n⟩", None), ("f3", "⟨f_3⟩", None))


def compare(rule: dict[str, dict], control: dict[str, dict]) -> list[dict]:
    """One row per shared point: for each column its two values, and z where errors exist."""
    rows = []
    for pid in sorted(set(rule) & set(control)):
        a, b = rule[pid], control[pid]
        row = {"id": pid, "steps": (a["steps"] / a["strain_reached"], b["steps"] / b["strain_reached"])}
        for key, _, err in COLUMNS:
            va, vb = a["averages"].get(key, math.nan), b["averages"].get(key, math.nan)
            row[key] = (va, vb)
            if err is not None:
                ea, eb = a["averages"].get(err, math.nan), b["averages"].get(err, math.nan)
                s = math.hypot(ea, eb)
                row[key + "_z"] = (vb - va) / s if s > 0 else math.nan
        rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    head = ["point"] + [f"{t} rule → control (z)" if e else f"{t} rule → control" for _, t, e in COLUMNS]
    lines = ["| " + " | ".join(head + ["steps / strain rule → control"]) + " |", "|" + "---|" * (len(head) + 1)]
    for r in rows:
        cells = [r["id"]]
        for key, _, err in COLUMNS:
            va, vb = r[key]
            cells.append(f"{va:.3g} → {vb:.3g}" + (f" ({r[key + '_z']:+.1f})" if err else ""))
        cells.append(f"{r['steps'][0]:.0f} → {r['steps'][1]:.0f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rule", type=Path, help="sweep folder (or compact copy) run with the rule alone")
    ap.add_argument("control", type=Path, help="sweep folder (or compact copy) run with the stability control")
    args = ap.parse_args(argv)
    for folder in (args.rule, args.control):
        if not (folder / "points").is_dir():
            ap.error(f"{folder} has no points/ folder: give a sweep folder or its compact copy")
    rows = compare(finished_results(args.rule), finished_results(args.control))
    if not rows:
        ap.exit(1, f"error: no point finished in both {args.rule} and {args.control}\n")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
