"""Property-based tests (issue 5, item 5): the TOML config parser/merge, the LF_DEM readers
on the CLI path, and the network-analysis invariants."""
from __future__ import annotations

import inspect
import json
import math
import re
import string
from dataclasses import fields

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shearnet.config import DEFAULTS, build_simulation, default_config, load_toml, merge
from shearnet.plugins import get_registry
from shearnet.errors import ConfigError, InputFileError, ShearnetError
from shearnet.schema import BY_NAME, OPEN_SECTIONS
from shearnet.units import parse_quantity

from . import cases as C

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.function_scoped_fixture])

# ------------------------------------------------------------------------------ config
pos = st.floats(1e-6, 1e6, allow_nan=False, allow_infinity=False)
nonneg = st.floats(0.0, 1e3, allow_nan=False, allow_infinity=False)
finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)

#: valid values per (section, key) of the closed sections
VALID = {
    "system": {"N": st.integers(2, 10**6), "phi": st.floats(1e-6, 0.7399, exclude_max=True), "size_ratio": pos,
               "seed": st.integers(0, 2**62)},
    # (a rate in 'h' units is 1 by definition: unit = "h" with another rate is refused)
    "flow": {"control": st.just("rate"), "rate": pos, "stress": pos, "unit": st.sampled_from(["cl", "r"])},
    # (lub_max_gap >= 1 is refused with tangential lubrication, the default)
    "hydro": {"lubrication": st.sampled_from(["none", "normal", "tangential"]), "delta": pos,
              "lub_max_gap": st.floats(1e-6, 1.0, exclude_max=True),
              "sd_coeff": pos, "interaction_range": finite, "rotational_stresslet": st.sampled_from(["YM", "YH"]),
              "einstein_stresslet": st.booleans()},
    "run": {"strain": pos, "sample_interval": pos, "frame_interval": pos, "checkpoint_interval": pos,
            "sample_phase": nonneg, "frame_phase": nonneg, "max_overlap": pos},
    "output": {"frames": st.booleans(), "particle_stress": st.booleans(),
               "compression": st.sampled_from(["", "gzip"]), "flush_interval": nonneg},
    "analysis": {"network": st.booleans(), "backend": st.sampled_from(["numba", "networkx"])},
}
#: a string that starts like a number is a quantity, checked against the run's units at merge
PARAM_VALUES = st.one_of(finite, st.booleans(), st.sampled_from(["2000h", "0.5kn", "1e3"]),
                         st.text(string.ascii_letters + string.digits + ".-", max_size=8).filter(
                             lambda s: not re.match(r"^[-+]?(\d|\.\d)", s)))


@st.composite
def valid_raw(draw):
    raw = {}
    for sec, keys in VALID.items():
        if draw(st.booleans()):
            chosen = draw(st.lists(st.sampled_from(sorted(keys)), unique=True, max_size=len(keys)))
            raw[sec] = {k: draw(keys[k]) for k in chosen}
    if draw(st.booleans()):  # an open section: model name + any parameters (checked by the model)
        params = draw(st.dictionaries(st.sampled_from(["mu", "kn", "kt", "critical_load", "x1"]), PARAM_VALUES,
                                      max_size=3))
        raw["contact"] = {"model": draw(st.sampled_from(["critical_load", "coulomb", "frictionless"])), **params}
    if draw(st.booleans()):
        raw["forces"] = [{"model": "repulsion", "length": draw(pos)}]
    return raw


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "inf" if v == math.inf else "-inf" if v == -math.inf else "nan" if v != v else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    raise TypeError(v)


def to_toml(raw: dict) -> str:
    out = []
    for sec, val in raw.items():
        if sec == "forces":
            for f in val:
                out.append("[[forces]]")
                out += [f"{k} = {_toml_value(v)}" for k, v in f.items()]
            continue
        out.append(f"[{sec}]")
        out += [f"{k} = {_toml_value(v)}" for k, v in val.items()]
    return "\n".join(out) + "\n"


