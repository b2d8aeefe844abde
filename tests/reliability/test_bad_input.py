"""Bad input (issue 5, item 4): one clear message, exit status 2, no traceback, nothing
written — every case of ``cases.py``, through the CLI in this process; and the table of
``docs/reliability.md`` is exactly what the code prints now."""
from __future__ import annotations

import pytest

from . import cases as C

OUTCOMES: dict[str, C.Outcome] = {}


def test_there_are_enough_cases_and_every_issue_class_is_covered():
    assert len(C.CASES) >= 30
    assert len({c.id for c in C.CASES}) == len(C.CASES)
    classes = " | ".join(c.klass for c in C.CASES)
    for needed in ("unknown TOML section", "misspelt TOML key", "misspelt LF_DEM key", "wrong type",
                   "φ outside (0, 0.74)", "φ above what the packer reaches", "N < 2", "non-positive rate",
                   "NaN rate", "non-positive strain", "NaN strain", "size ratio ≤ 0", "δ ≤ 0", "μ < 0", "kn ≤ 0",
                   "kt ≤ 0", "unknown model name", "unknown backend name", "missing configuration file",
                   "column count", "particle outside the box", "NaN coordinate", "overlap beyond the tolerance",
                   "existing output without --overwrite", "second writer on the same file",
                   "resume: incompatible version", "resume: different config"):
        assert needed in classes, needed


@pytest.mark.parametrize("case", C.CASES, ids=[c.id for c in C.CASES])
def test_bad_input_gives_one_clear_message_and_writes_nothing(case, tmp_path, capsys):
    o = C.run_case(case, tmp_path, capsys)
    OUTCOMES[case.id] = o
    assert o.code == 2, (o.code, o.stderr, o.stdout)
    assert "Traceback" not in o.stderr + o.stdout
    lines = o.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("shearnet: error: "), o.stderr
    assert case.expect.replace("{d}", "<dir>") in o.message, o.message
    assert o.changed == [], f"files created, modified or deleted: {o.changed}"
    assert not (tmp_path / "out.h5").exists() or case.prepare is not None


def test_doc_table_matches_the_messages(tmp_path):
    """docs/reliability.md lists every case with the exact message (regenerate with
    ``python -m tests.reliability.cases --write-doc``)."""
    missing = [c for c in C.CASES if c.id not in OUTCOMES]
    if missing:  # run alone (-k): compute the missing outcomes
        OUTCOMES.update(C.run_all_captured(tmp_path, missing))
    doc = C.doc_table()
    assert doc is not None, "docs/reliability.md has no generated bad-input table"
    want = C.table(OUTCOMES)
    if doc != want:
        old, new = doc.splitlines(), want.splitlines()
        diff = [f"doc: {a}\nnow: {b}" for a, b in zip(old, new) if a != b][:3]
        pytest.fail("docs/reliability.md is out of date (python -m tests.reliability.cases --write-doc):\n"
                    + "\n".join(diff) + (f"\n({len(old)} vs {len(new)} lines)" if len(old) != len(new) else ""))
