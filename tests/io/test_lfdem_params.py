"""LF_DEM parameter files: reference files, errors, units, property tests."""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from data import reference_dir
from shearnet.errors import ConfigError, InputFileError
from shearnet.io.lfdem.params import (
    LfdemValue,
    check_supported,
    convert_units,
    format_lfdem_params,
    format_value,
    ignored_keys,
    parse_lfdem_params,
    read_lfdem_params,
    unsupported_keys,
    write_lfdem_params,
)
from shearnet.io.lfdem.schema import ALIASES, DEFAULTS, KEYS
from shearnet.units import UNIT_SUFFIXES, Units, parse_quantity

REF = reference_dir()
CHECK = REF / "lfdem-check"
N500 = REF / "lfdem-clm-N500"


def parse(text):
    return parse_lfdem_params(text, "p.txt")


def err(text):
    with pytest.raises(InputFileError) as ei:
        parse(text)
    return str(ei.value)


# ---------------------------------------------------------------- reference files


def test_repulsive_txt():
    p = read_lfdem_params(CHECK / "repulsive.txt")
    assert list(p)[:3] == ["fixed_dt", "dt", "integration_method"]
    assert p["fixed_dt"] == LfdemValue(True, None, 6)
    assert p["dt"].value == 0.5e-4 and p["dt"].unit is None
    assert p["time_end"].value == 1e-2 and p["time_end"].unit == "h"
    assert p["kn"] == LfdemValue(10000.0, "h", 43)
    assert p["kt"].value == 5000.0 and p["kt"].unit == "h"
    assert p["lubrication_model"].value == "tangential"
    assert p["sd_coeff"].value == 1e-12
    assert p["contact_relaxation_time"].value == 1e-3 and p["contact_relaxation_time"].unit == "h"
    assert p["contact_relaxation_time_tan"].value == 0 and p["contact_relaxation_time_tan"].unit == "h"
    # the v2.0 spelling is folded onto the canonical name
    assert "repulsiveforce_length" not in p and p["repulsive_length"].value == 0.02
    assert p["time_interval_output_data"].value == 1e-3
    assert p["out_data_particle"].value is False
    assert p["out_particle_stress"].value == ""
    assert p["origin_zero_flow"].value is True
    assert unsupported_keys(p) == [] and ignored_keys(p) == []
    check_supported(p)


def test_repulsive_stress_txt_and_stress_units():
    p = read_lfdem_params(CHECK / "repulsive_stress.txt")
    assert p["kn"].value == 5000 and p["kn"].unit == "r"
    assert p["kt"].value == 0.5 and p["kt"].unit == "kn"
    assert p["contact_relaxation_time"].value == 2e-3 and p["contact_relaxation_time"].unit == "r"
    assert p["fixed_dt"].value is False and p["disp_max"].value == 1e-3
    assert p["sd_coeff"].value == 1e-8
    r = convert_units(p, "stress", 5, "r")
    assert r.units.internal_unit == "r"
    assert r["kn"] == 5000 and r["kt"] == 2500  # kt = 0.5 kn
    assert r["repulsion"] == 1.0  # internal unit is F_R
    assert r["contact_relaxation_time"] == pytest.approx(2e-3)
    assert r["time_end"] == pytest.approx(0.01) and "time_end" in r.strain_keys
    assert r["repulsive_length"] == 0.02


def test_clm_txt_rate_cl():
    p = read_lfdem_params(N500 / "clm_mu1.txt")
    assert len(p) == 21
    assert p["friction_model"].value == 2 and isinstance(p["friction_model"].value, int)
    assert p["kn"].value == 50000 and p["kn"].unit == "h"
    assert p["contact_relaxation_time"].value == -1 and p["contact_relaxation_time"].unit == "h"
    assert p["time_interval_output_config"].value == 0.25
    assert p["time_end"].value == 3 and p["time_end"].line == 17
    r = convert_units(p, "rate", 0.1, "cl")
    assert r["critical_load"] == pytest.approx(10.0)  # F_CL = 1/X hydro units
    assert r["kn"] == 50000 and r["kt"] == 25000  # given in h: unchanged
    assert r["contact_relaxation_time"] == -1  # "use 1/δ"
    assert r["dt"] == 1e-4  # dt without suffix: internal units
    assert r["friction_model"] == 2 and r.notes == []
    assert r["time_end"] == 3 and r["time_interval_output_data"] == 0.01
    assert r.units.rate_in_force_units == 0.1


