"""The Markdown + PNG report of ``ibm-solver compare RUNDIR`` (CFD against the quasi-steady model).

Sections (spec figure numbers): period 1 against the model with w = 0 and the Wang et al. (2016)
baseline (Fig. 6.1); the last period (for the beetle the fifth when it exists) against the model with
steady w(z) and the sawtooth k = 1 (Figs 6.4, 7.2); mean differences in percent (beetle, spec: 0.5, 4.1,
10.8 for lift, drag, power); pair values (beetle: against Table 4.1); time-averaged sectional coefficients
(Figs 4.5, 6.6); CFD downwash below the stroke plane against the model's w(z) (Fig. 7.1c).  The spec's
beetle statements (Table 4.1, its grid III and plate thickness, the five periods) appear only for the beetle
of Part I (``analysis.is_beetle``); pair values are in mN and mW, or uN and uW when the forces are below
0.1 mN.  Whatever the run lacks is listed under "Missing".
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..io.atomic import write_json_atomic, write_text_atomic  # noqa: E402
from .analysis import (PERIODS_IN_SPEC, SPEC_MEAN_DIFFERENCES, TABLE_4_1, cfd_downwash_profile,  # noqa: E402
                       cfd_period_values, cfd_sectional, is_beetle, load_run, mean_differences, standard_models,
                       plate_frame_windows, table_4_1_differences)
from .observers import pair_units  # noqa: E402
from .vortex_figure import Q_LEVELS, STATION, write_vortex_figure  # noqa: E402

logger = logging.getLogger(__name__)

REPORT_NAME = "compare.md"


def _fmt(v, digits=4):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.{digits}g}"


SMOOTHING_WIDTH = 0.01   # running-mean window of the CFD traces in the figures, in periods


def running_mean(t_end, dt, values, width):
    """Centred running mean of a step-wise constant record (value i holds over [t_end[i] - dt[i], t_end[i]])
    over a window of ``width`` time units, at the step mid-times; exact for the piecewise-constant signal
    (the window is cut at the ends of the record)."""
    t0 = t_end - dt
    edges = np.concatenate([t0[:1], t_end])
    integral = np.concatenate([[0.0], np.cumsum(values * dt)])
    mid = t_end - 0.5 * dt
    lo = np.maximum(mid - 0.5 * width, edges[0])
    hi = np.minimum(mid + 0.5 * width, edges[-1])
    return (np.interp(hi, edges, integral) - np.interp(lo, edges, integral)) / (hi - lo)


def _traces_figure(path, run, index, models, title):
    fig, axes = plt.subplots(3, 1, figsize=(6.5, 8), sharex=True)
    sel = run.window(index)
    s = run.phase(index)
    t, dt = run.forces["t"], run.forces["dt"]
    for ax, key, name in zip(axes, ("C_L", "C_D", "C_P"), ("$C_L$", "$C_D$", "$C_{P,aero}$")):
        smooth = running_mean(t, dt, run.forces[key], SMOOTHING_WIDTH * run.period)
        ax.plot(s, run.forces[key][sel], "-", color="0.72", lw=0.6, label=f"CFD, period {index}, each step")
        ax.plot(s, smooth[sel], "k-", lw=1.3, label=f"CFD, {SMOOTHING_WIDTH:g} T running mean")
        for m, style in models:
            ax.plot(m.s, getattr(m, key), style, lw=1.0, label=m.label)
        ax.axhline(0.0, color="0.7", lw=0.5)
        ax.set_ylabel(name)
    axes[-1].set_xlabel("$t/T$ within the period")
    axes[0].legend(fontsize=7)
    axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _sectional_figure(path, cfd, models, index):
    fig, axes = plt.subplots(3, 1, figsize=(6, 8), sharex=True)
    for ax, key in zip(axes, ("C_l", "C_d", "C_p")):
        if cfd is not None:
            ax.plot(cfd["z_hat"], cfd[key], "ko-", ms=3, label=f"CFD, period {index}")
        for m, style in models:
            ax.plot(m.z_hat, m.sectional[key], style, label=m.label)
        ax.set_ylabel(f"$\\overline{{{key[0]}}}_{{{key[2]}}}$")
    axes[-1].set_xlabel(r"$\hat z = z / (R + l)$")
    axes[0].legend(fontsize=7)
    axes[0].set_title("time-averaged sectional coefficients (spec Figs 4.5, 6.6)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _downwash_figure(path, profile, model, index, y_plane):
    fig, ax = plt.subplots(figsize=(6, 4))
    z, w, cov = profile
    ax.plot(z, w, "ko-", ms=3, label=f"CFD, -v at Y = {y_plane:.2f}, period {index}")
    ax.plot(model.z_hat, model.w_over_U, "b-", label="model, steady w(z) (5.33)")
    ax.set_xlabel(r"$\hat z$ (radius from the shoulder / (R + l))")
    ax.set_ylabel("$w / U$")
    ax.legend(fontsize=8)
    ax.set_title("downwash below the stroke plane (spec Fig. 7.1c)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _steps_and_wall(summary: dict) -> str:
    """'N steps in W s', with the restart step and the all-segment wall time when the run was resumed."""
    text = f"{summary.get('steps')} steps in {_fmt(summary.get('wall_s'), 5)} s"
    start = summary.get("restarted_from_step")
    if start is not None:
        text += f" since the restart from step {start}"
        total = summary.get("wall_s_total")
        text += (f", {_fmt(total, 5)} s over all segments" if total is not None
                 else " (earlier segments' wall time not recorded)")
    return text


def _resolution_line(run, beetle: bool = True) -> str:
    """Fine-box spacing per axis and plate thickness, in c_mean (and, for the beetle, the spec's)."""
    deltas = [run.case["grid"][a].get("delta") for a in "xyz"]
    spacing = (f"{deltas[0]:g}" if len(set(deltas)) == 1 else " / ".join(f"{d:g}" for d in deltas)) \
        if None not in deltas else "not uniform"
    wing_body = next(b for b in run.case["bodies"]["body"] if b["shape"] == "wing")
    plate = ("the wing is a sheet (zero thickness, docs/immersed.md)" if wing_body["plate_model"] == "sheet" else
             f"plate thickness t = {run.case['wing'].wing.thickness:g} c_mean")
    spec = " (spec: t = 0.06; grid III has delta = 0.02)" if beetle else ""
    return f"Fine-box spacing delta = {spacing} c_mean; {plate}{spec}."


def write_report(run_dir, out_dir=None, case_path=None) -> dict:
    """Write compare.md, compare.json and the figures into ``out_dir`` (default RUNDIR); returns the numbers."""
    from ..io.run_dir import check_writable_dir

    run = load_run(run_dir, case_path)
    out = Path(out_dir) if out_dir else Path(run_dir)
    check_writable_dir(out, "--out" if out_dir else "run_dir")
    out.mkdir(parents=True, exist_ok=True)
    models = standard_models(run.case)
    beetle = is_beetle(run.case)
    periods = run.period_summaries()
    done = [p["index"] for p in periods]
    last = max(done) if done else None
    target = PERIODS_IN_SPEC if beetle and PERIODS_IN_SPEC in done else last
    missing = []
    t_end = float(run.forces["t"][-1]) if run.forces.get("t", np.zeros(0)).size else 0.0
    if beetle and len(done) < PERIODS_IN_SPEC:
        missing.append(f"only {len(done)} complete period(s) of {PERIODS_IN_SPEC} (the run reached t/T = "
                       f"{t_end / run.period:.3f}); the period-5 comparisons use "
                       + (f"period {target} instead" if target else "nothing (no complete period)"))
    numbers = {"run_dir": str(run_dir), "period": run.period, "complete_periods": done,
               "t_over_T_reached": t_end / run.period,
               "period_used_for_5": target, "cells": run.summary.get("cells"), "steps": run.summary.get("steps"),
               "wall_s": run.summary.get("wall_s"), "wall_s_total": run.summary.get("wall_s_total"),
               "restarted_from_step": run.summary.get("restarted_from_step"),
               "models": {k: {"means": m.means, "pair": m.pair} for k, m in models.items()}}
    lines = [f"# CFD against the quasi-steady model: `{run.case.name}`", "",
             f"Run directory `{run_dir}`; grid {run.summary.get('grid_shape')} = {run.summary.get('cells')} cells; "
             f"{_steps_and_wall(run.summary)} "
             f"(status {run.summary.get('status', 'unknown')}); one period T = {run.period:.4f} c_mean/U; "
             f"reached t/T = {t_end / run.period:.3f}.", "",
             _resolution_line(run, beetle), "",
             "CFD coefficients are for one wing, C_F = 2F/(rho U^2 S), C_P = 2P/(rho U^3 S), with the model's "
             f"U = {'2 Phi f R' if run.setup.scales.speed == 'tip' else '2 Phi f r2'} = {run.setup.scales.U:.4g} m/s; "
             "the model runs the same kinematics and planform. "
             f"The figures draw the CFD record of every step (grey: it carries the spurious oscillation of "
             f"forcing points switching as the wing moves, docs/immersed.md) and its running mean over "
             f"{SMOOTHING_WIDTH:g} T (black); every mean in the tables is of the raw records.", ""]
    # period table (pair values in mN, mW; uN, uW for a small insect)
    period_values = [cfd_period_values(run, p["index"]) for p in periods]
    scale, fu, pu = pair_units([v["F_Y_pair_mN"] for v in period_values]
                               + [m.pair["F_Y_pair_mN"] for m in models.values()])
    lines += ["## Period means (CFD, one wing; pair values for two wings)", "",
              f"| period | C_L | C_D | C_FY | C_P_aero | F_Y pair [{fu}] | P_aero pair [{pu}] | eta_aero |",
              "|---|---|---|---|---|---|---|---|"]
    for p, v in zip(periods, period_values):
        lines.append(f"| {p['index']} | {_fmt(p['C_L'])} | {_fmt(p['C_D'])} | {_fmt(p['C_FY'])} | {_fmt(p['C_P'])} | "
                     f"{_fmt(scale * v['F_Y_pair_mN'])} | {_fmt(scale * v['P_aero_pair_mW'])} | "
                     f"{_fmt(v['eta_aero'], 3)} |")
    for key in ("steady", "w0", "sawtooth", "baseline"):
        m = models[key]
        lines.append(f"| {m.label} | {_fmt(m.means['C_L'])} | {_fmt(m.means['C_D'])} | {_fmt(m.means['C_FY'])} | "
                     f"{_fmt(m.means['C_P'])} | {_fmt(scale * m.pair['F_Y_pair_mN'])} | "
                     f"{_fmt(scale * m.pair['P_aero_pair_mW'])} | {_fmt(m.pair['eta_aero'], 3)} |")
    if beetle:
        lines.append(f"| paper, Table 4.1 (grid III, measured motion, period 5) | | | | | {TABLE_4_1['F_Y_pair_mN']} | "
                     f"{TABLE_4_1['P_aero_pair_mW']} | {TABLE_4_1['eta_aero']} |")
    lines.append("")
    # period 1
    if 1 in done or (run.window(1).any()):
        partial = "" if 1 in done else " (incomplete)"
        _traces_figure(out / "fig_period1.png", run, 1, [(models["w0"], "b--"), (models["baseline"], "r:")],
                       f"period 1{partial}: CFD vs model with w = 0 and the baseline (spec Fig. 6.1)")
        lines += ["## Period 1 (spec Fig. 6.1)", "", "![period 1](fig_period1.png)", ""]
        if 1 in done:
            v = cfd_period_values(run, 1)
            d0 = mean_differences(v, models["w0"])
            db = mean_differences(v, models["baseline"])
            numbers["period1"] = {"cfd": v, "model_w0_minus_cfd_percent": d0, "baseline_minus_cfd_percent": db}
            lines += [f"Mean differences (model - CFD)/CFD over period 1: model w = 0: lift {d0['lift']:+.1f}%, drag "
                      f"{d0['drag']:+.1f}%, power {d0['power']:+.1f}%; baseline: lift {db['lift']:+.1f}%, drag "
                      f"{db['drag']:+.1f}%, power {db['power']:+.1f}%.", ""]
            first, second = _half_means(run, 1)
            m0 = models["w0"]
            half = {"first_half": {k: first[k] for k in first}, "second_half": {k: second[k] for k in second},
                    "model_w0_first_half": _model_half(m0, 0), "model_w0_second_half": _model_half(m0, 1)}
            numbers["period1"]["halves"] = half
            lines += _plate_frame_table(run, 1, m0, numbers.setdefault("plate_frame", {}), missing)
            lines += ["| period 1 | CFD C_L | model w=0 C_L | CFD C_D | model w=0 C_D |", "|---|---|---|---|---|",
                      f"| 0 <= t/T < 0.5 | {_fmt(first['C_L'])} | {_fmt(half['model_w0_first_half']['C_L'])} | "
                      f"{_fmt(first['C_D'])} | {_fmt(half['model_w0_first_half']['C_D'])} |",
                      f"| 0.5 <= t/T < 1 | {_fmt(second['C_L'])} | {_fmt(half['model_w0_second_half']['C_L'])} | "
                      f"{_fmt(second['C_D'])} | {_fmt(half['model_w0_second_half']['C_D'])} |", ""]
            if beetle:
                lines += ["(spec: with w = 0 the model agrees well over the first half-period and poorly, mostly "
                          "C_L, over the second)", ""]
    else:
        missing.append("period 1: no CFD data")
    # period 5
    if target is not None:
        _traces_figure(out / "fig_period5.png", run, target, [(models["steady"], "b--"), (models["sawtooth"], "g-.")],
                       f"period {target}: CFD vs model with steady w(z) and sawtooth k = 1 (spec Figs 6.4, 7.2)")
        v = cfd_period_values(run, target)
        ds = mean_differences(v, models["steady"])
        dk = mean_differences(v, models["sawtooth"])
        numbers["period5"] = {"index": target, "cfd": v, "steady_minus_cfd_percent": ds,
                              "sawtooth_minus_cfd_percent": dk}
        lines += [f"## Period {target} (spec Figs 6.4, 7.2)", "", f"![period {target}](fig_period5.png)", "",
                  "| mean difference (model - CFD)/CFD | lift | drag | power |", "|---|---|---|---|",
                  f"| model, steady w(z) | {ds['lift']:+.1f}% | {ds['drag']:+.1f}% | {ds['power']:+.1f}% |",
                  f"| model, sawtooth k = 1 | {dk['lift']:+.1f}% | {dk['drag']:+.1f}% | {dk['power']:+.1f}% |"]
        if beetle:
            pair_diff = table_4_1_differences(v)
            model_pair_diff = table_4_1_differences(models["steady"].pair)
            numbers["period5"].update(cfd_minus_table_4_1_percent=pair_diff,
                                      model_steady_minus_table_4_1_percent=model_pair_diff)
            lines += _table_4_1_lines(v, target, models["steady"], pair_diff, model_pair_diff)
        else:
            ms = models["steady"].pair
            lines += ["", f"Pair of wings, period {target}:", "",
                      f"| | F_Y [{fu}] | P_aero [{pu}] | eta_aero |", "|---|---|---|---|",
                      f"| this CFD, period {target} | {_fmt(scale * v['F_Y_pair_mN'])} | "
                      f"{_fmt(scale * v['P_aero_pair_mW'])} | {_fmt(v['eta_aero'], 3)} |",
                      f"| model, steady w | {_fmt(scale * ms['F_Y_pair_mN'])} | {_fmt(scale * ms['P_aero_pair_mW'])} | "
                      f"{_fmt(ms['eta_aero'], 3)} |", ""]
        lines += _plate_frame_table(run, target, models["steady"], numbers.setdefault("plate_frame", {}), missing)
        # sectional
        sec = cfd_sectional(run, target)
        _sectional_figure(out / "fig_sectional.png", sec, [(models["steady"], "b--"), (models["w0"], "r:")], target)
        lines += ["## Time-averaged sectional coefficients (spec Figs 4.5, 6.6)", "", "![sectional](fig_sectional.png)", ""]
        if sec is None:
            missing.append("sectional coefficients: the run has no strips")
        else:
            numbers["sectional"] = {k: [float(x) for x in v] for k, v in sec.items()}
        prof = cfd_downwash_profile(run, target)
        if prof is None:
            missing.append(f"downwash: no downwash plane for period {target}")
        else:
            _downwash_figure(out / "fig_downwash.png", prof, models["steady"], target, run.downwash["y_plane"])
            numbers["downwash"] = {"z_hat": [float(x) for x in prof[0]], "w_over_U": [float(x) for x in prof[1]],
                                   "coverage": prof[2], "y_plane": run.downwash["y_plane"]}
            wm = np.interp(prof[0], models["steady"].z_hat, models["steady"].w_over_U)
            ok = np.isfinite(prof[1]) & (prof[0] > models["steady"].z_hat[0]) & (prof[0] < models["steady"].z_hat[-1])
            ratio = float(np.nanmean(prof[1][ok]) / np.mean(wm[ok])) if ok.any() else float("nan")
            numbers["downwash"]["cfd_over_model_mean"] = ratio
            lines += ["## Downwash below the stroke plane (spec Fig. 7.1c)", "", "![downwash](fig_downwash.png)", "",
                      f"CFD: period-{target} mean of -v on the plane Y = {run.downwash['y_plane']:.3f} c_mean, averaged "
                      f"over annuli of the swept sector; its span mean is {ratio:.2f} x the model's steady w(z) "
                      f"(coverage of the period {prof[2]:.2f}).", ""]
    else:
        missing.append("period 5 comparisons, Table 4.1, sectional coefficients, downwash: no complete period")
    shots = write_vortex_figure(out / "fig_vortex.png", run.setup, run_dir)
    if shots:
        numbers["vortex_snapshots"] = shots
        when = ", ".join(f"{s['t_over_T']:.2f}" for s in shots)
        lines += ["## Vortex snapshots", "", "![vortex](fig_vortex.png)", "",
                  f"Q criterion (Q > {Q_LEVELS[0]:g} (U/c_mean)^2) and pressure at t/T = {when} in the plane normal to the "
                  f"span at r = {STATION:g} (R + l), moving with the stroke but not the pitch (the plate's chord "
                  "in orange, a dot at the leading edge); from the run's `vortex_NNNN.h5` snapshots (open "
                  "`vortex.xdmf` in ParaView for the 3D view).", ""]
    else:
        missing.append("vortex snapshots: the run wrote none ([output] fields_at)")
    lines += ["## Missing", ""] + ([f"* {m}" for m in missing] if missing else ["* nothing"]) + [""]
    numbers["missing"] = missing
    write_text_atomic(out / REPORT_NAME, "\n".join(lines))
    write_json_atomic(out / "compare.json", numbers)
    logger.info("report written to %s", out / REPORT_NAME)
    return numbers


def _table_4_1_lines(v, target, steady, pair_diff, model_pair_diff) -> list[str]:
    """The beetle's period-``target`` pair values and the steady model's against Part I Table 4.1."""
    return [f"| spec (model vs CFD on the measured motion, grid III) | {SPEC_MEAN_DIFFERENCES['lift']}% | "
            f"{SPEC_MEAN_DIFFERENCES['drag']}% | {SPEC_MEAN_DIFFERENCES['power']}% (magnitudes) |", "",
            "Against Table 4.1 (pair of wings):", "",
            "| | F_Y [mN] | P_aero [mW] | eta_aero |", "|---|---|---|---|",
            f"| this CFD, period {target} | {_fmt(v['F_Y_pair_mN'])} ({pair_diff['F_Y_pair_mN']:+.1f}%) | "
            f"{_fmt(v['P_aero_pair_mW'])} ({pair_diff['P_aero_pair_mW']:+.1f}%) | {_fmt(v['eta_aero'], 3)} "
            f"({pair_diff['eta_aero']:+.1f}%) |",
            f"| model, steady w | {_fmt(steady.pair['F_Y_pair_mN'])} ({model_pair_diff['F_Y_pair_mN']:+.1f}%) | "
            f"{_fmt(steady.pair['P_aero_pair_mW'])} ({model_pair_diff['P_aero_pair_mW']:+.1f}%) | "
            f"{_fmt(steady.pair['eta_aero'], 3)} ({model_pair_diff['eta_aero']:+.1f}%) |",
            f"| paper, Table 4.1 | {TABLE_4_1['F_Y_pair_mN']} | {TABLE_4_1['P_aero_pair_mW']} | {TABLE_4_1['eta_aero']} |",
            ""]


def _plate_frame_table(run, index, model, store, missing) -> list[str]:
    """Markdown table of :func:`plate_frame_windows` for period ``index`` (and its numbers into ``store``)."""
    rows = plate_frame_windows(run, index, model)
    if rows is None:
        missing.append(f"plate-frame force and power split, period {index}: forces.h5 has no C_N / C_T columns")
        return []
    store[str(index)] = rows
    lines = "lines_chordwise_share" in rows[0]
    out = [f"Plate-frame force and power split, period {index} (CFD / {model.label}; C_T is the chordwise force "
           "towards the trailing edge, C_N the plate-normal force, C_P = C_P_sweep + C_P_pitch"
           + ("; the last column is the sheet's line-pressure chordwise force left out of the record, over C_N, "
              "docs/immersed.md" if lines else "") + "):", "",
           "| window | C_N | C_T | C_T / C_N | C_L | C_D | C_P | C_P_sweep | C_P_pitch |" + (" left out |" if lines else ""),
           "|---|---|---|---|---|---|---|---|---|" + ("---|" if lines else "")]
    for r in rows:
        c, m = r["cfd"], r["model"]
        cells = [f"{_fmt(c[k])} / {_fmt(m[k])}" for k in ("C_N", "C_T")]
        cells.append(f"{100 * r['cfd_chordwise_share']:+.1f}% / {100 * r['model_chordwise_share']:+.1f}%")
        cells += [f"{_fmt(c[k])} / {_fmt(m[k])}" for k in ("C_L", "C_D", "C_P", "C_P_sweep", "C_P_pitch")]
        if lines:
            cells.append(f"{100 * r['lines_chordwise_share']:+.1f}%")
        out.append(f"| {r['window']} (t/T {r['t_over_T'][0]:g}-{r['t_over_T'][1]:g}) | " + " | ".join(cells) + " |")
    return out + [""]


def _half_means(run, index):
    sel = run.window(index)
    s = run.phase(index)
    dt = run.forces["dt"][sel]
    out = []
    for lo, hi in ((0.0, 0.5), (0.5, 1.0)):
        m = (s >= lo) & (s < hi)
        out.append({k: float(np.dot(dt[m], run.forces[k][sel][m]) / dt[m].sum()) if m.any() else float("nan")
                    for k in ("C_L", "C_D", "C_P")})
    return out


def _model_half(m, half):
    sel = (m.s >= 0.5 * half) & (m.s < 0.5 * (half + 1))
    return {k: float(getattr(m, k)[sel].mean()) for k in ("C_L", "C_D", "C_P")}
