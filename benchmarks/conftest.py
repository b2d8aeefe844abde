"""Benchmark suite settings (``make bench``; quick subset: ``SHEARNET_BENCH_QUICK=1 make bench``).

Every benchmark stores its measured numbers in ``benchmark.extra_info`` (pytest-benchmark's
JSON, ``benchmarks/results.json``); ``benchmarks/summarize.py`` turns them into the tables and
figures of docs/benchmarks.md. The machine load and the commit are stored with the results.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def pytest_benchmark_update_json(config, benchmarks, output_json):
    try:
        import _scenes

        output_json["shearnet"] = {**_scenes.provenance(), "quick": _scenes.QUICK}
    except Exception as exc:  # pragma: no cover - provenance is best effort
        output_json["shearnet"] = {"error": repr(exc)}
