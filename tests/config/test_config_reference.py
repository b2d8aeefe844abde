"""The configuration reference and the unit system from the user's side: docs/config.md is
the generator's output, every dimensional key takes a suffix, a bare number is in the run's
unit, and each unit error names the key, the file and the units the run defines."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from shearnet.cli import main
from shearnet.config import DEFAULTS, build_simulation, default_config, load_toml, merge, reference
from shearnet.errors import ConfigError, InputFileError
from shearnet.io.lfdem.params import convert_units, parse_lfdem_params
from shearnet.schema import HydroParams, RunParams
from shearnet.engine import Simulation
from shearnet.sweep.spec import expand
from shearnet.units import Units

ROOT = Path(__file__).resolve().parents[2]
SMALL = {"system": {"N": 20, "phi": 0.3, "seed": 1}}


def test_docs_config_md_is_the_generators_output(capsys):
    """Regenerate with ``shearnet config --defaults > docs/config.md``."""
    doc = (ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    assert doc == reference(), "docs/config.md is out of date: shearnet config --defaults > docs/config.md"
    assert main(["config", "--defaults"]) == 0
    assert capsys.readouterr().out == doc


def test_reference_lists_every_key_and_model_parameter():
    doc = reference()
    for sec, keys in DEFAULTS.items():
        assert f"## [{sec}]" in doc
        for k in keys:
            assert f"| `{k}` |" in doc, (sec, k)
    # the physical meaning of the force scales and of a bare number
    for text in ("F_H = 6πη0a²γ̇", "F_CL", "F_R", "A bare number is in the run's unit", '"cl"', '"r"', '"h"'):
        assert text in doc
    assert ("| `kn` | `2000.0` | number or string with a unit suffix | F_X (X = [flow] unit) | `h`, X, `kn` | "
            'normal spring stiffness; "auto": adapted') in doc
    assert '| `amplitude` | `"1r"` |' in doc


def test_every_builtin_model_parameter_says_what_it_means():
    """The model tables of docs/config.md have a meaning for every parameter (``param_docs``),
    and a | inside one is escaped: every row keeps its six cells."""
    import re

    doc, section, rows = reference(), None, 0
    for line in doc.splitlines():
        if line.startswith("### "):
            section = line
        elif section and line.startswith("| `"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
            assert len(cells) == 6, (section, line)
            assert cells[5] not in ("", "–"), f"{section}: {cells[0]} has no meaning (param_docs)"
            rows += 1
        elif line.startswith("## "):
            section = None
    assert rows >= 40
    assert "| `error_tol` | `0.0` | number | – | – | stability control:" in doc
    assert r"static friction coefficient μ, \|F_t\| ≤ μ f_n" in doc


def test_simulation_defaults_are_the_schema_defaults():
    """One place for defaults: the engine without arguments uses the [run]/[hydro] defaults."""
    sim = build_simulation(merge(default_config(), SMALL))
    bare = Simulation(sim.state.pos, sim.state.radius, sim.state.box, contact=sim.contact, units=sim.units)
    assert bare.max_overlap == DEFAULTS["run"]["max_overlap"] == 0.1
    assert bare.neighbours.skin == DEFAULTS["run"]["neighbour_skin"] == 0.3
    assert bare.hydro == HydroParams(**DEFAULTS["hydro"])
    assert RunParams().max_overlap == sim.max_overlap


def test_rate_with_a_suffix_sets_the_unit_and_bare_numbers_follow_it():
    # rate = 0.2r: F_H = 1, F_R = 5; a bare kn is in F_R, "h" is hydro, "0.5kn" half of kn
    cfg = merge(default_config(), {**SMALL, "flow": {"rate": "0.2r"},
                                   "contact": {"model": "frictionless", "kn": 300, "kt": "0.5kn"}})
    assert cfg["flow"] == {"control": "rate", "rate": 0.2, "stress": 1.0, "unit": "r", "protocol": "steady",
                           "amplitude": None, "frequency": None, "reverse_at": [], "schedule": []}
    sim = build_simulation(cfg)
    assert sim.units.scale_value("r") == pytest.approx(5.0)
    assert sim.contact.kn_i == pytest.approx(1500.0) and sim.contact.kt_i == pytest.approx(750.0)
    cfg = merge(default_config(), {**SMALL, "flow": {"rate": "0.1cl"}, "contact": {"kn": "1000h"}})
    assert build_simulation(cfg).contact.kn_i == 1000.0
    # LF_DEM's -r 0.1cl: the same internal numbers
    res = convert_units(parse_lfdem_params("kn = 1000h; critical_load = 1cl;"), "rate", 0.1, "cl")
    assert res["critical_load"] == pytest.approx(build_simulation(cfg).contact.fcl_i) == pytest.approx(10.0)


def test_stress_with_a_suffix():
    cfg = merge(default_config(), {"flow": {"control": "stress", "stress": "5r"}})
    assert cfg["flow"]["unit"] == "r" and cfg["flow"]["stress"] == 5.0
    u = Units("r", control="stress", stress=5.0)
    assert u.scales == {"r": 1.0, "s": 5.0} and u.internal_unit == "r"


def _err(tmp_path, toml: str) -> str:
    p = tmp_path / "bad.toml"
    p.write_text(toml)
    with pytest.raises(ConfigError) as ei:
        load_toml(p)
    return str(ei.value)


def test_unknown_unit_names_key_file_and_defined_units(tmp_path):
    msg = _err(tmp_path, '[flow]\nrate = 0.1\nunit = "cl"\n[contact]\nkn = "50000hz"\n')
    assert msg == (f"{tmp_path / 'bad.toml'}: [contact] kn = '50000hz': unknown unit 'hz' (did you mean 'h'?); "
                   "the units defined in this run are h (hydrodynamic force F_H = 6πη0a²γ̇; the internal unit), "
                   "cl (critical load F_CL = 10 h), kn (the contact's normal stiffness [contact] kn, for kt and kr)")


def test_undefined_scale_names_key_file_and_defined_units(tmp_path):
    msg = _err(tmp_path, '[flow]\nrate = 0.5\nunit = "cl"\n[[forces]]\nmodel = "repulsion"\namplitude = "2r"\n')
    assert msg == (f"{tmp_path / 'bad.toml'}: [[forces]] entry 1: amplitude = '2r': unit 'r' (repulsion amplitude "
                   "F_R) is not defined; the units defined in this run are h (hydrodynamic force F_H = 6πη0a²γ̇; "
                   "the internal unit), cl (critical load F_CL = 2 h)")
    # under stress control there is no hydro unit
    msg = _err(tmp_path, '[flow]\ncontrol = "stress"\nstress = "3cl"\n[contact]\nkn = "2000h"\n')
    assert "[contact] kn = '2000h': unit 'h' (hydrodynamic force F_H = 6πη0a²γ̇) is not defined; " in msg
    assert "cl (critical load F_CL; the internal unit), s (imposed shear stress (stress control only) = 3 cl)" in msg


def test_flow_unit_messages(tmp_path):
    f = tmp_path / "bad.toml"
    assert _err(tmp_path, '[flow]\nrate = "0.1hz"\n') == (
        f"{f}: [flow] rate = '0.1hz': unknown unit 'hz' (did you mean 'h'?); the run's force unit is one of "
        "h (hydrodynamic force F_H = 6πη0a²γ̇), cl (critical load F_CL), r (repulsion amplitude F_R)")
    assert _err(tmp_path, '[flow]\nrate = "0.1r"\nunit = "cl"\n') == (
        f"{f}: [flow] rate = '0.1r' is in 'r' units but [flow] unit = 'cl': give one unit")
    assert _err(tmp_path, '[flow]\nunit = "h"\n') == (
        f"{f}: [flow] rate = 0.1 with unit = 'h': a rate in hydrodynamic units ('h') is always 1 "
        "(F_H = 6πη0a²γ̇), got 0.1: state it in another force scale, e.g. 0.1cl")
    assert _err(tmp_path, '[flow]\nrate = "fast"\n').startswith(
        f"{f}: [flow] rate = 'fast': expected a number with an optional unit suffix")
    assert _err(tmp_path, '[flow]\nrate = "-0.1cl"\n') == f"{f}: [flow] rate must be > 0, got -0.1"


def test_lfdem_unit_errors_list_the_defined_units():
    with pytest.raises(InputFileError) as ei:
        convert_units(parse_lfdem_params("sd_coeff = 1;\nkn = 100r;", "p.txt"), "rate", 0.1, "cl", filename="p.txt")
    assert str(ei.value) == ("p.txt:2: kn = 100.0r: force scale 'r' is not defined (set 'repulsion' or use it on the "
                             "command line); the units defined are h (hydrodynamic force F_H = 6πη0a²γ̇; the "
                             "internal unit), cl (critical load F_CL = 10 h)")
    with pytest.raises(InputFileError, match=r"p.txt:1: contact_relaxation_time = 0.001r: unit 'r' .* is not "
                                             r"defined in this run; the units defined are h .*, cl .* \(set "
                                             r"'repulsion' in the parameter file\)"):
        convert_units(parse_lfdem_params("contact_relaxation_time = 1e-3r;", "p.txt"), "rate", 0.1, "cl",
                      filename="p.txt")


def test_units_conversions_spec_1_2():
    u = Units("cl", 0.1, others=(("r", 2.0),))
    assert u.force(3) == pytest.approx(30.0) and u.force(3, "h") == 3.0 and u.force(3, "r") == 6.0
    assert u.time(1e-3) == pytest.approx(1e-4)  # t·X strain for -r X cl
    assert u.stress_factor == pytest.approx(6 * math.pi * 0.1) and u.force_factor == pytest.approx(0.1)
    assert u.define("kn", 2000, None) == pytest.approx(20000.0) and u.force(0.5, "kn") == pytest.approx(10000.0)
    with pytest.raises(ConfigError, match="given twice"):
        u.define("kn", 1, "h")


def test_run_writes_to_runs_folder_of_the_working_directory(tmp_path, monkeypatch, capsys):
    cfgdir = tmp_path / "configs"
    cfgdir.mkdir()
    (cfgdir / "tiny.toml").write_text('[system]\nN = 20\nphi = 0.3\n[contact]\nmodel = "frictionless"\n'
                                      "[run]\nstrain = 0.002\nsample_interval = 0.001\nframe_interval = 0.001\n"
                                      "checkpoint_interval = 0.001\n[output]\nframes = false\n")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["run", str(cfgdir / "tiny.toml"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert (work / "runs" / "tiny.h5").is_file() and not (cfgdir / "tiny.h5").exists()
    assert f"output: {work / 'runs' / 'tiny.h5'} (created the folder runs)" in out
    assert main(["run", str(cfgdir / "tiny.toml"), "--quiet", "--overwrite", "--rate", "0.2cl"]) == 0
    assert "(created the folder" not in capsys.readouterr().out


def test_bare_critical_load_and_repulsion_are_in_the_runs_unit():
    """critical_load = 2 in a run stated in F_R means F_CL = 2 F_R (not 2 of an undefined F_CL)."""
    cfg = merge(default_config(), {**SMALL, "flow": {"rate": "0.5r"}, "contact": {"critical_load": 2},
                                   "forces": [{"model": "repulsion", "amplitude": 0.5}]})
    sim = build_simulation(cfg)
    assert sim.contact.fcl_i == pytest.approx(4.0) and sim.forces[0].amplitude_i == pytest.approx(1.0)


def test_a_model_default_in_a_unit_the_run_lacks_is_named():
    """The repulsion's default amplitude is "1r": in a run stated in F_CL that scale is undefined."""
    cfg = merge(default_config(), {**SMALL, "forces": [{"model": "repulsion"}]})
    with pytest.raises(ConfigError) as ei:
        build_simulation(cfg)
    assert str(ei.value) == ("[[forces]] entry 1: model 'repulsion': amplitude = '1r' (its default): unit 'r' "
                             "(repulsion amplitude F_R) is not defined; the units defined in this run are h "
                             "(hydrodynamic force F_H = 6πη0a²γ̇; the internal unit), cl (critical load F_CL = 10 h)")
    # and in a run stated in F_R, the critical-load contact's default critical_load = "1cl" is the one
    cfg = merge(default_config(), {**SMALL, "flow": {"rate": "0.1r"}, "forces": [{"model": "repulsion"}]})
    with pytest.raises(ConfigError, match=r"^\[contact\] model 'critical_load': critical_load = '1cl' \(its default\)"):
        build_simulation(cfg)
    cfg = merge(cfg, {"contact": {"model": "frictionless"}})
    assert build_simulation(cfg).forces[0].amplitude_i == pytest.approx(10.0)


