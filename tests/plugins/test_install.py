"""`pip install plugins/<each>` into a fresh virtual environment makes the plugin appear in
`shearnet plugins` and usable from a TOML config; uninstalling makes it disappear.

The fresh venv is offline-safe and fast: it has no packages of its own; a ``.pth`` file
adds a *filtered view* of this venv's site-packages (symlinks to shearnet and its
dependencies, without any plugin distribution), and the plugins are installed with
``--no-deps`` from copies of their source trees, all in one pip call. The build runs
without isolation when setuptools can build wheels offline, else with pip's isolated build
(needs the package index; skipped if unreachable). About 45 s.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PLUGINS = sorted(p.parent for p in (ROOT / "plugins").glob("*/pyproject.toml"))
PROBE = Path(__file__).with_name("fresh_venv_probe.py")
#: a plugin distribution's files in site-packages (the core's are shearnet-0.1.0 / shearnet_0_1_0)
PLUGIN_FILE = re.compile(r"shearnet[-_][A-Za-z]")


def project(plugin: Path) -> dict:
    return tomllib.loads((plugin / "pyproject.toml").read_text())["project"]


def run(cmd, env):
    return subprocess.run([str(c) for c in cmd], env=env, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory):
    base = tmp_path_factory.mktemp("fresh")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    view = base / "deps"
    view.mkdir()
    for entry in Path(sysconfig.get_paths()["purelib"]).iterdir():
        if not PLUGIN_FILE.search(entry.name):
            (view / entry.name).symlink_to(entry)
    # processed before the other .pth files ('0' < '_') and runs the editable shearnet finder
    (site / "00-shearnet-deps.pth").write_text(f"import site; site.addsitedir({str(view)!r})\n")
    env = {k: v for k, v in os.environ.items() if k not in ("SHEARNET_DISABLE_PLUGIN_AUTOLOAD", "PYTHONPATH")}
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return py, base, env


def probe(py, env, *args):
    r = run([py, PROBE, *args], env)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def pip(py, env, *args):
    return run([sys.executable, "-m", "pip", "--python", py, *args], env)


def test_each_plugin_installs_lists_runs_and_uninstalls(fresh_venv, tmp_path):
    py, base, env = fresh_venv
    dists = {project(p)["name"]: p for p in PLUGINS}
    assert {"shearnet-igraph", "shearnet-cohesion", "shearnet-adaptive"} <= set(dists)
    before = probe(py, env, "list")
    assert not {e[2] for e in before["entries"]} & set(dists), "plugins visible before installing"
    assert before["table"].count(" shearnet ") >= 10 and not any(d in before["table"] for d in dists)

    copies = []
    for name, plugin in dists.items():
        dst = tmp_path / plugin.name
        shutil.copytree(plugin, dst, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
        copies.append(dst)
    r = pip(py, env, "install", "--no-deps", "--no-index", "--no-build-isolation", "-q", *copies)
    if r.returncode != 0:  # setuptools here cannot build wheels offline (no `wheel`): isolated build
        r = pip(py, env, "install", "--no-deps", "-q", *copies)
        if r.returncode != 0 and re.search(r"connection|resolve|network|No matching distribution", r.stderr, re.I):
            pytest.skip("cannot build the plugins offline and the package index is unreachable")
    assert r.returncode == 0, r.stderr
    try:
        after = probe(py, env, "list")
        mine: dict[str, list[tuple[str, str]]] = {d: [] for d in dists}
        for kind, name, src, ver in after["entries"]:
            if src in dists:
                assert ver == project(dists[src])["version"], (name, src, ver)
                mine[src].append((kind, name))
        assert all(mine.values()), f"installed plugins registering nothing: {mine}"
        for dist, models in mine.items():
            for kind, name in models:
                row = [ln for ln in after["table"].splitlines() if f" {name} " in ln and f" {kind} " in ln]
                assert row and dist in row[0] and project(dists[dist])["version"] in row[0], (dist, after["table"])
        used = probe(py, env, "use", tmp_path, *dists)
        expected = {(k, n) for models in mine.values() for k, n in models}
        assert {tuple(u) for u in used} == expected
    finally:
        r = pip(py, env, "uninstall", "-y", "-q", *dists)
        assert r.returncode == 0, r.stderr
    keys = [f"{k}:{n}" for models in mine.values() for k, n in models]
    gone = probe(py, env, "list", *keys)
    assert not {e[2] for e in gone["entries"]} & set(dists)
    assert not any(d in gone["table"] for d in dists)
    for key in keys:  # a config naming it now fails with a clear message listing what is available
        kind, name = key.split(":")
        msg = gone["errors"][key]
        assert f"unknown {kind.replace('_', ' ')} {name!r}" in msg and "available:" in msg, msg
