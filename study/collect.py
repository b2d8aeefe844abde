"""Collect the reduced study: per-point cost, study/reduced_points.csv and docs/figures/*.png.

    .venv/bin/python study/collect.py [runs/reduced]

Reads finished points and the flushed data of running ones (labelled partial in every figure).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from shearnet.sweep.point import paths, read_json

ROOT = Path(__file__).resolve().parents[1]


def cost_table(out: Path) -> list[dict]:
    """Measured wall time per unit strain of every point that has run (this machine, 1 worker)."""
    rows = []
    for task in sorted((out / "points").glob("*.task.json")):
        pid = task.name[: -len(".task.json")]
        p = paths(out, pid)
        res = read_json(p["result"]) or {}
        prog = read_json(p["progress"]) or {}
        if res.get("status") == "done" and res.get("sim_wall_last"):
            rows.append({"id": pid, "state": "done", "strain": res["strain_reached"],
                         "s_per_strain": res["sim_wall_last"] / max(res["sim_strain_last"], 1e-9)})
        elif prog and prog.get("time", 0) > res.get("finished_at", 0):
            start = res.get("strain_reached", 0.0) if res.get("status") == "interrupted" else 0.0
            ds = prog["strain"] - start
            if ds > 0:
                rows.append({"id": pid, "state": "running", "strain": prog["strain"],
                             "s_per_strain": prog["wall"] / ds, "age_s": time.time() - prog["time"]})
    return rows


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "runs" / "reduced"
    for r in cost_table(out):
        print(f"{r['id']:28s} {r['state']:8s} strain {r['strain']:6.3f}  {r['s_per_strain'] / 60:6.1f} min per unit strain")
    from shearnet.cli import main as cli

    return cli(["figures", str(out), "--out", str(ROOT / "docs" / "figures"), "--formats", "png", "--dpi", "80",
                "--csv", str(ROOT / "study" / "reduced_points.csv"), "--min-frames", "20"])


if __name__ == "__main__":
    sys.exit(main())
