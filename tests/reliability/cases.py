"""The bad-input cases of issue 5 (item 4): each is a CLI call that must fail with one clear
message, exit status 2, no traceback, and leave its directory untouched.

The table in ``docs/reliability.md`` (section *Bad input*) is generated from these cases:
``python -m tests.reliability.cases --write-doc`` rewrites it; ``test_bad_input.py`` checks
that the document matches what the code prints now.
"""
from __future__ import annotations

import hashlib
import re
import shutil
import socket
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import h5py
import numpy as np

# ---------------------------------------------------------------------------------- inputs
#: a valid TOML scene (small and fast); cases replace one line or add one
BASE_TOML = """\
[system]
N = 30
phi = 0.5
seed = 2

[flow]
rate = 0.1
unit = "cl"

[contact]
model = "critical_load"
mu = 1.0
kn = "50000h"
kt = "25000h"

[run]
strain = 0.02
checkpoint_interval = 0.01

[analysis]
network = false
"""

#: a valid LF_DEM parameter file
BASE_PARAMS = """\
/* LF_DEM parameters (critical load) */
lubrication_model = tangential;
friction_model = 2;
kn = 50000h;
kt = 25000h;
time_end = 0.02h;
time_interval_output_data = 0.01h;
time_interval_output_config = 0.01h;
"""


def base_dat() -> str:
    """A valid LF_DEM text configuration (N = 30, φ = 0.5), deterministic."""
    from shearnet.io.lfdem.config import Configuration, write_dat
    from shearnet.packing import random_packing

    global _DAT
    if _DAT is None:
        import tempfile

        pk = random_packing(30, 0.5, 2)
        with tempfile.TemporaryDirectory() as d:
            write_dat(Configuration(pk.positions, pk.radii, pk.box), Path(d) / "c.dat")
            _DAT = (Path(d) / "c.dat").read_text()
    return _DAT


_DAT: str | None = None


def _edit(base: str, replace: dict[str, str] | None, add: str) -> str:
    """``base`` with whole lines replaced (``{"phi = 0.5": "phi = 0.8"}``) and text added."""
    s = base
    for old, new in (replace or {}).items():
        assert old in s, old
        s = s.replace(old, new)
    return s + add


def toml(replace: dict[str, str] | None = None, add: str = "") -> str:
    """BASE_TOML edited (see ``_edit``)."""
    return _edit(BASE_TOML, replace, add)


def params(replace: dict[str, str] | None = None, add: str = "") -> str:
    """BASE_PARAMS edited (see ``_edit``)."""
    return _edit(BASE_PARAMS, replace, add)


def dat_lines() -> list[str]:
    return base_dat().splitlines()


def dat_edit(line: int, fn: Callable[[list[str]], list[str]]) -> Callable[[], str]:
    """A .dat whose particle line ``line`` (0 = first particle) is rewritten by ``fn(fields)``."""

    def make() -> str:
        lines = dat_lines()
        k = 2 + line
        lines[k] = " ".join(fn(lines[k].split()))
        return "\n".join(lines) + "\n"

    return make


def _box() -> float:
    return float(dat_lines()[1].split()[4])


# ------------------------------------------------------------------------------ run files
def make_run_file(path: Path) -> None:
    """A small complete run (with checkpoints) of BASE_TOML, made once and copied."""
    global _RUN
    if _RUN is None or not _RUN.exists():
        import tempfile

        from shearnet.config import load_toml
        from shearnet.runner import run_config

        import atexit

        d = Path(tempfile.mkdtemp(prefix="shearnet-cases-"))
        atexit.register(shutil.rmtree, d, True)
        (d / "base.toml").write_text(BASE_TOML)
        run_config(load_toml(d / "base.toml"), d / "run.h5")
        _RUN = d / "run.h5"
    shutil.copyfile(_RUN, path)


_RUN: Path | None = None


def prep_run(name: str = "run.h5") -> Callable[[Path], None]:
    def prep(d: Path) -> None:
        make_run_file(d / name)

    return prep