@FAST
@given(raw=valid_raw())
def test_valid_configs_round_trip_through_merge_toml_and_json(raw, tmp_path):
    cfg = merge(default_config(), raw)
    for sec, val in raw.items():  # every given value is there, every other key has its default
        if sec == "forces":
            assert cfg["forces"] == val
            continue
        for k, v in val.items():
            assert cfg[sec][k] == v
        for k, v in DEFAULTS[sec].items():
            if k not in val and not (sec == "contact" and val.get("model", "critical_load") != "critical_load"):
                assert cfg[sec][k] == v
    assert merge(default_config(), cfg) == cfg  # idempotent
    assert merge(cfg, {}) == cfg
    # the run file stores the config as JSON; a resume merges it again: must be the same config
    assert merge(default_config(), json.loads(json.dumps(cfg))) == cfg
    p = tmp_path / "c.toml"
    p.write_text(to_toml(raw))
    assert load_toml(p) == cfg


@FAST
@given(valid_raw(), valid_raw())
def test_merge_overlays_in_order(a, b):
    ab = merge(merge(default_config(), a), b)
    for sec, val in b.items():
        if sec in VALID:
            for k, v in val.items():
                assert ab[sec][k] == v
    for sec, val in a.items():
        if sec in VALID:
            for k, v in val.items():
                if k not in b.get(sec, {}):
                    assert ab[sec][k] == v


garbage = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True),
              st.text(max_size=10)),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=6), children, max_size=3),
    max_leaves=8)


#: every key of every section (a garbage table often names a real key, of the wrong section too)
ALL_KEYS = sorted({k for sec in DEFAULTS.values() for k in sec})
_DECLARED = {"int": (int,), "float": (int, float), "str": (str,), "bool": (bool,), "None": (type(None),),
             "list": (list, tuple)}


def wrong_type(sec: str, key: str, value) -> bool:
    """``value`` can never be valid for the closed-section key ``[sec] key``: not of a type its
    schema annotation declares (``bool`` is not a number) or a non-finite number. Read from the
    declarations (shearnet.schema's annotations), not from the validation code."""
    words = [w.strip() for w in next(f.type for f in fields(BY_NAME[sec]) if f.name == key).split("|")]
    types = tuple(t for w in words for t in _DECLARED[w])
    if isinstance(value, bool):
        return "bool" not in words
    if not isinstance(value, types):
        return True
    return isinstance(value, float) and not math.isfinite(value)


def _named_in(msg: str, raw: dict) -> bool:
    """The error message names a section of ``raw`` and, if it names a closed-section key
    (``[sec] key``), one that ``raw`` gives."""
    if not any(f"[{s}]" in msg for s in raw):
        return False
    m = re.search(r"\[(\w+)\] (\w+)", msg)
    if m and m[1] in VALID and m[2] in DEFAULTS[m[1]]:
        return isinstance(raw.get(m[1]), dict) and m[2] in raw[m[1]]
    return True


@st.composite
def garbage_config(draw):
    """Up to four tables: a section (or any name) holding garbage, or a table of garbage values
    under its own keys (half the time: so a known key gets a bad value) or under any name."""
    raw = {}
    for _ in range(draw(st.integers(1, 4))):
        sec = draw(st.one_of(st.sampled_from(sorted(DEFAULTS) + ["forces"]), st.text(max_size=8)))
        own = sorted(DEFAULTS.get(sec, {}))
        keys = st.sampled_from(own) if own and draw(st.booleans()) else st.one_of(st.sampled_from(ALL_KEYS),
                                                                                    st.text(max_size=12))
        tables = st.dictionaries(keys, garbage, max_size=4)
        if sec == "forces":
            tables = st.lists(st.fixed_dictionaries({"model": garbage}), max_size=2)
        raw[sec] = draw(st.one_of(garbage, tables))
    return raw


