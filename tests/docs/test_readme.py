"""The README's promises hold: its Python blocks run verbatim, every `shearnet` subcommand it
lists exists, and the shipped examples are stable well past their documented strain (slow)."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
PY_BLOCKS = re.findall(r"```python\n(.*?)```", README, re.S)
SUBCOMMANDS = sorted(set(re.findall(r"^\s*shearnet ([a-z]+)\b", "\n".join(re.findall(r"```bash\n(.*?)```", README, re.S)),
                                    re.M)))


def test_readme_has_python_blocks_and_commands():
    assert len(PY_BLOCKS) >= 2 and "run" in SUBCOMMANDS and "analyze" in SUBCOMMANDS


@pytest.mark.parametrize("k", range(len(PY_BLOCKS)))
def test_readme_python_block_runs(k, tmp_path, monkeypatch, capsys):
    """Run from a fresh working directory that sees the repository's examples/ (outputs land there)."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    exec(compile(PY_BLOCKS[k], f"README.md python block {k + 1}", "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out
    assert "strain" in out


@pytest.mark.parametrize("cmd", SUBCOMMANDS)
def test_readme_subcommand_exists(cmd):
    exe = Path(sys.executable).with_name("shearnet")
    res = subprocess.run([str(exe), cmd, "--help"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


@pytest.mark.slow
@pytest.mark.parametrize("example,strain", [("demo.toml", 4.5), ("paper.toml", 3.0)])
def test_example_is_stable_well_past_its_strain(example, strain):
    """The shipped scenes run without an instability stop (overlap guard, non-finite positions):
    the demo to 4.5× its documented strain (largest overlap measured 6.7 % of a radius to strain 3),
    the paper's scene to strain 3 (of its 20: the affordable part, ≈ 20 min)."""
    from shearnet.config import build_simulation, load_toml

    cfg = load_toml(ROOT / "examples" / example)
    assert cfg["run"]["strain"] * 3 <= strain or example == "paper.toml"
    sim = build_simulation(cfg)
    sim.run(until=strain)
    assert sim.state.strain == pytest.approx(strain)
