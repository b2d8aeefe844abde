"""Run inside a fresh virtual environment by test_install.py (not collected: no test_ prefix).

    python fresh_venv_probe.py list [KIND:NAME ...]
        → JSON {"entries": [(kind, name, source, version)], "table": `shearnet plugins` output,
                "errors": {KIND:NAME: the PluginError message for each name asked about}}
    python fresh_venv_probe.py use OUTDIR DIST ...  → every model of each DIST used from a TOML config
"""
from __future__ import annotations

import json
import sys
from pathlib import Path


def listing(asked: list[str]) -> dict:
    import contextlib
    import io

    from shearnet.cli import main
    from shearnet.errors import PluginError
    from shearnet.plugins import get_registry

    reg = get_registry()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(["plugins"])
    errors = {}
    for key in asked:
        kind, name = key.split(":")
        try:
            reg.get(kind, name)
        except PluginError as exc:
            errors[key] = str(exc)
    return {"entries": [(e.kind, e.name, e.source, e.version) for e in reg.entries()],
            "table": out.getvalue() if rc == 0 else f"exit status {rc}", "errors": errors}


def toml_for(kind: str, name: str, obj) -> str:
    base = '[system]\nN = 24\nphi = 0.5\nseed = 3\n[run]\nstrain = 0.004\nsample_interval = 0.002\n' \
           'frame_interval = 0.002\ncheckpoint_interval = 0.004\n'
    if kind == "force_model":
        from shearnet.interfaces import ContactModel

        if issubclass(obj, ContactModel):
            return base + f'[contact]\nmodel = "{name}"\n'
        return base + f'[contact]\nmodel = "frictionless"\n[[forces]]\nmodel = "{name}"\n'
    if kind == "integrator":
        return base + f'[integrator]\nmethod = "{name}"\n'
    if kind == "boundary":
        return base + f'[boundary]\nname = "{name}"\n'
    if kind == "solver":
        return base + f'[solver]\nname = "{name}"\n'
    if kind == "graph_backend":
        return base + f'[analysis]\nnetwork = true\nbackend = "{name}"\n'
    raise SystemExit(f"no TOML usage known for kind {kind}")


def use(outdir: str, dists: list[str]) -> None:
    from shearnet.cli import main
    from shearnet.plugins import get_registry

    done = []
    for e in get_registry().entries():
        if e.source not in dists:
            continue
        cfg = Path(outdir) / f"{e.kind}-{e.name}.toml"
        cfg.write_text(toml_for(e.kind, e.name, e.obj))
        rc = main(["run", str(cfg), "--out", str(cfg.with_suffix(".h5")), "--quiet", "--overwrite"])
        if rc != 0 or not cfg.with_suffix(".h5").is_file():
            raise SystemExit(f"run with {e.kind} {e.name} failed (rc={rc})")
        done.append([e.kind, e.name])
    print(json.dumps(done))


if __name__ == "__main__":
    if sys.argv[1] == "list":
        print(json.dumps(listing(sys.argv[2:])))
    else:
        use(sys.argv[2], sys.argv[3:])