@settings(max_examples=150, deadline=None)
@given(garbage_config())
def test_garbage_configs_raise_config_error_naming_the_problem(raw):
    """Any table: a ConfigError naming what is wrong, or a config in which every value is of
    its declared type (a model name where a model is selected)."""
    try:
        cfg = merge(default_config(), raw)
    except ConfigError as exc:
        assert _named_in(str(exc), raw), (str(exc), raw)
        return
    for sec, val in raw.items():
        if sec == "forces":
            assert all(isinstance(f["model"], str) and f["model"] for f in val), val
            continue
        assert sec in DEFAULTS and isinstance(val, dict), sec
        for k, v in val.items():
            if sec in VALID:
                assert not wrong_type(sec, k, v), f"accepted [{sec}] {k} = {v!r}"
    for sec, sel in OPEN_SECTIONS.items():
        assert isinstance(cfg[sec][sel], str) and cfg[sec][sel], f"accepted [{sec}] {sel} = {cfg[sec][sel]!r}"


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_garbage_value_for_a_known_key_raises_config_error_naming_it(data):
    sec = data.draw(st.sampled_from(sorted(VALID)))
    key = data.draw(st.sampled_from(sorted(DEFAULTS[sec])))
    value = data.draw(garbage)
    try:
        cfg = merge(default_config(), {sec: {key: value}})
    except ConfigError as exc:
        assert f"[{sec}] {key}" in str(exc)
        return
    assert not wrong_type(sec, key, value), f"accepted [{sec}] {key} = {value!r}"
    # ([flow] rate and stress are stored as numbers: "5", "5cl" → 5.0)
    assert cfg[sec][key] == value or (sec == "flow" and cfg[sec][key] == parse_quantity(value)[0])


SMALL = {"system": {"N": 20, "phi": 0.3, "seed": 1}}


def declared_parameters(cls) -> dict[str, str]:
    """Parameter → annotation of the constructors of a registered model along its MRO (what
    the model declares, read with inspect, not through shearnet.config)."""
    out: dict[str, str] = {}
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if callable(init) and klass is not object:
            for name, par in inspect.signature(init).parameters.items():
                if name != "self" and par.kind not in (par.VAR_KEYWORD, par.VAR_POSITIONAL):
                    out.setdefault(name, par.annotation if isinstance(par.annotation, str) else "")
    return out


@settings(max_examples=40, deadline=None)
@given(section=st.sampled_from(["contact", "integrator", "solver"]),
       params=st.dictionaries(st.sampled_from(["mu", "kn", "kt", "critical_load", "clm_bound", "rtol", "maxiter",
                                               "disp_max", "dt", "fixed_dt", "zz"]), garbage, min_size=1, max_size=2))
def test_garbage_model_parameters_raise_shearnet_errors_naming_them(section, params):
    """Building the simulation (where plugins check their parameters) raises nothing but a
    ShearnetError (the CLI turns those into exit status 2) naming the section and a parameter
    given; what it accepts is a parameter the model declares, of a type it declares."""
    kind, sel = {"contact": ("force_model", ("model", "critical_load")),
                 "integrator": ("integrator", ("method", "predictor_corrector")),
                 "solver": ("solver", ("name", "cg"))}[section]
    raw = {**SMALL, section: {sel[0]: sel[1], **params}}
    try:
        build_simulation(merge(default_config(), raw))
    except ShearnetError as exc:
        msg = str(exc)
        assert f"[{section}]" in msg and any(re.search(rf"\b{k}\b", msg) for k in params), msg
        return
    declared = declared_parameters(get_registry().get(kind, sel[1]))
    for k, v in params.items():
        assert k in declared, f"accepted the undeclared parameter {k} = {v!r}"
        words = [w.strip() for w in declared[k].split("|")]
        if all(w in _DECLARED for w in words):
            types = tuple(t for w in words for t in _DECLARED[w])
            assert isinstance(v, types) and (not isinstance(v, bool) or "bool" in words), f"accepted {k} = {v!r}"


