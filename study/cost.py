"""What a study has cost so far, from the result records of its points (compact copies suffice).

    .venv/bin/python study/cost.py study/data/paper

Per finished point: strain, steps, steps per unit strain (the engine's step rule: independent of
the machine's load), wall time of the simulation per unit strain (it depends on the load: the
sweep's points share the cores with each other and with whatever else runs), η_r and ⟨Z⟩; then
the totals, split at ⟨Z⟩ = THICK_Z into unthickened and thickened points (docs/study.md §4).
"""
from __future__ import annotations

import sys
from pathlib import Path

from shearnet.sweep.point import finished_results, simulated_strain

#: ⟨Z⟩ above which a point counts as thickened in the totals (the paper's ⟨Z⟩ ≈ 3 after the jump)
THICK_Z = 2.0


def point_costs(folder: Path) -> list[dict]:
    """One row per point whose result says done: id, strain, steps, wall (s), viscosity, Z."""
    rows = []
    for r in finished_results(folder).values():
        a = r.get("averages", {})
        # strain: what the recorded runs simulated (their steps and wall time), not what the file reached
        rows.append({"id": r["id"], "strain": simulated_strain(r), "steps": int(r.get("steps", 0)),
                     "wall": float(r.get("wall", 0.0)), "eta": a.get("viscosity"), "Z": a.get("Z")})
    return rows


def totals(rows: list[dict]) -> dict[str, dict]:
    """Sums over the unthickened, thickened and all points: points, strain, steps, wall (s)."""
    out = {}
    for name, sel in (("unthickened", lambda r: (r["Z"] or 0) < THICK_Z), ("thickened", lambda r: (r["Z"] or 0) >= THICK_Z),
                      ("all", lambda r: True)):
        rs = [r for r in rows if sel(r)]
        out[name] = {"points": len(rs), "strain": sum(r["strain"] for r in rs), "steps": sum(r["steps"] for r in rs),
                     "wall": sum(r["wall"] for r in rs)}
    return out


def markdown(rows: list[dict]) -> str:
    lines = ["| point | strain run | steps | steps / strain | wall s / strain | η_r | ⟨Z⟩ |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['id']} | {r['strain']:g} | {r['steps']} | {r['steps'] / r['strain']:.0f} | "
                     f"{r['wall'] / r['strain']:.0f} | {r['eta']:.3g} | {r['Z']:.3g} |")
    lines += ["", "| points | n | strain run | steps | steps / strain | wall h | wall s / strain |", "|---|---|---|---|---|---|---|"]
    for name, t in totals(rows).items():
        if t["points"]:
            lines.append(f"| {name} | {t['points']} | {t['strain']:g} | {t['steps']} | {t['steps'] / t['strain']:.0f} | "
                         f"{t['wall'] / 3600:.2f} | {t['wall'] / t['strain']:.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or not (Path(argv[0]) / "points").is_dir():
        print("usage: study/cost.py SWEEP_DIR (a sweep folder or its compact copy, with points/)", file=sys.stderr)
        return 2
    rows = point_costs(Path(argv[0]))
    if not rows:
        print(f"error: no finished point in {argv[0]}/points", file=sys.stderr)
        return 1
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