def test_hydro_gamma0_txt():
    p = read_lfdem_params(CHECK / "gamma0-hydro" / "hydro_gamma0.txt")
    assert p["friction_model"].value == 0
    assert p["out_particle_stress"].value == "tlc"
    r = convert_units(p, "rate", 1, "h")
    assert r["kn"] == 10000 and r["kt"] == 5000  # default kt = 0.5 kn
    assert r["critical_load"] == 0 and r["repulsion"] == 0
    assert r["lub_max_gap"] == 0.5 and r["lub_reduce_parameter"] == 1e-3


def test_rate_regression_units():
    p = read_lfdem_params(CHECK / "repulsive.txt")
    r = convert_units(p, "rate", 0.2, "r")
    assert r["repulsion"] == pytest.approx(5.0)
    assert r["dt"] == 5e-5  # README: fixed dt 5e-5 strain
    assert r["kn"] == 10000 and r["contact_relaxation_time_tan"] == 0


# ---------------------------------------------------------------- syntax


def test_comments_and_values():
    p = parse(
        "/* block\n comment */\n"
        "kn = 2000cl; # line comment\n"
        "// another\n"
        "kt = 0.5kn;  contact_relaxation_time = -1h;\n"
        'out_particle_stress = "tlc"; lubrication_model = normal;\n'
        "fixed_dt = false; disp_max = 1e-3;\n"
        "mu_static =\n  0.5;\n"
    )
    assert p["kn"] == LfdemValue(2000.0, "cl", 3)
    assert p["kt"] == LfdemValue(0.5, "kn", 5)
    assert p["out_particle_stress"].value == "tlc"
    assert p["lubrication_model"].value == "normal"
    assert p["fixed_dt"].value is False and p["disp_max"] == LfdemValue(1e-3, None, 7)
    assert p["mu_static"] == LfdemValue(0.5, None, 8)  # statement over two lines
    assert err("time_end = -1h;").startswith("p.txt:1: time_end = -1h: must be > 0")


def test_quoted_specials_and_output_prefix():
    p = parse('out_particle_stress = "a#b;c=/*";\noutput.out_data_particle = false;')
    assert p["out_particle_stress"].value == "a#b;c=/*"
    assert p["out_data_particle"].value is False


def test_parse_quantity():
    assert parse_quantity("1e-2h") == (0.01, "h")
    assert parse_quantity("2000cl") == (2000.0, "cl")
    assert parse_quantity("-1h") == (-1.0, "h")
    assert parse_quantity(".5kn") == (0.5, "kn")
    assert parse_quantity("1e-3") == (0.001, None)
    with pytest.raises(ValueError, match="unknown unit suffix 'q'"):
        parse_quantity("1q")