# ------------------------------------------------------------------------------ LF_DEM readers
def _mutate(text: str, data) -> str:
    kind = data.draw(st.sampled_from(["delete", "insert", "replace_token", "duplicate_line", "truncate"]))
    if not text:
        return text
    i = data.draw(st.integers(0, len(text) - 1))
    if kind == "delete":
        j = data.draw(st.integers(i, min(len(text), i + 5)))
        return text[:i] + text[j:]
    if kind == "insert":
        return text[:i] + data.draw(st.text(";=#/* \n0123456789abcehlrnx.-+", min_size=1, max_size=4)) + text[i:]
    if kind == "truncate":
        return text[:i]
    lines = text.splitlines(keepends=True)
    k = data.draw(st.integers(0, len(lines) - 1))
    if kind == "duplicate_line":
        return "".join(lines[: k + 1] + lines[k:])
    toks = lines[k].split(" ")
    t = data.draw(st.integers(0, len(toks) - 1))
    toks[t] = data.draw(st.sampled_from(["nan", "inf", "-1", "0", "1e400", "x", "", "1h", "-0.5cl", "1e-300", "7"]))
    lines[k] = " ".join(toks)
    return "".join(lines)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_lfdem_parameter_files_give_input_errors_only(data, tmp_path):
    from shearnet.io.lfdem.compat import lfdem_to_config

    par = tmp_path / "p.txt"
    conf = tmp_path / "c.dat"
    if not conf.exists():
        conf.write_text(C.base_dat())
    par.write_text(_mutate(C.BASE_PARAMS, data))
    try:
        cfg = lfdem_to_config(par, conf, rate="0.1cl")
    except ShearnetError:
        return
    assert cfg["run"]["strain"] > 0  # what was accepted is a valid config
    merge(default_config(), cfg)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_configuration_files_give_input_errors_only(data, tmp_path):
    from shearnet.io.lfdem.config import read_configuration

    conf = tmp_path / "c.dat"
    conf.write_text(_mutate(C.base_dat(), data))
    try:
        c = read_configuration(conf)
    except InputFileError:
        return
    # accepted: a usable configuration (finite, inside the box, positive radii, no big overlap)
    assert np.isfinite(c.positions).all() and (c.radii > 0).all()
    assert ((c.positions >= 0) & (c.positions < c.box)).all()
    assert c.min_reduced_gap()[0] > -0.2


# ------------------------------------------------------------------------------ analysis
@st.composite
def random_frame(draw):
    from shearnet.analysis import Frame

    n = draw(st.integers(2, 40))
    all_pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    m = draw(st.integers(0, min(len(all_pairs), 3 * n)))
    idx = draw(st.lists(st.integers(0, len(all_pairs) - 1), min_size=m, max_size=m, unique=True))
    pairs = np.array([all_pairs[k] for k in sorted(idx)], dtype=np.int64).reshape(-1, 2)
    state = np.array(draw(st.lists(st.sampled_from([1, 2, 3]), min_size=len(pairs), max_size=len(pairs))),
                     dtype=np.int8)
    L = 10.0
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    positions = rng.random((n, 3)) * L
    stress = rng.normal(size=(n, 6))
    return Frame(positions=positions, radii=np.where(np.arange(n) % 2, 1.4, 1.0), box=np.full(3, L),
                 pairs=pairs, state=state, le_offset=float(rng.random() * L), stress=stress,
                 stress_hydro=0.5 * stress, stress_contact=0.5 * stress)


def _analyze(frame):
    from shearnet.analysis import analyze

    return analyze(frame)