def prep_version(d: Path) -> None:
    make_run_file(d / "run.h5")
    with h5py.File(d / "run.h5", "r+") as f:
        f.attrs.modify("format_version", 99)


def prep_no_checkpoint(d: Path) -> None:
    """A run file whose writer died before its first checkpoint (samples only)."""
    from shearnet.config import default_config, merge
    from shearnet.io.hdf5 import RunWriter

    cfg = merge(default_config(), {})
    w = RunWriter(d / "run.h5", config=cfg, radius=np.ones(30), box=(8.0, 8.0, 8.0), phi=0.5,
                  force_unit="cl", rate_in_force_units=0.1)
    w.close()


def prep_not_a_run(d: Path) -> None:
    with h5py.File(d / "run.h5", "w") as f:
        f["x"] = np.arange(3)


def prep_locked(name: str, with_file: bool = True) -> Callable[[Path], None]:
    """``name`` held by a live writer: a lock file naming this (live) test process."""

    def prep(d: Path) -> None:
        from shearnet.io.hdf5 import RunLock

        if with_file:
            make_run_file(d / name)
        RunLock(d / name).acquire(d / name)  # written with our PID, host and start time

    return prep


def prep_existing(name: str = "out.h5", text: str = "precious results\n") -> Callable[[Path], None]:
    def prep(d: Path) -> None:
        (d / name).write_text(text)

    return prep


# ---------------------------------------------------------------------------------- cases
@dataclass
class Case:
    id: str
    klass: str  # the bad-input class (first column of the doc table)
    argv: list[str]  # "{d}" is the case's directory
    expect: str  # a part of the message that must be there
    files: dict[str, str | Callable[[], str]] = field(default_factory=dict)
    prepare: Callable[[Path], None] | None = None


def _run(*extra: str) -> list[str]:
    return ["run", "{d}/c.toml", "--out", "{d}/out.h5", "--quiet", *extra]


def _lfdem(conf: str = "c.dat", par: str = "p.txt", rate: str = "0.1cl") -> list[str]:
    return ["lfdem", f"-r={rate}", f"{{d}}/{conf}", f"{{d}}/{par}", "--out", "{d}/out.h5", "--quiet"]


def _t(case_id, klass, expect, text=None, argv=None, **kw) -> Case:
    files = {"c.toml": text if text is not None else BASE_TOML}
    files.update(kw.pop("files", {}))
    return Case(case_id, klass, argv or _run(), expect, files, **kw)


def _l(case_id, klass, expect, par=None, dat=None, argv=None, **kw) -> Case:
    files = {"p.txt": par if par is not None else BASE_PARAMS, "c.dat": dat if dat is not None else base_dat}
    return Case(case_id, klass, argv or _lfdem(), expect, files, **kw)