@pytest.mark.parametrize(
    "text, message",
    [
        ("frction_model = 1;", "p.txt:1: unknown LF_DEM parameter 'frction_model' (did you mean 'friction_model'?)"),
        ("kn = 10h;\nkt = 5h;\nlub_max_gp = 0.4;", "p.txt:3: unknown LF_DEM parameter 'lub_max_gp' (did you mean 'lub_max_gap'?)"),
        ("zzz = 1;", "p.txt:1: unknown LF_DEM parameter 'zzz'"),
        ("kn = 100h", "p.txt:1: missing ';' at the end of the statement 'kn = 100h'"),
        ("kn = 100h\nkt = 5h;", "p.txt:1: missing ';' at the end of the statement 'kn = 100h'"),
        ("sd_coeff = 1;\n\nkn = 100h\nkt = 5h;", "p.txt:3: missing ';'"),
        ("kn 100h;", "p.txt:1: expected 'key = value;', found 'kn 100h' (missing '=')"),
        ("kn = ;", "p.txt:1: missing value for 'kn'"),
        ("= 3;", "p.txt:1: missing key before '='"),
        ("kn = 1O00h;", "p.txt:1: bad value '1O00h' for 'kn'"),
        ("disp_max = abc;", "p.txt:1: bad value 'abc' for 'disp_max': expected a number like 1e-3"),
        ("kn = 2000x;", "p.txt:1: kn: unknown unit suffix 'x'"),
        ("kn = 2000;", "p.txt:1: kn = 2000 needs a unit suffix"),
        ("disp_max = 1e-3h;", "p.txt:1: disp_max is dimensionless and takes no unit suffix"),
        ("friction_model = 1.5;", "p.txt:1: bad value '1.5' for 'friction_model': expected an integer"),
        ("friction_model = 7;", "p.txt:1: friction_model = 7 is not one of 0, 1, 2, 3"),
        ("lubrication_model = tangental;", "(did you mean 'tangential'?)"),
        ("fixed_dt = yes;", "p.txt:1: bad value 'yes' for 'fixed_dt': expected true or false"),
        ("mu_static = -1;", "p.txt:1: mu_static = -1: must be >= 0"),
        ("lub_reduce_parameter = 0;", "lub_reduce_parameter = 0: must be > 0"),
        ("kn = -5h;", "kn = -5h: must be > 0"),
        ("kt = 0kn;", "kt = 0kn: must be > 0"),
        ("disp_max = nan;", "bad value 'nan' for 'disp_max'"),
        ("kn = 1h;\nkn = 2h;", "p.txt:2: parameter 'kn' is set twice; first at line 1"),
        ("repulsive_length = 0.1;\nrepulsiveforce_length = 0.1;", "alias of 'repulsive_length'"),
        ("/* open", "p.txt:1: comment '/*' is never closed"),
        ("kn = 1h; */", "p.txt:1: '*/' without a matching '/*'"),
        ('out_particle_stress = "tlc;', "unterminated string"),
        ("kn = 1 h;", "bad value '1 h' for 'kn' (a value is one word; missing ';'?)"),
        ("a-b = 1;", "'a-b' is not a valid parameter name"),
    ],
)
def test_syntax_errors(text, message):
    assert message in err(text)


def test_read_errors(tmp_path):
    with pytest.raises(InputFileError, match="parameter file not found"):
        read_lfdem_params(tmp_path / "nope.txt")
    with pytest.raises(InputFileError, match="is a directory"):
        read_lfdem_params(tmp_path)
    f = tmp_path / "bin.txt"
    f.write_bytes(b"kn = 1h;\n\xff\xfe")
    with pytest.raises(InputFileError, match=r"bin.txt:2: not a text file"):
        read_lfdem_params(f)


# ---------------------------------------------------------------- support status


def test_unsupported_and_ignored():
    p = parse(
        "brownian = 0.5h;\nmonolayer = false;\ncohesion = 0h;\nmagnetic = 2h;\n"
        "out_binary_conf = true;\ntheta_shear = 0;\nkn = 10h;"
    )
    assert unsupported_keys(p) == ["brownian", "magnetic"]
    assert unsupported_keys(p, strict=True) == ["brownian", "monolayer", "cohesion", "magnetic", "theta_shear"]
    assert ignored_keys(p) == ["out_binary_conf"]
    with pytest.raises(InputFileError) as ei:
        check_supported(p, "p.txt")
    msg = str(ei.value)
    assert msg.startswith("p.txt: LF_DEM parameters not supported by shearnet:")
    assert "brownian = 0.5h (line 1)" in msg and "magnetic = 2.0h (line 4)" in msg
    check_supported(parse("theta_shear = 0; brownian = 0h;"))  # inert defaults pass
    with pytest.raises(InputFileError, match=r"theta_shear = 30.0 \(line 1\)"):
        check_supported(parse("theta_shear = 30;"))


def test_key_table_covers_spec():
    # §12 and §5.7 names, and the reference-file spellings
    for k in ["lubrication_model", "lub_reduce_parameter", "lub_max_gap", "interaction_range", "sd_coeff",
              "friction_model", "mu_static", "mu_dynamic", "mu_rolling", "kn", "kt", "kr",
              "contact_relaxation_time", "contact_relaxation_time_tan", "repulsive_length",
              "repulsive_max_length", "integration_method", "disp_max", "dt", "fixed_dt", "dt_min", "dt_max",
              "time_end", "time_interval_output_data", "time_interval_output_config", "origin_zero_flow",
              "out_data_particle", "out_data_interaction", "out_particle_stress", "auto_determine_knkt",
              "theta_shear", "overlap_target", "disp_tan_target", "memory_strain_k", "memory_strain_avg",
              "start_adjust", "repulsion", "critical_load"]:
        assert k in KEYS, k
    assert ALIASES["repulsiveforce_length"] == "repulsive_length"
    assert DEFAULTS["kn"] == (2000.0, None) and DEFAULTS["kt"] == (0.5, "kn") and DEFAULTS["kr"] == (0.0, "kn")
    assert DEFAULTS["time_end"] == (10.0, "h") and DEFAULTS["disp_max"] == (1e-3, None)
    assert DEFAULTS["time_interval_output_config"] == (0.1, "h")
    assert DEFAULTS["mu_dynamic"] == (-1.0, None) and DEFAULTS["lubrication_model"] == ("tangential", None)
    for k in ("brownian", "cohesion", "magnetic", "monolayer"):
        assert KEYS[k].status == "unsupported"


