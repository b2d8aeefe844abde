"""Two studies side by side at the state points they share: what one numerical choice changes.

    .venv/bin/python study/compare.py study/data/paper_lfdem_rule study/data/paper_kt_half   # the step rule
    .venv/bin/python study/compare.py study/data/paper_kt_half study/data/kt_pilot           # kt = kn/2 → "auto"

Both are sweep folders or their compact copies. Points are matched by their index rows' (φ, γ̇,
seed), whatever their part labels (``ktauto_phi0.5600_rate0.025_s1`` matches
``paper_phi0.5600_rate0.025_s1``; shown as ``shearnet.sweep.spec.point_id`` without the label).
For every shared point: η_r and ⟨Z⟩ with their block errors,
⟨n⟩, ⟨f_3⟩, steps and wall seconds per unit strain, and the difference in units of the combined
error, z = (b − a)/√(σ_a² + σ_b²).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from shearnet.errors import ConfigError
from shearnet.sweep.driver import read_index
from shearnet.sweep.point import per_simulated_strain
from shearnet.sweep.spec import point_id

#: (key in the result's averages, column title, error key or None)
COLUMNS = (("viscosity", "η_r", "viscosity_err"), ("Z", "⟨Z⟩", "Z_err"), ("n", "⟨n⟩", None), ("f3", "⟨f_3⟩", None))


def finished_by_state_point(folder: str | Path) -> dict[str, dict]:
    """``{point_id(φ, γ̇, seed): index row}`` of the folder's finished points (label dropped)."""
    return {point_id(r["phi"], r["rate"], r["seed"]): r for r in read_index(folder)["points"]
            if r.get("status") == "done" and r.get("strain_reached")}


def _per_strain(r: dict, key: str) -> float:
    # per unit of the strain the recorded runs simulated: a continued run file reaches more
    # strain than its recorded steps and wall time paid for
    v = per_simulated_strain(r, key)
    return math.nan if v is None else v


def compare(a_by: dict[str, dict], b_by: dict[str, dict]) -> list[dict]:
    """One row per shared state point (:func:`finished_by_state_point` of each folder): for each
    column its two values (a, b), and z where errors exist."""
    rows = []
    for sp in sorted(set(a_by) & set(b_by)):
        a, b = a_by[sp], b_by[sp]
        row = {"id": sp, "steps": (_per_strain(a, "steps"), _per_strain(b, "steps")),
               "wall": (_per_strain(a, "wall"), _per_strain(b, "wall"))}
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
    head = ["point"] + [f"{t} a → b (z)" if e else f"{t} a → b" for _, t, e in COLUMNS]
    head += ["steps / strain a → b", "wall s / strain a → b"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["id"]]
        for key, _, err in COLUMNS:
            va, vb = r[key]
            cells.append(f"{va:.3g} → {vb:.3g}" + (f" ({r[key + '_z']:+.1f})" if err else ""))
        cells += [f"{r['steps'][0]:.0f} → {r['steps'][1]:.0f}", f"{r['wall'][0]:.0f} → {r['wall'][1]:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="sweep folder (or compact copy): the reference study")
    ap.add_argument("b", type=Path, help="sweep folder (or compact copy): the study with one choice changed")
    args = ap.parse_args(argv)
    try:
        rows = compare(finished_by_state_point(args.a), finished_by_state_point(args.b))
    except ConfigError as exc:
        ap.error(str(exc))
    if not rows:
        ap.exit(1, f"error: no state point finished in both {args.a} and {args.b}\n")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