CASES: list[Case] = [
    # --- TOML configuration: keys ---
    _t("toml-unknown-section", "unknown TOML section", "unknown section [sytem] (did you mean 'system'?)",
       toml({"[system]": "[sytem]"})),
    _t("toml-misspelt-key", "misspelt TOML key", "unknown key 'phii' in [system] (did you mean 'phi'?)",
       toml({"phi = 0.5": "phii = 0.5"})),
    _t("toml-misspelt-run-key", "misspelt TOML key",
       "unknown key 'checkpoint_intervall' in [run] (did you mean 'checkpoint_interval'?)",
       toml({"checkpoint_interval = 0.01": "checkpoint_intervall = 0.01"})),
    _t("toml-misspelt-model-param", "misspelt model parameter",
       "[contact] model 'critical_load': unknown parameter 'muu' for ContactModel 'critical_load' (did you mean 'mu'?)",
       toml({"mu = 1.0": "muu = 1.0"})),
    _t("toml-syntax", "malformed TOML file", "not valid TOML", toml({"phi = 0.5": "phi = = 0.5"})),
    _t("toml-missing", "missing configuration file", "does not exist", files={"c.toml": None}),
    # --- TOML: types ---
    _t("toml-type-N", "wrong type", "[system] N must be int, got '30'", toml({"N = 30": 'N = "30"'})),
    _t("toml-type-N-float", "wrong type", "[system] N must be int, got 30.5", toml({"N = 30": "N = 30.5"})),
    _t("toml-type-phi", "wrong type", "[system] phi must be int or float, got 'half'",
       toml({"phi = 0.5": 'phi = "half"'})),
    _t("toml-type-bool", "wrong type", "[analysis] network must be bool, got 1",
       toml({"network = false": "network = 1"})),
    _t("toml-type-mu", "wrong type", "parameter mu must be a number, got 'high'", toml({"mu = 1.0": 'mu = "high"'})),
    _t("toml-type-section", "wrong type", "[run] must be a table",
       "run = 1\n" + toml({"[run]\nstrain = 0.02\ncheckpoint_interval = 0.01\n": ""})),
    # --- TOML: ranges ---
    _t("phi-zero", "φ outside (0, 0.74)", "[system] phi must be > 0, got 0.0", toml({"phi = 0.5": "phi = 0.0"})),
    _t("phi-high", "φ outside (0, 0.74)", "[system] phi must be < 0.74, got 0.8", toml({"phi = 0.5": "phi = 0.8"})),
    _t("phi-unreachable", "φ above what the packer reaches", "above what the random packer can reach",
       toml({"phi = 0.5": "phi = 0.66"})),
    _t("N-one", "N < 2", "[system] N must be >= 2, got 1", toml({"N = 30": "N = 1"})),
    _t("N-negative", "N < 2", "[system] N must be >= 2, got -5", toml({"N = 30": "N = -5"})),
    _t("rate-zero", "non-positive rate", "[flow] rate must be > 0, got 0", toml({"rate = 0.1": "rate = 0"})),
    _t("rate-negative", "non-positive rate", "[flow] rate must be > 0, got -0.1", toml({"rate = 0.1": "rate = -0.1"})),
    _t("rate-nan", "NaN rate", "[flow] rate must be finite, got nan", toml({"rate = 0.1": "rate = nan"})),
    _t("strain-zero", "non-positive strain", "[run] strain must be > 0, got 0.0",
       toml({"strain = 0.02": "strain = 0.0"})),
    _t("strain-nan", "NaN strain", "[run] strain must be finite, got nan", toml({"strain = 0.02": "strain = nan"})),
    _t("interval-negative", "non-positive strain interval", "[run] checkpoint_interval must be > 0, got -0.1",
       toml({"checkpoint_interval = 0.01": "checkpoint_interval = -0.1"})),
    _t("size-ratio-zero", "size ratio ≤ 0", "[system] size_ratio must be > 0, got 0",
       toml({"seed = 2\n": "seed = 2\nsize_ratio = 0\n"})),
    _t("delta-zero", "δ ≤ 0", "[hydro] delta must be > 0, got 0.0", toml(add="\n[hydro]\ndelta = 0.0\n")),
    _t("mu-negative", "μ < 0", "[contact] model 'critical_load': friction coefficient mu must be >= 0 (or inf), got -1.0",
       toml({"mu = 1.0": "mu = -1.0"})),
    _t("kn-zero", "kn ≤ 0", "[contact] kn must be a positive finite number, got 0.0",
       toml({'kn = "50000h"': "kn = 0"})),
    _t("kt-negative", "kt ≤ 0", "[contact] kt must be a positive finite number, got -25000.0",
       toml({'kt = "25000h"': 'kt = "-25000h"'})),
    _t("kn-garbage", "wrong type", "kn: expected a number with an optional unit suffix",
       toml({'kn = "50000h"': 'kn = "lots"'})),
    # --- names ---
    _t("unknown-contact-model", "unknown model name",
       "unknown force model 'critical-load' (did you mean 'critical_load'?); available: coulomb, critical_load, "
       "frictionless, repulsion", toml({'model = "critical_load"': 'model = "critical-load"'})),
    _t("unknown-solver", "unknown model name", "unknown solver 'pcg' (did you mean 'cg'?); available: cg, dense",
       toml(add='\n[solver]\nname = "pcg"\n')),
    _t("unknown-integrator", "unknown model name", "unknown integrator 'rk4'; available: euler, predictor_corrector",
       toml(add='\n[integrator]\nmethod = "rk4"\n')),
    _t("unknown-backend", "unknown backend name",
       "unknown graph backend 'networks' (did you mean 'networkx'?); available: networkx, numba",
       toml({"network = false": 'network = true\nbackend = "networks"'})),
    _t("unknown-lubrication", "unknown model name",
       "[hydro] lubrication must be one of 'none', 'normal', 'tangential', got 'tangental' (did you mean 'tangential'?)",
       toml(add='\n[hydro]\nlubrication = "tangental"\n')),
    # --- command line ---
    _t("cli-phi", "φ outside (0, 0.74)", "command line: [system] phi must be < 0.74, got 0.9",
       argv=_run("--phi", "0.9")),
    _t("cli-n", "N < 2", "command line: [system] N must be >= 2, got 1", argv=_run("--n", "1")),
    _t("cli-strain", "non-positive strain", "command line: [run] strain must be > 0, got -1.0",
       argv=_run("--strain", "-1")),
    # --- LF_DEM parameter files ---
    _l("lfdem-misspelt-key", "misspelt LF_DEM key", "unknown LF_DEM parameter 'lub_max_gapp' (did you mean 'lub_max_gap'?)",
       params(add="lub_max_gapp = 0.5;\n")),
    _l("lfdem-missing-semicolon", "malformed LF_DEM parameter file",
       "p.txt:4: missing ';' at the end of the statement 'kn = 50000h'", params({"kn = 50000h;": "kn = 50000h"})),
    _l("lfdem-kn-negative", "kn ≤ 0", "p.txt:4: kn = -1h: must be > 0", params({"kn = 50000h;": "kn = -1h;"})),
    _l("lfdem-delta-zero", "δ ≤ 0", "lub_reduce_parameter = 0: must be > 0", params(add="lub_reduce_parameter = 0;\n")),
    _l("lfdem-mu-negative", "μ < 0", "mu_static = -0.5: must be >= 0", params(add="mu_static = -0.5;\n")),
    _l("lfdem-type", "wrong type", "bad value 'two' for 'friction_model': expected an integer",
       params({"friction_model = 2;": "friction_model = two;"})),
    _l("lfdem-lubrication", "unknown model name",
       "lubrication_model = 'tangentiel' is not one of none, normal, tangential (did you mean 'tangential'?)",
       params({"lubrication_model = tangential;": "lubrication_model = tangentiel;"})),
    _l("lfdem-params-missing", "missing configuration file", "nope.txt: parameter file not found",
       argv=_lfdem(par="nope.txt")),
    _l("lfdem-rate-unit", "non-positive rate", "bad rate '0.1xx': unknown unit suffix 'xx'", argv=_lfdem(rate="0.1xx")),
    _l("lfdem-rate-negative", "non-positive rate", "the imposed rate must be a positive finite number, not -0.1", argv=_lfdem(rate="-0.1cl")),
    # --- LF_DEM configuration files ---
    _l("dat-missing", "missing configuration file", "configuration file not found", argv=_lfdem(conf="nope.dat")),
    _l("dat-columns", "malformed configuration: column count",
       "c.dat:6: expected 4 columns 'x y z radius', found 3",
       dat=dat_edit(3, lambda f: f[:3])),
    _l("dat-nan", "malformed configuration: NaN coordinate", "NaN or infinite value in particle 5", dat=dat_edit(5, lambda f: ["nan", *f[1:]])),
    _l("dat-outside", "malformed configuration: particle outside the box",
       "(particle 2) lies outside the box",
       dat=dat_edit(2, lambda f: [repr(3.0 * _box()), *f[1:]])),
    _l("dat-overlap", "malformed configuration: overlap beyond the tolerance",
       "particle 0 (line 3) and particle 1 (line 4) overlap by 150% of the smaller radius",
       dat=lambda: _overlapping_dat()),
    _t("toml-dat-missing", "missing configuration file", "configuration file not found",
       toml({"seed = 2\n": 'seed = 2\nconfiguration = "missing.dat"\n'})),
    # --- output file ---
    _t("output-exists", "existing output without --overwrite",
       "output file {d}/out.h5 already exists; pass --overwrite to replace it", prepare=prep_existing()),
    _l("output-exists-lfdem", "existing output without --overwrite", "already exists; pass --overwrite",
       prepare=prep_existing()),
    _t("output-dir-missing-parent", "output path is not writable", "is not a directory",
       argv=["run", "{d}/c.toml", "--out", "{d}/c.toml/out.h5", "--quiet"]),
    _t("second-writer", "second writer on the same file",
       "{d}/out.h5 is already being written by process <pid> on <host>", argv=_run("--overwrite"),
       prepare=prep_locked("out.h5")),
    _t("second-writer-resume", "second writer on the same file",
       "{d}/run.h5 is already being written by process <pid> on <host>",
       argv=["run", "--resume", "{d}/run.h5", "--quiet"], prepare=prep_locked("run.h5")),
    # --- resume ---
    _t("resume-missing", "resume: missing file", "cannot resume: {d}/run.h5 does not exist",
       argv=["run", "--resume", "{d}/run.h5", "--quiet"]),
    _t("resume-version", "resume: incompatible version", "format version 99",
       argv=["run", "--resume", "{d}/run.h5", "--quiet"], prepare=prep_version),
    _t("resume-not-a-run", "resume: not a run file", "not a shearnet run file",
       argv=["run", "--resume", "{d}/run.h5", "--quiet"], prepare=prep_not_a_run),
    _t("resume-no-checkpoint", "resume: no checkpoint", "holds no complete checkpoint",
       argv=["run", "--resume", "{d}/run.h5", "--strain", "1", "--quiet"], prepare=prep_no_checkpoint),
    _t("resume-other-config", "resume: different config",
       "cannot resume {d}/run.h5: its configuration differs in 'system.phi' (file: 0.5, now: 0.52)",
       toml({"phi = 0.5": "phi = 0.52"}), argv=["run", "{d}/c.toml", "--resume", "{d}/run.h5", "--quiet"],
       prepare=prep_run()),
    _t("resume-other-seed", "resume: different config", "its configuration differs in 'system.seed' (file: 2, now: 9)",
       argv=["run", "--resume", "{d}/run.h5", "--seed", "9", "--quiet"], prepare=prep_run()),
    _t("resume-strain-nan", "NaN strain", "the end strain must be a positive finite number, got nan",
       argv=["run", "--resume", "{d}/run.h5", "--strain", "nan", "--quiet"], prepare=prep_run()),
    _t("resume-and-overwrite", "resume: contradictory options", "--overwrite and --resume exclude each other",
       argv=["run", "--resume", "{d}/run.h5", "--overwrite", "--quiet"], prepare=prep_run()),
]


