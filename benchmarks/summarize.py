"""Turn pytest-benchmark JSON (``make bench`` → benchmarks/results.json) into the tables and
figures of docs/benchmarks.md.

    python benchmarks/summarize.py [RESULTS.json ...] [--doc docs/benchmarks.md] [--figures docs/figures]
                                   [--stability benchmarks/stability.json]

Several JSON files may be given (e.g. one per benchmark file run separately); later files win
for the same test. Tables are printed, and with ``--doc`` written between the markers
``<!-- summarize:NAME -->`` and ``<!-- /summarize:NAME -->`` of the document (text outside
the markers, e.g. hand-written analysis sections, is kept). Figures: ``bench_scaling.png``,
``bench_time_vs_error.png``, ``bench_breakdown.png``.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TIMERS = ("search", "geometry", "contacts", "assembly", "solve", "stress", "output")
SKIPS = {
    "full": "— (the paper's scene: critical load μ = 1, tangential lubrication, no repulsion)",
    "frictionless": "slip/stretch kernel, tangential springs, Coulomb bookkeeping; slip speed in the step control",
    "frictionless_normal": "as frictionless, with normal lubrication: rotations decouple, the 3N translational "
                           "system (3×3 blocks) replaces the 6N one, ω = 0",
    "frictionless_normal_6n": "as frictionless_normal but forced through the full 6N system (the reduction off)",
    "lubrication_normal": "tangential and rotational lubrication blocks (squeeze only)",
    "lubrication_none": "all lubrication: R is Stokes drag + contact dashpots only",
    "with_repulsion": "(adds) the repulsive force kernel and its right-hand side",
}


def load(paths):
    out, meta = {}, {"files": []}
    for p in paths:
        d = json.loads(Path(p).read_text())
        sn = d.get("shearnet", {})
        meta = {**meta, **sn, "machine": d.get("machine_info", {}).get("cpu", {}).get("brand_raw", "")}
        meta["datetime"] = d.get("datetime", "")
        meta["files"].append((Path(p).name, d.get("datetime", "")[:16], sn.get("commit"), sn.get("loadavg_1min"),
                              sn.get("engine_modified", [])))
        for b in d.get("benchmarks", []):
            out[b["fullname"]] = b
    return out, meta


def by_test(res, name):
    return [b["extra_info"] | {"_name": b["name"], "_stats": b.get("stats", {})}
            for k, b in res.items() if k.split("::")[-1].split("[")[0] == name]


def fmt(x, nd=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if isinstance(x, (int, np.integer)):
        return str(x)
    ax = abs(x)
    if ax != 0 and (ax >= 1e4 or ax < 1e-3):
        return f"{x:.{max(nd - 1, 1)}e}"
    return f"{x:.{nd}g}"


def table(head, rows):
    s = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    s += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(s)


def _pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (imported only when figures are made)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    _pyplot().close(fig)


def _label(e) -> str:
    """The setting of an accuracy result: method and step control."""
    if e["method"] == "adaptive_heun":
        return f"adaptive_heun tol={e['disp_max']:g}"
    return (("PC" if e["method"].startswith("pred") else "Euler")
            + (" slip_rule=frictional" if e.get("slip_rule") == "frictional" else "")
            + (f" dt={e['fixed_dt']:g}" if e.get("fixed_dt") else f" disp_max={e['disp_max']:g}"))


# ----------------------------------------------------------------------------- sections
def engine(res):
    rows, brk = [], []
    for e in sorted(by_test(res, "test_paper_scene_per_unit_strain"), key=lambda e: (e["state"], e["rate"])):
        ref = e.get("lfdem_s_per_strain")
        rr = float(e["rate"][:-2])
        rows.append([e["rate"], e["state"], f"{e['strain_window'][0]:.3f}–{e['strain_window'][1]:.3f}", e["steps"],
                     fmt(e["steps_per_strain"], 4), fmt(e["per_step_ms"]), fmt(e["per_step_cpu_ms"]),
                     fmt(e["s_per_strain"], 4), fmt(e["cpu_per_strain"], 4), fmt(e["cg_iterations_per_solve"]),
                     fmt(ref) if ref else ("(340 at 0.01)" if rr < 0.05 else "—"),
                     fmt(e["cpu_per_strain"] / (ref or (340.0 if rr < 0.05 else math.nan)), 2),
                     fmt(e.get("loadavg"), 2)])
        tot = sum(e["timers"].values()) + max(e["other"], 0)
        brk.append([e["rate"], e["state"]] + [f"{100 * e['timers'].get(k, 0) / tot:.0f} %" for k in TIMERS]
                   + [f"{100 * max(e['other'], 0) / tot:.0f} %"])
    t1 = table(["γ̇", "state", "strain window", "steps", "steps / strain", "ms / step (wall)", "ms / step (CPU)",
                "s / strain (wall)", "s / strain (CPU)", "CG it. / solve", "LF_DEM s / strain", "CPU ratio to LF_DEM",
                "load avg"], rows)
    t2 = table(["γ̇", "state"] + list(TIMERS) + ["other (step logic, numpy glue)"], brk)
    return t1, t2


def fit_exponent(n, y):
    return float(np.polyfit(np.log(n), np.log(y), 1)[0])


def scaling(res, figdir):
    """Thickened tiled states: per-step cost against N, its exponent, memory per particle; the large run."""
    es = sorted(by_test(res, "test_cost_per_step_vs_n"), key=lambda e: e["n"])
    if not es:
        return "", None
    n = np.array([e["n"] for e in es], float)
    cpu = np.array([e["per_step_cpu_ms"] for e in es])
    wall = np.array([e["per_step_ms"] for e in es])
    rss = np.array([e["maxrss_kb"] * 1024.0 for e in es])
    rows = [[e["n"], "×".join(map(str, e["reps"])), fmt(e["pairs_per_particle"]), fmt(e["per_step_ms"]),
             fmt(e["per_step_cpu_ms"]), fmt(1e3 * e["per_step_cpu_ms"] / e["n"]), fmt(e["cg_iterations_per_solve"]),
             fmt(1e3 * e["timers"]["solve"] / e["steps"]), fmt(1e3 * e["timers"]["assembly"] / e["steps"]),
             fmt(1e3 * e["timers"]["search"] / e["steps"]), fmt(e["maxrss_kb"] / 1024, 4), fmt(e.get("loadavg"), 2)]
            for e in es]
    t = table(["N", "tiles", "pairs / particle", "ms / step (wall)", "ms / step (CPU)", "µs / step / particle (CPU)",
               "CG it. / solve", "solve ms / step", "assembly ms / step", "search ms / step", "peak RSS (MB)",
               "load avg"], rows)
    alpha = fit_exponent(n, cpu) if len(n) > 1 else math.nan
    alpha_w = fit_exponent(n, wall) if len(n) > 1 else math.nan
    big = by_test(res, "test_large_run")
    n_rss = np.append(n, [e["n"] for e in big])
    rss_all = np.append(rss, [e["maxrss_kb"] * 1024.0 for e in big])
    lo, hi = int(np.argmin(n_rss)), int(np.argmax(n_rss))
    per_particle = (rss_all[hi] - rss_all[lo]) / (n_rss[hi] - n_rss[lo]) if hi != lo else math.nan
    t += (f"\n\nFit over N = {int(n.min())} … {int(n.max())}: CPU per step ∝ N^{alpha:.2f} (wall: N^{alpha_w:.2f}); "
          f"between the two ends N^{math.log(cpu[-1] / cpu[0]) / math.log(n[-1] / n[0]):.2f}. "
          f"Memory: {per_particle / 1024:.1f} kB per particle (slope of the peak resident set from N = "
          f"{int(n_rss[lo])} to {int(n_rss[hi])}).")
    if big:
        e = big[-1]
        t += (f"\n\nLarge run: N = {e['n']} (tiles {'×'.join(map(str, e['reps']))}), {e['threads']} threads: built in "
              f"{fmt(e['build_s'])} s, {fmt(e['per_step_ms'])} ms per step (wall; {fmt(e['per_step_cpu_ms'])} ms CPU, "
              f"CG {fmt(e['cg_iterations_per_solve'])} it. / solve), then {e['frame_window_steps']} steps to an output "
              f"instant with a stress sample, one rheology row and one frame written ({fmt(e['frame_bytes'] / 2**20)} MB "
              f"file) in {fmt(e['frame_window_s'])} s; η_r = {fmt(e['viscosity'], 5)}; peak resident set "
              f"{fmt(e['maxrss_kb'] / 2**20, 3)} GB.")
    if figdir is not None:
        fig, ax = _pyplot().subplots(figsize=(5, 3.6))
        ax.loglog(n, cpu, "o-", label=f"CPU per step (∝ N^{alpha:.2f})")
        ax.loglog(n, wall, "s--", alpha=0.6, label="wall per step")
        ax.loglog(n, cpu[0] * (n / n[0]) ** 1.1, ":", color="gray", label="N^1.1 goal")
        ax.set_xlabel("N (thickened, tiled)")
        ax.set_ylabel("ms per predictor–corrector step")
        ax.legend(fontsize=8)
        _save(fig, figdir / "bench_scaling.png")
    return t, alpha


LFDEM_REFERENCE = ("LF_DEM (C++, CHOLMOD), N = 500, 0.05 cl from rest to strain 0.5: 5 594 steps, 658 CPU s "
                   "(measured on this machine kind by an earlier session, issue 11)")


def speed(res):
    """Per-step and per-strain cost of the thickened N = 500 state with each step rule."""
    es = sorted(by_test(res, "test_step_rule"), key=lambda e: e["rule"])
    rows = []
    for e in es:
        tm = {k: 1e3 * v / e["steps"] for k, v in e["timers"].items()}
        rows.append([e["rule"] + (" (default)" if e["rule"] == "active" else ""),
                     f"{e['strain_window'][0]:.3f}–{e['strain_window'][1]:.3f}", e["steps"], fmt(e["steps_per_strain"], 4),
                     fmt(e["per_step_ms"]), fmt(e["per_step_cpu_ms"]), fmt(e["cpu_per_strain"], 4),
                     fmt(e["cg_iterations_per_solve"]), fmt(tm.get("solve")), fmt(tm.get("assembly")),
                     fmt(tm.get("search", 0) + tm.get("geometry", 0) + tm.get("contacts", 0)), fmt(e.get("loadavg"), 2)])
    t = table(["slip rule", "strain window", "steps", "steps / strain", "ms / step (wall)", "ms / step (CPU)",
               "CPU s / strain", "CG it. / solve", "solve ms / step", "assembly ms / step",
               "search + geometry + contacts ms / step", "load avg"], rows)
    return t + "\n\nExternal reference: " + LFDEM_REFERENCE + "." if rows else ""


def threads(res):
    es = sorted(by_test(res, "test_thread_scaling"), key=lambda e: e["n"])
    rows = []
    for e in es:
        for k in sorted(e["per_step_ms"], key=int):
            tm = e["timers"][k]
            rows.append([e["n"], k, fmt(e["per_step_ms"][k]), fmt(e["per_step_cpu_ms"][k]), fmt(e["speedup"][k], 3),
                         fmt(tm.get("solve")), fmt(tm.get("assembly")), fmt(e["viscosity"][k], 10),
                         fmt(e["viscosity_max_rel_difference"], 2), fmt(e.get("loadavg"), 2)])
    return table(["N", "threads", "ms / step (wall, best round)", "ms / step (CPU, all threads)", "speed-up (wall)",
                  "solve ms / step", "assembly ms / step", "η_r after the steps", "max rel. difference of η_r",
                  "load avg"], rows) if rows else ""


def tolerance(res):
    es = sorted(by_test(res, "test_cg_tolerance"), key=lambda e: -e["rtol"])
    rows = [[f"{e['rtol']:g}" + (" (default)" if e.get("default") else ""), e["steps"] - e["start_steps"], fmt(e["cpu"]),
             fmt(e["cg_iterations_per_solve"]), fmt(e["pos_error"], 2), fmt(e["viscosity_error"], 2),
             fmt(e.get("loadavg"), 2)] for e in es]
    if not rows:
        return ""
    e = es[0]
    return table(["CG rtol", "steps", "CPU s", "CG it. / solve", "position difference (RMS / a)",
                  "η_r rel. difference", "load avg"], rows) + (
        f"\n\nAgainst rtol = {e['reference_rtol']:g} ({e['reference_steps'] - e['start_steps']} steps, "
        f"{fmt(e['reference_iterations'])} it. / solve, {fmt(e['reference_cpu'])} CPU s) over strain "
        f"{e['window']:g} of the thickened N = 500 state.")


def solvers(res):
    es = by_test(res, "test_solver_on_engine_matrices")
    rows = []
    for e in sorted(es, key=lambda e: (e["state"], e["median_solve_ms"])):
        rows.append([e["state"], e["solver"], e["unknowns"], e["active_pairs"], fmt(e["median_solve_ms"]),
                     fmt(e.get("median_solve_cpu_ms")),
                     fmt(e["max_solve_ms"]), fmt(e["iterations_mean"]) if e["solver"].startswith("cg") else "—",
                     fmt(e["residual_max"], 2), e["solves"]])
    t1 = table(["state", "solver", "unknowns", "interacting pairs", "median ms / solve (wall)",
                "median ms / solve (CPU)", "max ms / solve (wall)",
                "CG iterations", "max residual", "solves"], rows)
    es = by_test(res, "test_engine_step_with_solver")
    rows = [[e["solver"], e["steps"], fmt(e["per_step_ms"]), fmt(e["per_step_cpu_ms"]),
             fmt(1e3 * e["timers"]["solve"] / e["steps"]), fmt(e["last_residual"], 2), fmt(e.get("loadavg"), 2)]
            for e in sorted(es, key=lambda e: e["per_step_cpu_ms"])]
    t2 = table(["solver", "steps", "ms / step (wall)", "ms / step (CPU)", "solve ms / step (wall)", "last residual",
                "load avg"], rows)
    return t1, t2


def skip(res):
    es = by_test(res, "test_step_cost_by_variant")
    rows = []
    vs = es[-1]["variants"] if es and "variants" in es[-1] else {}
    full = vs.get("full")
    for v, e in vs.items():
        saved = (1 - e["per_step_cpu_ms_min"] / full["per_step_cpu_ms_min"]) if full else math.nan
        t = e["timers_ms_per_step_min"]
        rows.append([v, SKIPS.get(v, ""), fmt(e["per_step_cpu_ms_min"]), fmt(e["per_step_cpu_ms_median"]),
                     f"{100 * saved:+.0f} %", fmt(t["contacts"]), fmt(t["assembly"]), fmt(t["solve"]),
                     fmt(e["cg_iterations_per_solve"]), fmt(1e3 * e["solve_ms_per_cg_iteration_min"], 3),
                     fmt(e["steps_per_strain"], 4)])
    t1 = table(["variant", "what it skips", "ms / step (CPU, min)", "ms / step (CPU, median)", "saved vs full (min)",
                "contacts ms / step", "assembly ms / step", "solve ms / step", "CG it. / solve",
                "µs per CG iteration", "steps / strain"], rows)
    if es:
        t1 += (f"\n\n{es[-1]['rounds']} interleaved rounds × {es[-1]['steps_per_round']} steps per variant; "
               "per-component columns are the minimum over rounds.")
    t2 = ""
    ops = by_test(res, "test_sample_operations_vs_step")
    if ops:
        o = ops[-1]
        step = o["step_cpu_ms"]
        sps = o["steps_per_strain"]
        per = 1.0 / o["sample_interval"]
        rows = [["one predictor–corrector step", fmt(o["step_wall_ms"]), fmt(step), "1", fmt(step * sps / 1e3, 3),
                 f"{fmt(sps, 4)} steps / strain"]]
        for k in ("sample_solve_and_stresslets", "last_good_snapshot", "rheology_row", "frame_without_particle_stress",
                  "frame_with_particle_stress", "network_analysis_per_frame"):
            if k not in o["ops_cpu_ms"]:
                continue
            c = o["ops_cpu_ms"][k]
            rows.append([k.replace("_", " "), fmt(o["ops_wall_ms"][k]), fmt(c), fmt(c / step, 2),
                         fmt(c * per / 1e3, 3), f"{100 * c * per / (step * sps):.1f} % of stepping"])
        every = o["ops_cpu_ms"]["sample_solve_and_stresslets"] * sps / 1e3
        t2 = table(["operation (thickened N = 500)", "ms (wall)", "ms (CPU)", "× step", "CPU s / strain at 0.01",
                    "share"], rows)
        t2 += (f"\n\nStresslets at every step instead of every 0.01 strain would cost {fmt(every, 3)} CPU s per unit "
               f"strain, i.e. {fmt(every / (step * sps / 1e3), 2)}× the stepping itself.")
    return t1, t2


def _pareto(points):
    """Indices of points (cost, error) not dominated by another point."""
    keep = []
    for i, (c, e) in enumerate(points):
        if not any((c2 <= c and e2 <= e) and (c2 < c or e2 < e) for k, (c2, e2) in enumerate(points) if k != i):
            keep.append(i)
    return keep


def _match_step(eu, pc, key):
    """For each Euler disp_max, the PC disp_max with the same error (log-log interpolation)."""
    pcs = sorted([(e["disp_max"], e[key]) for e in pc if key in e and e[key] > 0])
    out = []
    if len(pcs) < 2:
        return out
    ld = np.log([p[0] for p in pcs])
    le = np.log([p[1] for p in pcs])
    order = np.argsort(le)
    for e in eu:
        if key not in e or e[key] <= 0:
            continue
        x = math.log(e[key])
        if le.min() <= x <= le.max():
            dpc = math.exp(np.interp(x, le[order], ld[order]))
            out.append((e["disp_max"], e[key], dpc))
    return out


def accuracy(res, figdir):
    es = by_test(res, "test_short_trajectory_error")
    if not es:
        return "", "", ""
    ok = [e for e in es if "unstable" not in e]
    pts = [(e["cpu"], e["pos_error"]) for e in ok]
    front = set(_pareto(pts))
    pts_s = [(e["cpu"], e["stress_error"]) for e in ok]
    front_s = set(_pareto(pts_s))
    rows = []
    for k, e in enumerate(ok):
        rows.append([_label(e) + (" **(default)**" if e.get("default") else ""), e["steps"] - e.get("start_steps", 0),
                     fmt(e["cpu"]),
                     fmt(e["pos_error"], 2), fmt(e["viscosity_error"], 2), fmt(e["stress_error"], 2),
                     fmt(100 * e["max_overlap"], 2), "yes" if k in front else "", "yes" if k in front_s else ""])
    for e in es:
        if "unstable" in e:
            rows.append([_label(e), "—", "—", "unstable", "—", "—", "—", "", e["unstable"][:80]])
    ref = es[0]
    t1 = table(["setting", "steps", "CPU s", "position error (RMS / a)", "η_r rel. error", "stress rel. error",
                "max overlap %", "Pareto (positions)", "Pareto (stress)"], rows)
    t1 += (f"\n\nReference: PC disp_max = {ref['reference_disp_max']:g}, "
           f"{ref['reference_steps'] - ref.get('start_steps', 0)} steps, "
           f"{fmt(ref['reference_cpu'])} CPU s. Window γ = {ref['window'][0]:g} → "
           f"{ref['window'][1]:g}, N = {ref['n']}.")
    eu = [e for e in ok if e["method"] == "euler" and not e.get("fixed_dt")]
    pc = [e for e in ok if e["method"] == "predictor_corrector" and not e.get("fixed_dt")]
    lines = []
    for key in ("pos_error", "stress_error"):
        for d, err, dpc in _match_step(eu, pc, key):
            lines.append([key.replace("_", " "), f"{d:g}", fmt(err, 2), fmt(dpc, 3), fmt(dpc / d, 3)])
    t2 = table(["error measure", "Euler disp_max", "Euler error", "PC disp_max with that error", "step ratio PC / Euler"],
               lines) if lines else "(no overlapping error range between the methods)"
    ls = by_test(res, "test_mean_viscosity")
    t3 = ""
    if ls:
        ref_l = min(ls, key=lambda e: (e["method"] == "euler", e["disp_max"]))
        rows = []
        for e in sorted(ls, key=lambda e: (e["method"], -e["disp_max"])):
            d = e["mean_viscosity"] - ref_l["mean_viscosity"]
            s = math.hypot(e["viscosity_block_error"], ref_l["viscosity_block_error"])
            rows.append([_label(e) + (" **(default)**" if e.get("default") else ""), e["steps"] - e.get("start_steps", 0),
                         fmt(e["cpu"]),
                         fmt(e["mean_viscosity"], 4), fmt(e["viscosity_block_error"], 3),
                         "reference" if e is ref_l else f"{fmt(d, 3)} ({fmt(d / s, 2)} σ)", e.get("unstable", "")[:60]])
        t3 = table(["setting", "steps", "CPU s", "⟨η_r⟩", "block std. error", "difference to reference", "stop"], rows)
        t3 += f"\n\nWindow γ = {ls[0]['window'][0]:g} → {ls[0]['window'][1]:g}, samples every 0.01, 10 blocks."
    if figdir is not None:
        _plot_accuracy(ok, ls, front, figdir)
    return t1, t2, t3


def _plot_accuracy(ok, ls, front, figdir):
    fig, axs = _pyplot().subplots(1, 3 if ls else 2, figsize=(13 if ls else 9, 3.8))
    styles = {("euler", False): ("o-", "C0", "Euler, disp_max"), ("predictor_corrector", False): ("s-", "C1", "PC, disp_max"),
              ("euler", True): ("o:", "C2", "Euler, fixed dt"), ("predictor_corrector", True): ("s:", "C3", "PC, fixed dt"),
              ("adaptive_heun", False): ("^-", "C4", "adaptive_heun, tol"),
              ("predictor_corrector/frictional", False): ("d--", "C5", "PC, disp_max, slip_rule = frictional")}
    for ax, key, yl in ((axs[0], "pos_error", "position error after strain 0.05 (RMS, a)"),
                        (axs[1], "stress_error", "relative stress error after strain 0.05")):
        for (m, fx), (st, col, lab) in styles.items():
            sel = sorted([e for e in ok if e["method"] == m and bool(e.get("fixed_dt")) == fx], key=lambda e: e["cpu"])
            if sel:
                ax.loglog([e["cpu"] for e in sel], [max(e[key], 1e-16) for e in sel], st, color=col, label=lab)
        for e in ok:
            if e.get("default"):
                ax.loglog([e["cpu"]], [max(e[key], 1e-16)], "*", ms=16, mfc="none", mec="k", label="default")
        ax.set_xlabel("CPU seconds of the run")
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3, which="both")
    axs[0].legend(fontsize=7)
    if ls:
        ax = axs[2]
        for m, (st, col) in {"euler": ("o", "C0"), "predictor_corrector": ("s", "C1")}.items():
            sel = [e for e in ls if e["method"] == m]
            ax.errorbar([e["cpu"] for e in sel], [e["mean_viscosity"] for e in sel],
                        yerr=[e["viscosity_block_error"] for e in sel], fmt=st, color=col,
                        label="Euler" if m == "euler" else "PC")
            for e in sel:
                ax.annotate(f"{e['disp_max']:g}", (e["cpu"], e["mean_viscosity"]), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.set_xscale("log")
        ax.set_xlabel("CPU seconds of the run")
        ax.set_ylabel("⟨η_r⟩ ± block std. error")
        ax.legend(fontsize=7)
    _save(fig, figdir / "bench_time_vs_error.png")


def breakdown_figure(res, figdir):
    es = sorted(by_test(res, "test_paper_scene_per_unit_strain"), key=lambda e: (e["state"], e["rate"]))
    if not es:
        return
    fig, ax = _pyplot().subplots(figsize=(6, 3.5))
    labels = [f"{e['rate']}\n{e['state']}" for e in es]
    bottom = np.zeros(len(es))
    for k in list(TIMERS) + ["other"]:
        # CPU seconds per strain split in the proportions of the wall-clock timers
        vals = np.array([(e["timers"].get(k, 0) if k != "other" else max(e["other"], 0))
                         / max(e["wall"], 1e-12) * e["cpu_per_strain"] for e in es])
        ax.bar(labels, vals, bottom=bottom, label=k)
        bottom += vals
    ax.set_ylabel("CPU s per unit strain")
    ax.legend(fontsize=7, ncol=2)
    _save(fig, figdir / "bench_breakdown.png")


def stability(path):
    p = Path(path)
    if not p.exists():
        return ""
    sys.path.insert(0, str(HERE.parent))
    from tests.stability.stability_cases import Outcome, markdown

    return markdown([Outcome(**o) for o in json.loads(p.read_text())])


def update_doc(doc: Path, sections: dict[str, str]) -> None:
    text = doc.read_text()
    for name, body in sections.items():
        pat = re.compile(rf"(<!-- summarize:{re.escape(name)} -->).*?(<!-- /summarize:{re.escape(name)} -->)", re.S)
        if pat.search(text):
            text = pat.sub(lambda m: m.group(1) + "\n" + body + "\n" + m.group(2), text)
    doc.write_text(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", nargs="*", default=[str(HERE / "results.json")])
    ap.add_argument("--doc")
    ap.add_argument("--figures", default=str(HERE.parent / "docs" / "figures"))
    ap.add_argument("--stability", default=str(HERE / "stability.json"))
    a = ap.parse_args(argv)
    res, meta = load(a.results)
    figdir = Path(a.figures)
    figdir.mkdir(parents=True, exist_ok=True)
    sec = {}
    sec["provenance"] = (f"Measured on {meta.get('machine', '')} ({meta.get('cpus')} cores)"
                         + (" (quick subset)" if meta.get("quick") else "") + ":\n\n"
                         + table(["results file", "date (UTC)", "commit", "load avg at end", "uncommitted engine files"],
                                 [[f, t, c, fmt(la, 2), ", ".join(m) or "—"] for f, t, c, la, m in meta["files"]]))
    sec["engine"], sec["breakdown"] = engine(res)
    sec["scaling"], _ = scaling(res, figdir)
    sec["speed"] = speed(res)
    sec["threads"] = threads(res)
    sec["tolerance"] = tolerance(res)
    sec["solvers"], sec["solver_steps"] = solvers(res)
    sec["skip"], sec["sample_ops"] = skip(res)
    sec["accuracy"], sec["pc_vs_euler"], sec["mean_viscosity"] = accuracy(res, figdir)
    sec["stability"] = stability(a.stability)
    breakdown_figure(res, figdir)
    for k, v in sec.items():
        print(f"\n## {k}\n{v}")
    if a.doc:
        update_doc(Path(a.doc), {k: v for k, v in sec.items() if v})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