def test_sweep_rates_take_the_base_unit_suffix():
    spec = expand({"sweep": {"phi": [0.5], "rate": ["0.1cl", 0.2], "N": 30}})
    assert [p.rate for p in spec.points] == [0.1, 0.2]
    with pytest.raises(ConfigError) as ei:
        expand({"sweep": {"phi": [0.5], "rate": ["0.1r"], "N": 30}}, source="s.toml")
    assert str(ei.value) == ("s.toml: [sweep] rate = '0.1r': unit 'r' (repulsion amplitude F_R) is not defined; "
                             "the base configuration's force unit is cl (critical load F_CL)")


def test_a_default_spelled_out_equals_one_left_out():
    """with_model_defaults: a configuration written before a model parameter existed (here the
    predictor–corrector's error_tol) compares equal to one that names its default, not to one
    that changes it — in the committed-copy check of a sweep and in a resume's check."""
    from shearnet.config import default_config, merge, with_model_defaults
    from shearnet.io.hdf5.stored_config import config_difference
    from shearnet.runner import RESUME_MUST_MATCH

    old = merge(default_config(), {})
    old["integrator"].pop("error_tol", None)  # as an older version stored it
    named = merge(default_config(), {"integrator": {"error_tol": 0.0}})
    changed = merge(default_config(), {"integrator": {"error_tol": 0.1}})
    full = with_model_defaults(old)
    assert full["integrator"]["error_tol"] == 0.0 and full["integrator"]["disp_max"] == 1e-3
    assert "error_tol" not in old["integrator"]  # a copy: the input is left alone
    assert config_difference(old, named, RESUME_MUST_MATCH) is not None  # the plain comparison differs
    assert config_difference(with_model_defaults(old), with_model_defaults(named), RESUME_MUST_MATCH) is None
    assert config_difference(with_model_defaults(old), with_model_defaults(changed), RESUME_MUST_MATCH)[0] == \
        "integrator.error_tol"
    unknown = merge(default_config(), {})
    unknown["integrator"] = {"method": "no_such_method"}
    assert with_model_defaults(unknown)["integrator"] == {"method": "no_such_method"}