def _overlapping_dat() -> str:
    lines = dat_lines()
    x, y, z, a = (float(v) for v in lines[2].split())
    f = lines[3].split()
    lines[3] = f"{x + 0.5} {y} {z} {f[3]}"  # centres 0.5 a apart: overlap of more than a radius
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- execution
@dataclass
class Outcome:
    code: int
    stdout: str
    stderr: str
    message: str  # stderr normalised: directory -> <dir>, pid -> <pid>, host -> <host>
    changed: list[str]  # files of the case directory created, modified or deleted


def _snapshot(d: Path) -> dict[str, tuple[int, str]]:
    out = {}
    for p in sorted(d.rglob("*")):
        if p.is_file():
            st = p.stat()
            out[str(p.relative_to(d))] = (st.st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def normalise(text: str, d: Path) -> str:
    text = text.replace(str(d.resolve()), "<dir>").replace(str(d), "<dir>")
    text = re.sub(r"process \d+ on " + re.escape(socket.gethostname()), "process <pid> on <host>", text)
    return text.strip()


def run_case(case: Case, d: Path, capsys) -> Outcome:
    """Set up ``case`` in the empty directory ``d``, run the CLI in this process."""
    from shearnet.cli import main

    for name, content in case.files.items():
        if content is None:
            continue
        (d / name).write_text(content() if callable(content) else content)
    if case.prepare is not None:
        case.prepare(d)
    before = _snapshot(d)
    capsys.readouterr()
    argv = [a.replace("{d}", str(d)) for a in case.argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = int(exc.code or 0)
    cap = capsys.readouterr()
    after = _snapshot(d)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    return Outcome(code, cap.out, cap.err, normalise(cap.err, d), changed)


# ------------------------------------------------------------------------------ doc table
DOC = Path(__file__).resolve().parents[2] / "docs" / "reliability.md"
BEGIN = "<!-- bad-input table: generated by `python -m tests.reliability.cases --write-doc`; do not edit -->"
END = "<!-- end of bad-input table -->"


def table(outcomes: dict[str, Outcome]) -> str:
    rows = [BEGIN, "", "| class | case (test id) | exit | message (stderr) |", "|---|---|---|---|"]
    for c in CASES:
        o = outcomes[c.id]
        msg = o.message.replace("|", "\\|").replace("\n", " ")
        code = f"`` {msg} ``" if "`" in msg else f"`{msg}`"  # a message may quote a command
        rows.append(f"| {c.klass} | `{c.id}` | {o.code} | {code} |")
    rows += ["", END]
    return "\n".join(rows)


def doc_table() -> str | None:
    text = DOC.read_text() if DOC.exists() else ""
    if BEGIN not in text or END not in text:
        return None
    return text[text.index(BEGIN): text.index(END) + len(END)]


def run_all(capsys, base: Path, cases: list[Case] = CASES) -> dict[str, Outcome]:
    """Run ``cases``, each in its own new directory ``base / case.id``."""
    out = {}
    for c in cases:
        d = base / c.id
        d.mkdir(parents=True)
        out[c.id] = run_case(c, d, capsys)
    return out


def run_all_captured(base: Path, cases: list[Case] = CASES) -> dict[str, Outcome]:
    """``run_all`` with its output captured by ``_Capsys`` (where pytest's capsys is not at hand)."""
    cap = _Capsys()
    try:
        return run_all(cap, base, cases)
    finally:
        cap.close()


class _Capsys:
    """A minimal stand-in for pytest's capsys (for the doc generator outside pytest)."""

    def __init__(self):
        import io
        import sys

        self._sys = sys
        self._io = io
        self._start()

    def _start(self):
        self.out, self.err = self._io.StringIO(), self._io.StringIO()
        self._old = self._sys.stdout, self._sys.stderr
        self._sys.stdout, self._sys.stderr = self.out, self.err

    def readouterr(self):
        self._sys.stdout, self._sys.stderr = self._old
        res = type("R", (), {"out": self.out.getvalue(), "err": self.err.getvalue()})
        self._start()
        return res

    def close(self):
        self._sys.stdout, self._sys.stderr = self._old


def _builtins_only() -> None:
    """As in the test suite (tests/conftest.py): the built-in models only."""
    from shearnet import plugins

    plugins.set_registry(plugins.Registry(load_entry_points=False))


def _run_all_builtins() -> dict[str, Outcome]:
    """Every case, outside pytest: built-in models only, in a temporary directory."""
    import tempfile

    _builtins_only()
    with tempfile.TemporaryDirectory() as t:
        return run_all_captured(Path(t))


def write_doc() -> None:
    new = table(_run_all_builtins())
    text = DOC.read_text()
    old = doc_table()
    if old is None:
        raise SystemExit(f"{DOC}: no {BEGIN!r} ... {END!r} markers")
    DOC.write_text(text.replace(old, new))
    print(f"wrote {len(CASES)} cases into {DOC}")


if __name__ == "__main__":  # pragma: no cover
    import sys

    if "--write-doc" in sys.argv:
        write_doc()
    else:
        res = _run_all_builtins()
        for c in CASES:
            o = res[c.id]
            print(f"{c.id:28s} {o.code} changed={o.changed} {o.message}")