@settings(max_examples=80, deadline=None)
@given(random_frame())
def test_analysis_invariants(frame):
    r = _analyze(frame)
    deg, core = r.degree[0], r.coreness[0]
    n = frame.n
    # degree = number of frictional contacts
    fr = np.isin(frame.state, (2, 3))
    want_deg = np.bincount(frame.pairs[fr].ravel(), minlength=n)
    assert np.array_equal(deg, want_deg)
    assert (core <= deg).all()  # coreness <= degree
    # k-cores nested and each the maximal subgraph of min degree k (networkx on the LCC)
    g = _frictional_graph(frame)
    comps = sorted(nx.connected_components(g), key=len, reverse=True)
    lcc = comps[0] if comps and len(comps[0]) >= 2 else set()
    assert r.lcc_size[0] == len(lcc)  # 0 without any frictional contact
    want_core = np.zeros(n, int)
    if lcc:
        for node, k in nx.core_number(g.subgraph(lcc)).items():
            want_core[node] = k
    if lcc and sum(len(c) == len(lcc) for c in comps) == 1:  # unique LCC
        assert np.array_equal(core, want_core)
    prev = None
    for k in range(r.kmax + 1):
        members = set(np.flatnonzero(core >= k))
        if prev is not None:
            assert members <= prev
        if k >= 1:
            sub = g.subgraph(members)
            assert all(d >= k for _, d in sub.degree())
        prev = members
    # f_k: sums to 1 over all k, and over k >= 1 to the LCC fraction
    fk = r.f_k[0]
    assert math.isclose(fk.sum(), 1.0, rel_tol=0, abs_tol=1e-12)
    if r.lcc_size[0] >= 2:
        assert math.isclose(fk[1:].sum(), r.lcc_fraction[0], rel_tol=0, abs_tol=1e-12)
    assert np.array_equal(r.shell_size[0], np.bincount(core, minlength=r.kmax + 1))


@settings(max_examples=100, deadline=None)
@given(random_frame(), st.integers(0, 2**32 - 1))
def test_analysis_unchanged_by_relabelling_particles(frame, seed):
    from shearnet.analysis import Frame

    n = frame.n
    perm = np.random.default_rng(seed).permutation(n)  # new label of old particle i is perm[i]
    inv = np.argsort(perm)
    p = perm[frame.pairs]
    p.sort(axis=1)
    relabelled = Frame(positions=frame.positions[inv], radii=frame.radii[inv], box=frame.box, pairs=p,
                       state=frame.state, le_offset=frame.le_offset, stress=frame.stress[inv],
                       stress_hydro=frame.stress_hydro[inv], stress_contact=frame.stress_contact[inv])
    a, b = _analyze(frame), _analyze(relabelled)
    assert np.array_equal(a.degree[0], b.degree[0][perm])
    for name in ("n", "Z", "Z2", "n_clusters", "lcc_size"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    if _lcc_tied(frame):  # two largest components of equal size: which is "the" LCC is a label choice
        return
    assert np.array_equal(a.coreness[0], b.coreness[0][perm])
    for name in ("max_coreness", "shell_size", "percolating", "n_core_clusters", "largest_core_cluster"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.allclose(a.lcc_extent, b.lcc_extent, rtol=0, atol=1e-12)
    assert np.array_equal(np.sort(a.core_cluster_size), np.sort(b.core_cluster_size))
    for name in ("core_stress", "core_stress_hydro", "core_stress_contact"):
        assert np.allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12, equal_nan=True), name


def _frictional_graph(frame) -> nx.Graph:
    """The frame's particles joined by its frictional contacts (states 2 and 3)."""
    g = nx.Graph()
    g.add_nodes_from(range(frame.n))
    g.add_edges_from(map(tuple, frame.pairs[np.isin(frame.state, (2, 3))]))
    return g


def _lcc_tied(frame) -> bool:
    sizes = sorted((len(c) for c in nx.connected_components(_frictional_graph(frame))), reverse=True)
    return len(sizes) > 1 and sizes[0] == sizes[1]


@pytest.mark.parametrize("backend", ["numba", "networkx"])
def test_empty_and_complete_graph_edge_cases(backend):
    from shearnet.analysis import Frame, analyze

    n = 5
    empty = Frame(positions=np.random.default_rng(0).random((n, 3)) * 10, radii=np.ones(n), box=np.full(3, 10.0),
                  pairs=np.zeros((0, 2)), state=np.zeros(0))
    r = analyze(empty, backend=backend)
    assert (r.degree == 0).all() and (r.coreness == 0).all() and r.f_k[0].sum() == 1.0
    full = Frame(positions=empty.positions, radii=np.ones(n), box=np.full(3, 10.0),
                 pairs=[(i, j) for i in range(n) for j in range(i + 1, n)], state=np.full(10, 2))
    r = analyze(full, backend=backend)
    assert (r.coreness == n - 1).all() and r.lcc_fraction[0] == 1.0 and r.f_k[0][n - 1] == 1.0
