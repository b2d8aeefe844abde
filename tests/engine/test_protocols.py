"""Shear protocols (issue 16 item 1, docs/protocols.md): oscillatory, reversal and schedule,
against analytic kinematics, the steady viscosity of the same state, the known reversal
transient, resume bit-identity and bad input.

Scenes are small (N = 20–50, frictionless, a few hundred steps) so that the default run stays
short; the N = 100 reversal transient is marked slow, with a short default version.
"""
from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from shearnet.config import default_config, merge
from shearnet.errors import ConfigError
from shearnet.runner import run_config

#: a Newtonian scene: frictionless contacts, lubrication, φ = 0.45 (no shear thickening)
SCENE = {"system": {"N": 50, "phi": 0.45, "seed": 1}, "contact": {"model": "frictionless"},
         "output": {"flush_interval": None}}


def config(flow: dict, run: dict, scene: dict = SCENE) -> dict:
    raw = {k: (dict(v) if isinstance(v, dict) else list(v)) for k, v in scene.items()}
    raw["flow"] = {**raw.get("flow", {}), **flow}
    raw["run"] = {**raw.get("run", {}), **run}
    return merge(default_config(), raw)


def rheology(path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        n = int(f["rheology"].attrs["n_committed"])
        out = {k: ds[:n] for k, ds in f["rheology"].items()}
        for k, ds in f.get("oscillatory", {}).items():
            out[f"oscillatory/{k}"] = ds[()]
        out["frames/le_offset"] = f["frames/le_offset"][: int(f["frames"].attrs["n_committed"])]
        out["frames/strain"] = f["frames/strain"][: int(f["frames"].attrs["n_committed"])]
        out["box"] = f.attrs["box"]
    return out


def assert_offset(r, gamma) -> None:
    """The Lees–Edwards offset of each frame is γ L_z modulo L_x (on the circle)."""
    lx, lz = r["box"][0], r["box"][2]
    d = (r["frames/le_offset"] - gamma * lz + 0.5 * lx) % lx - 0.5 * lx
    assert np.abs(d).max() < 1e-10


# ------------------------------------------------------------------------- bad input ---
@pytest.mark.parametrize("flow,run,words", [
    ({"protocol": "oscillatory"}, {}, "protocol = 'oscillatory' needs amplitude"),
    ({"protocol": "oscillatory", "amplitude": 0.0}, {}, "[flow] amplitude must be > 0"),
    ({"protocol": "oscillatory", "amplitude": -0.1}, {}, "[flow] amplitude must be > 0"),
    ({"protocol": "oscillatory", "control": "stress", "frequency": 1.0, "amplitude": 0.1}, {"cycles": 2},
     "[flow] amplitude does not apply under stress control"),
    ({"protocol": "oscillatory", "control": "stress", "frequency": 1.0}, {},
     "stress-controlled oscillatory shear needs [run] cycles"),
    ({"protocol": "oscillatory", "control": "stress"}, {"cycles": 2}, "needs frequency"),
    ({"protocol": "reversal"}, {}, "needs reverse_at"),
    ({"protocol": "reversal", "reverse_at": [5.0, 3.0]}, {}, "positive and strictly increasing"),
    ({"protocol": "reversal", "reverse_at": [2.0, 2.0]}, {}, "positive and strictly increasing"),
    ({"protocol": "reversal", "reverse_at": [0.0]}, {}, "positive and strictly increasing"),
    ({"protocol": "reversal", "reverse_at": ["5"]}, {}, "must be a list of numbers"),
    ({"protocol": "schedule", "schedule": [{"strain": 1.0, "rate": 0.1, "stress": 1.0}]}, {},
     "schedule step 1 gives both rate and stress"),
    ({"protocol": "schedule", "schedule": [{"strain": 1.0, "stress": 1.0}]}, {},
     "gives stress but [flow] control = 'rate'"),
    ({"protocol": "schedule", "schedule": [{"strain": 1.0, "rate": 0.1}, {"strain": -1.0, "rate": 0.1}]}, {},
     "schedule step 2: strain must be > 0"),
    ({"protocol": "schedule", "schedule": [{"strain": 1.0, "rate": 0.0}]}, {}, "rate must not be 0"),
    ({"protocol": "schedule", "schedule": [{"strain": 1.0, "rte": 0.1}]}, {}, "did you mean 'rate'"),
    ({"protocol": "schedule", "schedule": [{"strain": 1.0}]}, {}, "needs strain (its length"),
    ({"protocol": "schedule", "schedule": [3.0]}, {}, "must be a table"),
    ({"reverse_at": [1.0]}, {}, "[flow] reverse_at does not apply with protocol = 'steady'"),
    ({"protocol": "oscilatory"}, {}, "did you mean 'oscillatory'"),
    ({}, {"cycles": 3}, "[run] cycles is the length of an oscillatory run"),
    ({"protocol": "oscillatory", "amplitude": 0.1}, {"samples_per_cycle": 4}, "samples_per_cycle must be >= 8"),
    ({"protocol": "oscillatory", "amplitude": 0.1}, {"sample_interval": 0.05}, "does not apply under oscillatory shear"),
    ({"protocol": "oscillatory", "amplitude": 0.1}, {"sample_phase": 0.005}, "not a multiple of"),
])
def test_bad_protocol_input_is_one_line_error(flow, run, words):
    with pytest.raises(ConfigError) as exc:
        config(flow, run)
    msg = str(exc.value)
    assert words in msg and "\n" not in msg


# ------------------------------------------------------------------------- schedule ---
def test_schedule_steps_give_the_programmed_rates(tmp_path):
    """Three steps of 0.04 accumulated strain at γ̇ = 0.1, 0.3 and −0.2 (cl): the samples carry
    the programmed rate, the clock accumulates |γ|, the Lees–Edwards strain and offset follow
    ∫γ̇ dt, and the step boundaries are landed on exactly."""
    steps = [{"strain": 0.04, "rate": 0.1}, {"strain": 0.04, "rate": 0.3}, {"strain": 0.04, "rate": -0.2}]
    cfg = config({"protocol": "schedule", "schedule": steps, "rate": 0.1},
                 {"strain": 0.12, "sample_interval": 0.01, "frame_interval": 0.02}, {**SCENE, "system": {"N": 20, "phi": 0.3, "seed": 2}})
    run_config(cfg, tmp_path / "s.h5")
    r = rheology(tmp_path / "s.h5")
    clock = r["strain"]
    assert clock == pytest.approx(np.arange(13) * 0.01, abs=1e-12)
    # the sample at a boundary belongs to the step it starts
    want = np.where(clock < 0.04 - 1e-9, 0.1, np.where(clock < 0.08 - 1e-9, 0.3, -0.2))
    assert r["shear_rate"] == pytest.approx(want, rel=1e-12)
    gamma = np.where(clock <= 0.04, clock, np.where(clock <= 0.08, clock, 0.16 - clock))
    assert r["shear_strain"] == pytest.approx(gamma, abs=1e-12)
    g_frames = np.interp(r["frames/strain"], clock, r["shear_strain"])
    assert_offset(r, g_frames)


# ---------------------------------------------------------------------- oscillatory ---
@pytest.fixture(scope="module")
def small_amplitude(tmp_path_factory):
    """γ₀ = 0.02, γ̇₀ = 0.1 cl (ω = 5), 3 cycles from the packing; and steady shear at ±0.1 cl
    from the same packing to γ = ±γ₀ (the states the oscillation passes through), the
    backward one a one-step schedule at a negative rate."""
    d = tmp_path_factory.mktemp("osc")
    osc = config({"protocol": "oscillatory", "amplitude": 0.02, "rate": 0.1},
                 {"cycles": 3, "frame_interval": 0.5, "checkpoint_interval": 1.0})
    run_config(osc, d / "osc.h5")
    steady = {"strain": 0.02, "sample_interval": 0.001, "frame_interval": 0.02}
    run_config(config({"rate": 0.1}, steady), d / "forward.h5")
    run_config(config({"protocol": "schedule", "rate": 0.1, "schedule": [{"strain": 0.02, "rate": -0.1}]}, steady),
               d / "backward.h5")
    return rheology(d / "osc.h5"), rheology(d / "forward.h5"), rheology(d / "backward.h5"), d / "osc.h5"


def test_oscillatory_kinematics_are_analytic(small_amplitude):
    """γ(t) = γ₀ sin ωt and γ̇ = γ̇₀ cos ωt at 100 samples per cycle on the cycle clock; the
    Lees–Edwards offset follows γ."""
    r = small_amplitude[0]
    c = r["strain"]
    assert len(c) == 301 and c == pytest.approx(np.arange(301) / 100, abs=1e-12)
    phase = 2 * np.pi * c
    assert r["shear_strain"] == pytest.approx(0.02 * np.sin(phase), abs=1e-12)
    assert r["shear_rate"] == pytest.approx(0.1 * np.cos(phase), abs=1e-12)
    w = 0.1 / 0.02  # ω in F_cl/(6πη0a²): time in the run file is in 6πη0a²/F_cl
    assert r["time"] == pytest.approx(phase / w, rel=1e-12)
    assert_offset(r, 0.02 * np.sin(2 * np.pi * r["frames/strain"]))


def test_small_amplitude_loss_modulus_is_the_steady_viscosity(small_amplitude):
    """G″/ω of a small-amplitude oscillation is the steady viscosity of the states it passes
    through: a frictionless overdamped suspension responds quasi-statically, σ = η(γ) γ̇, so
    G″/ω = (1/π)∫ η(γ₀ sin φ) cos²φ dφ with η(γ) of steady shear from the same packing
    (measured: 6.1968 against 6.1972; η itself varies by 4 % over |γ| ≤ γ₀, 6.16–6.26).
    G′ ≪ G″ and the odd higher harmonics are small (linear response)."""
    r, fw, bw, _ = small_amplitude
    w = 0.1 / 0.02
    g1, g2 = r["oscillatory/storage_modulus"], r["oscillatory/loss_modulus"]
    assert list(r["oscillatory/cycle"]) == [0, 1, 2]
    assert bw["shear_strain"][-1] == pytest.approx(-0.02, abs=1e-12)
    gamma = np.concatenate([bw["shear_strain"][::-1], fw["shear_strain"][1:]])
    eta = np.concatenate([bw["viscosity"][::-1], fw["viscosity"][1:]])
    assert eta.max() / eta.min() > 1.015  # the state changes along the path: the test can tell
    phi = np.linspace(0.0, 2 * np.pi, 4000, endpoint=False)
    want = 2.0 * np.mean(np.interp(0.02 * np.sin(phi), gamma, eta) * np.cos(phi) ** 2)
    assert g2 / w == pytest.approx(np.full(3, want), rel=5e-4)
    assert np.all(np.abs(g1) < 1e-4 * g2)
    assert np.all(r["oscillatory/harmonics"][:, 1:] < 3e-3)
    assert np.all(r["oscillatory/harmonics"][:, 0] == 1.0)


def test_run_sheet_reads_the_oscillatory_output(small_amplitude):
    """The single-run sheet (shearnet plot) takes what an oscillatory run writes: its
    Lissajous loops are those of a viscous liquid (elastic loop area π, viscous loop a line)
    and its G′, G″ panel reads /oscillatory."""
    from shearnet.plots.run import loop_area, run_sheet_data

    d = run_sheet_data(small_amplitude[3], discard=0.0)
    assert d["protocol"] == "oscillatory" and len(d["lissajous"]) == 2
    for c in d["lissajous"]:
        assert loop_area(c["gamma"], c["stress"]) == pytest.approx(np.pi, rel=2e-3)
        assert loop_area(c["rate"], c["stress"]) < 0.01
    assert np.array_equal(d["oscillatory"]["loss_modulus"], small_amplitude[0]["oscillatory/loss_modulus"])


def test_stress_controlled_reversal(tmp_path):
    """Stress control, σ = 1 F_cl/(6πa²) reversed at accumulated strain 0.02: the imposed stress
    changes sign at the reversal sample, the rate follows it, the clock keeps counting and
    the Lees–Edwards strain goes back."""
    scene = {**SCENE, "system": {"N": 20, "phi": 0.4, "seed": 2}}
    cfg = config({"control": "stress", "stress": 1.0, "protocol": "reversal", "reverse_at": [0.02]},
                 {"strain": 0.04, "sample_interval": 0.005, "frame_interval": 0.02}, scene)
    run_config(cfg, tmp_path / "r.h5")
    r = rheology(tmp_path / "r.h5")
    c = r["strain"]
    assert c == pytest.approx(np.arange(9) * 0.005, abs=1e-12)
    sign = np.where(c < 0.02 - 1e-9, 1.0, -1.0)
    assert r["stress"][:, 2] == pytest.approx(sign, abs=1e-9)
    assert np.all(r["shear_rate"] * sign > 0)
    assert r["shear_strain"][-1] == pytest.approx(0.0, abs=1e-9)


def test_stress_controlled_oscillation_of_a_viscous_suspension(small_amplitude, tmp_path):
    """σ(t) = σ₀ sin ωt imposed (σ₀ = 0.62 F_cl/(6πa²), ω = 5): the stress samples are the
    target, the strain responds out of phase (γ = σ₀/(η ω)(1 − cos ωt), a viscous liquid) and
    G″/ω from the strain's first harmonic is the viscosity the rate-controlled oscillation
    measured (6.159, 6.172 against 6.197: the path here is γ ∈ [0, 2γ₀], not ±γ₀); G′ small."""
    cfg = config({"control": "stress", "protocol": "oscillatory", "stress": 0.62, "frequency": 5.0},
                 {"cycles": 2, "frame_interval": 0.5, "checkpoint_interval": 1.0})
    run_config(cfg, tmp_path / "s.h5")
    r = rheology(tmp_path / "s.h5")
    c = r["strain"]
    assert c == pytest.approx(np.arange(201) / 100, abs=1e-12)
    assert r["stress"][:, 2] == pytest.approx(0.62 * np.sin(2 * np.pi * c), abs=1e-12)
    eta_rate = small_amplitude[0]["oscillatory/loss_modulus"].mean() / 5.0
    g1, g2 = r["oscillatory/storage_modulus"], r["oscillatory/loss_modulus"]
    assert g2 / 5.0 == pytest.approx(np.full(2, eta_rate), rel=0.01)
    assert np.all(np.abs(g1) < 0.04 * g2)
    assert r["shear_strain"].min() > -1e-3 and r["shear_strain"].max() == pytest.approx(2 * 0.62 / (5 * eta_rate), rel=0.03)


def test_compressed_crystal_is_elastic_with_the_lattice_modulus():
    """A quasi-elastic solid: an FCC crystal (N = 32, cube axes along x, y, z) whose nearest
    neighbours overlap by 1 % (r = 1.98 a), frictionless springs k_n, no lubrication. Every
    particle is a centre of inversion, so a homogeneous shear moves it affinely and the stress
    is the lattice's: G′ = (1/V) Σ_pairs [k r² n_x²n_z² − f r n_z²(1 − n_x²)] = k/A − 6 f r/A³
    (A = √2 r the cubic cell, f = k (2a − r) the pre-load). Measured: G′ = 195831.6 against
    195829.6 (1e-5), G′/G″ = 182."""
    from shearnet.analysis.cycles import cycle_moduli
    from shearnet.config import build_simulation

    r, kn, cells = 1.98, 30000.0, 2
    A = r * math.sqrt(2.0)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    pos = np.array([(np.array([i, j, k]) + b) * A for i in range(cells) for j in range(cells)
                    for k in range(cells) for b in basis]) + 0.25 * A
    cfg = merge(default_config(), {
        "flow": {"protocol": "oscillatory", "amplitude": 0.01, "rate": 1.0, "unit": "h"},
        "hydro": {"lubrication": "none"},
        "contact": {"model": "frictionless", "kn": kn, "contact_relaxation_time": 1e-5}, "run": {"cycles": 2}})
    sim = build_simulation(cfg, initial=(pos, np.ones(len(pos)), np.full(3, cells * A), 0.0))
    rec: dict[str, list] = {"strain": [], "stress": [], "shear_strain": []}

    class Record:
        def write(self, sim, smp):
            rec["strain"].append(smp.strain)
            rec["stress"].append(smp.output.stress["total"])
            rec["shear_strain"].append(sim.state.shear_strain)

    sim.add_writer(Record(), 0.01)
    sim.run(until=2.0)
    res = cycle_moduli({k: np.array(v) for k, v in rec.items()}, cfg["flow"], 100)
    f = kn * (2.0 - r)
    lattice = (kn / A - 6.0 * f * r / A**3) * sim.units.stress_factor  # in F_h/(6πa²), as the run file
    assert res["storage_modulus"] == pytest.approx(np.full(2, lattice), rel=1e-4)
    assert np.all(res["storage_modulus"] > 100 * res["loss_modulus"]) and np.all(res["loss_modulus"] > 0)
    assert np.all(res["harmonics"][:, 1:] < 1e-4)  # linear


# --------------------------------------------------------------------------- resume ---
class _Killed(Exception):
    pass


def _datasets(path) -> dict[str, np.ndarray]:
    """Every committed dataset of /rheology, /frames and /oscillatory, and the checkpoint."""
    out: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        for g in ("rheology", "frames", "frames/contacts", "oscillatory"):
            if g not in f:
                continue
            n = f[g].attrs.get("n_committed")
            for k, ds in f[g].items():
                if isinstance(ds, h5py.Dataset):
                    out[f"{g}/{k}"] = ds[()] if n is None else ds[: int(n) + (k == "offsets")]
    return out


@pytest.mark.parametrize("protocol", ["oscillatory", "reversal"])
def test_resume_after_a_kill_is_bit_identical(tmp_path, protocol):
    """A run killed a few steps after a checkpoint (past a reversal; half-way through a cycle)
    and resumed ends with every sample, frame and modulus bit-identical to an uninterrupted
    run: the protocol's state is the clock and the time of the checkpoint."""
    scene = {**SCENE, "system": {"N": 20, "phi": 0.4, "seed": 3}}
    if protocol == "oscillatory":
        flow = {"protocol": "oscillatory", "amplitude": 0.05, "rate": 0.1}
        run = {"cycles": 2.0, "checkpoint_interval": 0.5, "frame_interval": 0.125, "samples_per_cycle": 40}
        kill_after = 0.6  # the checkpoint at 0.5 cycles is the last before the kill
    else:
        flow = {"protocol": "reversal", "reverse_at": [0.03, 0.05]}
        run = {"strain": 0.08, "checkpoint_interval": 0.02, "sample_interval": 0.005, "frame_interval": 0.01}
        kill_after = 0.045  # after the first reversal and the checkpoint at 0.04
    cfg = config(flow, run, scene)
    run_config(cfg, tmp_path / "ref.h5")

    def kill(sim):
        if sim.state.strain > kill_after:
            raise _Killed

    with pytest.raises(_Killed):
        run_config(cfg, tmp_path / "run.h5", progress=kill)
    with h5py.File(tmp_path / "run.h5", "r") as f:
        assert int(f["rheology"].attrs["n_committed"]) > 0 and "oscillatory" not in f
    summary = run_config(cfg, tmp_path / "run.h5", resume=True)
    assert not summary["interrupted"]
    got, want = _datasets(tmp_path / "run.h5"), _datasets(tmp_path / "ref.h5")
    assert sorted(got) == sorted(want)
    for k in want:
        assert got[k].shape == want[k].shape and np.array_equal(got[k], want[k], equal_nan=True), k
    if protocol == "reversal":  # the clock went on through the reversals, the strain went back
        assert got["rheology/strain"] == pytest.approx(np.arange(17) * 0.005, abs=1e-12)
        assert got["rheology/shear_strain"][-1] == pytest.approx(0.03 - 0.02 + 0.03, abs=1e-12)
    else:
        assert len(got["oscillatory/cycle"]) == 2


# ------------------------------------------------------------------------- reversal ---
def _reversal(path, n: int, reverse: float, end: float) -> dict[str, np.ndarray]:
    scene = {"system": {"N": n, "phi": 0.5, "seed": 1}, "contact": {"model": "frictionless"},
             "output": {"flush_interval": None, "frames": False}}
    run_config(config({"protocol": "reversal", "reverse_at": [reverse]},
                      {"strain": end, "sample_interval": 0.01, "checkpoint_interval": 1.0}, scene), path)
    return rheology(path)


def test_reversal_viscosity_drops_then_recovers_short(tmp_path):
    """N = 30, φ = 0.5, frictionless, reversal at accumulated strain 0.5: the clock keeps
    counting (the strain goes back to 0 at clock 1), the rate changes sign exactly at the
    reversal, the viscosity drops at once and dips over the next few tenths of strain before it
    recovers (N = 100 version below, slow), because the contacts open: the contact stress
    vanishes within 0.01 of strain after the reversal. (The value at the reversal sample itself
    depends on the trajectory's contact stress at that instant: 3.4 or 6.2 against 8.2–8.3 before,
    in two trajectories that differ at the CG tolerance.)"""
    r = _reversal(tmp_path / "rev.h5", 30, 0.5, 1.0)
    c, eta = r["strain"], r["viscosity"]
    assert c == pytest.approx(np.arange(101) * 0.01, abs=1e-12)
    assert r["shear_strain"] == pytest.approx(np.where(c <= 0.5, c, 1.0 - c), abs=1e-12)
    assert np.all(r["shear_rate"][c < 0.5 - 1e-9] == 0.1) and np.all(r["shear_rate"][c > 0.5 - 1e-9] == -0.1)
    before = eta[(c >= 0.3) & (c < 0.5 - 1e-9)].mean()
    at = eta[np.argmin(np.abs(c - 0.5))]
    after = eta[(c > 0.5 + 1e-9) & (c <= 0.9)]
    assert at < 0.8 * before
    assert after.min() < 0.8 * before
    contact = np.abs(r["stress_contact"]).sum(axis=1)
    loaded = contact[(c >= 0.3) & (c < 0.5 - 1e-9)]
    assert loaded.min() > 0 and np.all(contact[(c > 0.5 + 1e-9) & (c <= 0.53)] < 0.05 * loaded.mean())


@pytest.mark.slow
def test_reversal_transient_at_n100(tmp_path):
    """N = 100, φ = 0.5, frictionless: shear to accumulated strain 2, reverse, 2 more (12000
    steps, ~7 min on a loaded core). The viscosity drops right after the reversal and regains
    its steady value over a strain of order one (Gadala-Maria & Acrivos, J. Rheol. 24, 799
    (1980)). Measured (samples every 0.1 read): η_r ≈ 14.9 over [1, 2), −1.1 at the reversal
    instant, a minimum ≈ 7.5 half a strain later, half the drop regained ≈ 1.3 after the
    reversal, 0.82 of the steady value over the last half strain."""
    r = _reversal(tmp_path / "rev.h5", 100, 2.0, 4.0)
    c, eta = r["strain"], r["viscosity"]
    steady = eta[(c >= 1.0) & (c < 2.0 - 1e-9)].mean()
    after = c > 2.0 + 1e-9
    assert eta[np.argmin(np.abs(c - 2.0))] < 0.3 * steady  # the contact stress unloads at once
    k = np.flatnonzero(after & (c <= 2.8))[np.argmin(eta[after & (c <= 2.8)])]
    dip = eta[k]
    assert dip < 0.7 * steady
    half = np.flatnonzero((c > c[k]) & (eta >= 0.5 * (dip + steady)))
    assert len(half) and 0.5 < c[half[0]] - 2.0 < 1.6, c[half[0]]
    assert eta[c >= 3.5].mean() > 0.7 * steady


def test_the_oscillatory_example_runs(tmp_path):
    """examples/oscillatory.toml (docs/protocols.md) parses as documented and runs; here a
    quarter of a cycle of it (the whole four cycles take about a minute)."""
    from pathlib import Path

    from shearnet.config import load_toml

    cfg = load_toml(Path(__file__).resolve().parents[2] / "examples" / "oscillatory.toml")
    assert (cfg["flow"]["protocol"], cfg["flow"]["amplitude"], cfg["flow"]["rate"]) == ("oscillatory", 0.05, 0.1)
    assert (cfg["run"]["cycles"], cfg["run"]["samples_per_cycle"]) == (4, 100)
    summary = run_config(cfg, tmp_path / "osc.h5", end_strain=0.25)
    assert summary["strain"] == pytest.approx(0.25, abs=1e-12)
    r = rheology(tmp_path / "osc.h5")
    assert r["shear_strain"][-1] == pytest.approx(0.05, abs=1e-12)  # γ₀ at a quarter cycle