# ---------------------------------------------------------------- units


def test_defaults_in_cl_units():
    r = convert_units({}, "rate", 0.1, "cl")
    # §1.3: kn = 2000cl → 2000/X; kt = 0.5 kn; t_n = 1e-3 cl → 1e-3·X strain
    assert r["kn"] == pytest.approx(20000) and r["kt"] == pytest.approx(10000) and r["kr"] == 0
    assert r["contact_relaxation_time"] == pytest.approx(1e-4)
    assert r["contact_relaxation_time_tan"] == -1
    assert r["friction_model"] == 2  # a cl scale switches the critical-load model on
    assert r["time_end"] == 10 and r["critical_load"] == pytest.approx(10)


def test_cl_forces_friction_model_note():
    r = convert_units(parse("friction_model = 1;"), "rate", 0.05, "cl")
    assert r["friction_model"] == 2 and "replaced by 2" in r.notes[0]
    assert convert_units(parse("friction_model = 3;"), "rate", 0.05, "cl")["friction_model"] == 3


def test_chained_scales_and_times():
    p = parse("repulsion = 0.5cl; kn = 100r; kt = 0.25kn; kr = 0.1kt; contact_relaxation_time = 2e-3r;"
              "time_end = 5r;")
    r = convert_units(p, "rate", 0.1, "cl")
    assert r["repulsion"] == pytest.approx(5.0)
    assert r["kn"] == pytest.approx(500) and r["kt"] == pytest.approx(125) and r["kr"] == pytest.approx(12.5)
    assert r["contact_relaxation_time"] == pytest.approx(2e-3 / 5.0)  # time scale 6πηa²/F_R
    assert r["time_end"] == pytest.approx(1.0) and "time_end" in r.strain_keys


def test_unit_system_helpers():
    u = Units.from_argument("rate", "0.1cl")
    assert u.force(2000, "cl") == pytest.approx(20000)
    assert u.force(3, "h") == 3
    assert u.time_or_strain(1e-3, "cl")[0] == pytest.approx(1e-4)
    assert u.time_or_strain(0.5, "h")[0] == 0.5
    s = Units.from_argument("stress", "5r")
    assert s.force(2, "s") == 10 and s.force(1, "r") == 1
    assert s.time_or_strain(2, "h") == (2.0, True)
    assert s.time_or_strain(2, "r") == (2.0, False)
    with pytest.raises(ConfigError, match="undefined under stress control"):
        s.force(1, "h")
    with pytest.raises(ConfigError, match="only under stress control"):
        u.force(1, "s")
    with pytest.raises(ConfigError, match="needs a unit suffix"):
        Units.from_argument("rate", "0.1")
    with pytest.raises(ConfigError, match="positive finite"):
        Units("cl", -1)
    with pytest.raises(ConfigError, match="positive finite"):
        Units("cl", math.nan)
    with pytest.raises(ConfigError, match="stress control cannot use hydrodynamic"):
        Units("h", control="stress", stress=1)
    with pytest.raises(ConfigError, match="unknown force scale 'q'"):
        Units("q", 1)


def test_unit_errors_with_lines():
    with pytest.raises(InputFileError, match=r"p.txt:2: kn = 100.0r: force scale 'r' is not defined \(set 'repulsion'"):
        convert_units(parse("sd_coeff = 1;\nkn = 100r;"), "rate", 0.1, "cl", filename="p.txt")
    with pytest.raises(InputFileError, match="circular unit definitions"):
        convert_units(parse("kn = 2kt;\nkt = 0.5kn;"), "rate", 0.1, "cl", filename="p.txt")
    with pytest.raises(InputFileError, match=r"p.txt:1: kn = 100.0h: .*stress control"):
        convert_units(parse("kn = 100h;"), "stress", 5, "r", filename="p.txt")
    with pytest.raises(InputFileError, match="must be < 1 with tangential lubrication"):
        convert_units(parse("lub_max_gap = 1.5;"), "rate", 1, "h", filename="p.txt")


