"""Why shearnet's and LF_DEM's 0.1 cl N = 500 trajectories part after strain ≈ 0.08 (issue 11).

Runs the reference scene (``shearnet lfdem -r 0.1cl`` path) unperturbed and with perturbations
that change nothing but round-off-sized details, and records per sample the stress by group,
Z and Z_f, and per step the particle positions and the set of frictional contacts:

* ``pos1e-12``: every coordinate moved by a uniform random amount of at most 1e-12;
* ``permuted``: the particles relabelled (every sum runs in another order);
* ``rtol1e-10``: the CG residual tolerance 1e-10 instead of 1e-6 (LF_DEM solves directly);
* ``slip-after``: v_slip,max over the contacts active *after* the interaction update (with the slip
  speed of the stretch increment, 0 for contacts formed in the update), the set LF_DEM's
  System::updateInteractions tests (it checks ``contact.is_active()`` after ``updateState``);
* ``zero-step``: before every sample an interaction update of length 0 with the velocities at the
  sample configuration (activates the pairs found by the last search, re-evaluates the slip speeds
  that set the next dt) — what LF_DEM's System::timeEvolution does with its extra ``calc_stress``
  step after the output instant is reached (dt = 0 there);
* ``predictor-sample``: the stress of each sample evaluated inside the step that lands on it, at
  the predicted configuration X' with the corrector's velocities (the trajectory is unchanged):
  what an LF_DEM whose last step before an output is the ``calc_stress`` step reports;
* ``dispmax0.999`` / ``dispmax0.5``: every time step 0.1 % / 50 % shorter (disp_max 0.999e-3 /
  0.5e-3): the size of the time-discretisation part of the sample values.

Usage: ``python benchmarks/clm_divergence.py OUT.npz [variants ...]`` (≈ 1 min per variant on an
idle core); ``python benchmarks/clm_divergence.py --report OUT.npz [MORE.npz ...]`` prints the comparison tables
(against LF_DEM's ``data_`` file and against the unperturbed run), docs/physics.md quotes them.
Variants combine with ``+`` (``zero-step+slip-after``).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from shearnet.config import build_simulation
from shearnet.io.lfdem.compat import lfdem_to_config
from shearnet.io.lfdem.config import read_configuration

CLM = Path(__file__).resolve().parents[1] / "tests" / "data" / "lfdem" / "lfdem-clm-N500"
PARAMS = CLM / "clm_mu1.txt"
CONF = CLM / "D3N500VF0.56Bidi1.4_0.5Cubic_1_.dat"
END = 0.3
GROUPS = ("contact", "dashpot", "hydro")


class _Record:
    """Per-sample stresses and per-step positions / frictional contact sets (original labels)."""

    def __init__(self, inverse: np.ndarray) -> None:
        self.inv = inverse  # original label of shearnet particle k
        self.samples: list[list[float]] = []
        self.step_strain: list[float] = []
        self.step_pos: list[np.ndarray] = []
        self.step_fric: list[np.ndarray] = []

    def write(self, sim, smp) -> None:
        smp = getattr(self, "inner", {}).get(round(smp.strain, 6), smp)
        d = smp.derived
        dg = sim.diagnostics()
        self.samples.append([smp.strain, d["viscosity"], *(d[f"viscosity_{g}"] for g in GROUPS),
                             dg["contacts_per_particle"], dg["frictional_contacts_per_particle"], dg["min_gap"]])

    def step(self, sim) -> None:
        pl, n = sim.pairs, sim.state.n
        self.step_strain.append(sim.state.strain)
        pos = np.empty_like(sim.state.pos)
        pos[self.inv] = sim.state.pos
        self.step_pos.append(pos)
        fr = pl.state >= 2
        a, b = self.inv[pl.i[fr]], self.inv[pl.j[fr]]
        self.step_fric.append(np.sort(np.minimum(a, b) * n + np.maximum(a, b)))


def run(variant: str) -> _Record:
    cfg = lfdem_to_config(PARAMS, CONF, rate="0.1cl")
    conf = read_configuration(CONF)
    pos, rad = conf.positions.copy(), conf.radii.copy()
    n = len(rad)
    perm = np.arange(n)
    if variant == "pos1e-12":
        pos += np.random.default_rng(1).uniform(-1e-12, 1e-12, pos.shape)
    elif variant == "permuted":
        perm = np.random.default_rng(2).permutation(n)
    elif variant == "rtol1e-10":
        cfg["solver"]["rtol"] = 1e-10
    elif variant.startswith("dispmax"):
        cfg["integrator"]["disp_max"] *= float(variant[len("dispmax"):])
    elif not set(variant.split("+")) <= {"reference", "slip-after", "zero-step", "predictor-sample"}:
        raise SystemExit(f"unknown variant {variant!r}")
    sim = build_simulation(cfg, initial=(pos[perm], rad[perm], conf.box, conf.le_offset))
    if "slip-after" in variant.split("+"):
        update = sim.update_interactions

        def update_after(vel, dt, save_old):
            update(vel, dt, save_old)
            pl = sim.pairs
            on = pl.state >= 1
            sim.max_slip = float(pl.vslip[on].max()) if on.any() else 0.0

        sim.update_interactions = update_after
    if "zero-step" in variant.split("+"):
        fire = sim._fire

        def fire_after_zero_step(strain):
            if sim.steps:
                sim.update_interactions(sim.velocities(), 0.0, save_old=True)
            fire(strain)

        sim._fire = fire_after_zero_step
    rec = _Record(perm)
    if "predictor-sample" in variant.split("+"):
        rec.inner = {}
        displace, update = sim.displace, sim.update_interactions
        phase = {"n": 0}

        def displace_count(*a, **k):
            phase["n"] += 1
            displace(*a, **k)

        def update_and_sample(vel, dt, save_old):
            update(vel, dt, save_old)
            st = sim.state
            lands = abs(st.strain / 0.01 - round(st.strain / 0.01)) < 1e-7
            if save_old and lands and phase["n"] % 2 == 1:  # after the predictor move of a landing step
                smp = sim.sample(per_particle=False)
                comps = sim._last_components
                rec.inner[round(st.strain, 6)] = smp
                sim._vel = None  # the corrector solves on its own (the trajectory stays the reference's)
                sim._components = None
                sim._last_components = comps

        sim.displace, sim.update_interactions = displace_count, update_and_sample
    sim.add_writer(rec, 0.01)
    sim.run(END, progress=rec.step)
    rec.steps = sim.steps
    return rec


def main(argv: list[str]) -> None:
    if argv and argv[0] == "--report":
        z = {}
        for path in argv[1:]:
            with np.load(path) as f:
                z.update({k: f[k] for k in f.files})
        report(z)
        return
    out, variants = argv[0], argv[1:] or ["reference", "pos1e-12", "permuted", "rtol1e-10"]
    res = {}
    for v in variants:
        r = run(v)
        res[f"{v}/samples"] = np.array(r.samples)
        res[f"{v}/strain"] = np.array(r.step_strain)
        res[f"{v}/pos"] = np.array(r.step_pos)
        lens = np.array([len(f) for f in r.step_fric])
        res[f"{v}/fric_len"] = lens
        res[f"{v}/fric"] = np.concatenate(r.step_fric) if lens.sum() else np.zeros(0, int)
        print(v, "steps", r.steps, flush=True)
    np.savez_compressed(out, **res)


def _lfdem() -> np.ndarray:
    ref = np.loadtxt(next(CLM.glob("data_*.dat")), comments="#")
    # strain, η, η_contact, η_dashpot, η_hydro, Z, Z_f, min gap (data_ columns 2, 4–7, 18, 19, 15)
    return ref[:, [1, 3, 4, 5, 6, 17, 18, 14]]


def _fric_sets(z, v):
    lens = z[f"{v}/fric_len"]
    flat = z[f"{v}/fric"]
    return np.split(flat, np.cumsum(lens)[:-1])


def report(z) -> None:
    variants = sorted({k.split("/")[0] for k in z}, key=lambda v: v != "reference")
    ref = z["reference/samples"]
    lf = _lfdem()[: len(ref)]
    cols = ("eta", "eta_c", "eta_d", "eta_h", "Z", "Z_f")

    def part(a, b, label):
        rel = np.abs(a[:, 1] / b[:, 1] - 1)
        first = a[np.argmax(rel > 0.01), 0] if (rel > 0.01).any() else float("nan")
        win = a[:, 0] >= 0.1 - 1e-9
        rms = np.sqrt(np.mean(rel[win] ** 2))
        mean = abs(a[win, 1].mean() / b[win, 1].mean() - 1)
        late = np.abs(a[win, 2] - b[win, 2]).mean() / np.abs(a[win, 1] - b[win, 1]).mean()
        dz = np.abs(a[win, 6] - b[win, 6]).mean() * 500 / 2
        print(f"{label:28s} max|Δη/η| ≤0.08 {rel[a[:, 0] <= 0.08 + 1e-9].max():.2e}  first >1 %: γ={first:.2f}  "
              f"RMS 0.1–0.3 {rms:.3f}  max {rel[win].max():.3f}  mean {mean:.4f}  "
              f"|Δη_c|/|Δη| {late:.2f}  ⟨|ΔN_f|⟩ {dz:.1f}")
        return rel

    print("per-sample viscosity: shearnet variant against LF_DEM, and against the unperturbed run")
    for v in variants:
        part(z[f"{v}/samples"][: len(lf)], lf, f"{v} vs LF_DEM")
    for v in variants:
        if v != "reference":
            part(z[f"{v}/samples"], ref, f"{v} vs reference")
    print("\nstrain  " + "  ".join(f"{v[:9]:>9s}" for v in variants) + "   LF_DEM  (η;  η_contact)")
    for k in range(len(ref)):
        print(f"{ref[k, 0]:.2f}  " + "  ".join(f"{z[f'{v}/samples'][k, 1]:9.3f}" for v in variants)
              + f"  {lf[k, 1]:9.3f}   " + "  ".join(f"{z[f'{v}/samples'][k, 2]:8.3f}" for v in variants)
              + f"  {lf[k, 2]:8.3f}")
    # step-by-step divergence from the unperturbed run: positions and the first differing contact
    sref = z["reference/strain"]
    pref = z["reference/pos"]
    fref = _fric_sets(z, "reference")
    L = 17.6389
    for v in variants:
        if v == "reference":
            continue
        s = z[f"{v}/strain"]
        p = z[f"{v}/pos"]
        fv = _fric_sets(z, v)
        m = min(len(s), len(sref))
        same = np.abs(s[:m] - sref[:m]) < 1e-9  # steps still in lock-step
        m = int(np.argmin(same)) if not same.all() else m
        d = p[:m] - pref[:m]
        d -= L * np.round(d / L)
        dx = np.abs(d).max(axis=(1, 2))
        flip = next((k for k in range(m) if not np.array_equal(fv[k], fref[k])), None)
        print(f"\n{v}: lock-step to step {m} (γ = {sref[m - 1]:.4f});  max|Δx| at γ ≈ "
              + ", ".join(f"{sref[k]:.3f}: {dx[k]:.1e}" for k in np.linspace(0, m - 1, 8).astype(int)))
        if flip is not None:
            print(f"   first frictional-contact set difference at step {flip + 1}, γ = {sref[flip]:.4f}, "
                  f"max|Δx| then {dx[flip]:.1e}")


if __name__ == "__main__":
    main(sys.argv[1:])
