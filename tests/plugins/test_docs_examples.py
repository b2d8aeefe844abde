"""docs/plugins.md stays true: every code block marked ``<!-- file: PATH -->`` is that file
verbatim, the user-subclassing example runs, and the blocks marked ``<!-- run -->`` execute (in
order, in one namespace: one example per interface, writer, analyser and trigger)."""
from __future__ import annotations

import re
import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "plugins.md"
BLOCK = re.compile(r"<!-- (file: (?P<path>\S+)|run) -->\n```\w*\n(?P<code>.*?)```", re.S)


def blocks(kind: str):
    text = DOC.read_text()
    out = [(m.group("path"), m.group("code")) for m in BLOCK.finditer(text)]
    return [b for b in out if (b[0] is not None) == (kind == "file")]


@pytest.mark.parametrize("path,code", blocks("file"), ids=[p for p, _ in blocks("file")])
def test_docs_show_the_files_verbatim(path, code):
    assert (ROOT / path).read_text() == code, f"docs/plugins.md is out of date for {path}"


def test_user_subclass_example_runs(capsys):
    ns = runpy.run_path(str(ROOT / "examples" / "user_subclass.py"), run_name="user_subclass_test")
    sim, smp = ns["main"]()
    out = capsys.readouterr().out
    assert "viscosity" in out and "brush pressure" in out
    brush = sim.forces[0]
    assert type(brush).__name__ == "Brush" and "brush" in smp.stress
    # the script-defined law acted: repulsive brush forces give a positive brush pressure
    s = smp.stress["brush"]
    assert -(s[0] + s[4] + s[5]) / 3 > 0
    # and it honours the Configurable contract without being registered anywhere
    assert type(brush).from_params(brush.params()) == brush


@pytest.mark.entry_points
def test_docs_snippets_run(monkeypatch):
    """The ``<!-- run -->`` blocks run in order in one namespace, as a reader would paste them
    (the first defines the shared scene)."""
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    monkeypatch.delitem(sys.modules, "user_subclass", raising=False)
    codes = [c for _, c in blocks("run")]
    assert len(codes) >= 8
    ns = {"__name__": "docs_snippet"}
    for k, code in enumerate(codes):
        exec(compile(code, f"{DOC} (run block {k + 1})", "exec"), ns)
