"""Benchmark suite settings (``make bench``; quick subset: ``SHEARNET_BENCH_QUICK=1 make bench``).

Every benchmark stores its measured numbers in ``benchmark.extra_info`` (pytest-benchmark's
JSON, ``benchmarks/results.json``); ``benchmarks/summarize.py`` turns them into the tables and
figures of docs/benchmarks.md. The machine load and the commit are stored with the results.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _provenance():
    try:
        import _scenes

        return {**_scenes.provenance(), "quick": _scenes.QUICK}
    except Exception as exc:  # pragma: no cover - provenance is best effort
        return {"error": repr(exc)}


#: the engine is imported once per session: its commit is the one at the start
_START = _provenance()


def pytest_benchmark_update_json(config, benchmarks, output_json):
    end = _provenance()
    output_json["shearnet"] = {**_START, "loadavg_1min": end.get("loadavg_1min"),
                               "loadavg_1min_start": _START.get("loadavg_1min")}