# ---------------------------------------------------------------- writing and properties


def test_write_roundtrip(tmp_path):
    p = parse("kn = 2000cl; kt = 0.5kn; fixed_dt = true; out_particle_stress = \"tlc\"; friction_model = 2;"
              "lubrication_model = tangential; disp_max = 1e-3;")
    f = tmp_path / "p.txt"
    write_lfdem_params(p, f)
    q = read_lfdem_params(f)
    assert {k: (v.value, v.unit) for k, v in q.items()} == {k: (v.value, v.unit) for k, v in p.items()}


_finite_pos = st.floats(min_value=1e-9, max_value=1e9, allow_nan=False, allow_infinity=False)
_finite = st.floats(min_value=-1e9, max_value=1e9, allow_nan=False, allow_infinity=False)
_str_alphabet = st.characters(whitelist_categories=("Ll", "Lu", "Nd"), whitelist_characters=" ;#=/*_-.",
                              max_codepoint=127)


def _value_for(spec):
    if spec.kind == "bool":
        return st.booleans().map(lambda b: LfdemValue(b))
    if spec.kind == "int":
        if spec.choices:
            return st.sampled_from(spec.choices).map(LfdemValue)
        return st.integers(0, 10**6).map(LfdemValue)
    if spec.kind == "str":
        if spec.choices:
            return st.sampled_from(spec.choices).map(LfdemValue)
        return st.text(_str_alphabet, max_size=12).map(LfdemValue)
    nums = _finite_pos if spec.check is not None else _finite
    if spec.kind == "float":
        return nums.map(LfdemValue)
    units = st.sampled_from(sorted(UNIT_SUFFIXES))
    if spec.kind == "itime":
        units = st.one_of(st.none(), units)
    return st.builds(LfdemValue, nums, units)


@st.composite
def _param_sets(draw):
    keys = draw(st.lists(st.sampled_from(sorted(KEYS)), unique=True, max_size=15))
    return {k: draw(_value_for(KEYS[k])) for k in keys}


_junk = st.sampled_from(["", " ", "\n", "\t", "/* c */", "/* multi\nline */", "# hash\n", "// slashes\n"])
_sep = st.sampled_from(["", " ", "\t", " /* c */ ", "\n"])


@settings(max_examples=150, suppress_health_check=[HealthCheck.too_slow])
@given(_param_sets(), st.lists(st.tuples(_junk, _sep, _sep, _sep, _junk), min_size=15, max_size=15))
def test_property_valid_files_roundtrip(params, layout):

    parts = []
    for (k, v), (pre, s1, s2, s3, post) in zip(params.items(), layout):
        parts.append(f"{pre}{k}{s1}={s2}{format_value(v)}{s3};{post}")
    text = "".join(parts)
    got = parse_lfdem_params(text, "h.txt")
    assert list(got) == list(params)
    for k, v in params.items():
        assert (got[k].value, got[k].unit) == (v.value, v.unit), (k, text)
    again = parse_lfdem_params(format_lfdem_params(got), "h2.txt")
    assert {k: (v.value, v.unit) for k, v in again.items()} == {k: (v.value, v.unit) for k, v in got.items()}


_garbage_alphabet = st.sampled_from(list("abkn_tl =;\"/*#\n01.e-+hcr") + ["kn", "lub_max_gap", "true", "/*", "*/"])


@settings(max_examples=300)
@given(st.one_of(st.text(max_size=200), st.lists(_garbage_alphabet, max_size=60).map("".join)))
def test_property_garbage_only_input_file_error(text):
    try:
        res = parse_lfdem_params(text, "g.txt")
    except InputFileError as exc:
        assert str(exc).startswith("g.txt")
    else:
        for k, v in res.items():
            assert k in KEYS and isinstance(v, LfdemValue)
        # resolution either works or fails cleanly
        try:
            convert_units(res, "rate", 0.1, "cl", filename="g.txt")
        except InputFileError:
            pass
