"""A revolving flat plate at a fixed angle of attack: the zero-thickness sheet must carry a force normal to it.

The case is cases/revolving_plate.toml (chord c = 1, span 3 from r = 0.5 to 3.5 on a radial line through
mid-chord, axis inertial y, Re = U_2 c / nu = 12000, h = 0.06 c, adaptive CFL 1 capped at CFL h / the
fastest plate point), run for each alpha (default 20, 35, 50 deg) with ``rotation_deg = [-90, alpha, -90]``
through the run path of ``ibm-solver run`` (:class:`Simulation`; outputs in runs/validation/).  Units: c and
U_2 = Omega r_2, the speed at the radius of gyration r_2 of the plate area about the axis.  Re 12000 is the
beetle's (the case the sheet serves); there the laminar skin friction on the attached (pressure) side,
1.33 / sqrt(Re) = 0.012, is about 1% of C_N, inside the 2% criterion (at Re 1000: 0.042, about 3-4%).

The force of every step (forces.h5: inertial Fx, Fy, Fz on the plate, averaged over the step) is split with
the plate's own axes at the step's mid-time: normal n (the side facing up, the axis), chordwise (positive
towards the trailing edge) and spanwise (towards the tip); lift L = F . axis, drag D = -F . d with d the
direction of motion of the radial line.  Coefficients C = 2 F / (U_2^2 S), S = 3 (Dickinson et al. 1999).
Time means are weighted by dt over the steps whose mid-time lies in the window 2.5 <= s <= 5 chords of travel
at r_2 (s = r_2 theta / c; the ramp ends at s = 0.5, the run at s = 5, 131 deg of sweep).

Criteria (the thin-plate issue): |C_T| <= 2% of C_N and |(D / L) / tan(alpha) - 1| <= 3% in every run.
C_L and C_D are shown beside the Dickinson et al. (1999) fits (validation/reference/revolving_wings.toml),
which are robofly data at Re ~ 100-200: a comparison, not a tolerance.  Writes validation/results/
revolving_plate<tag>/ (summary.{md,json,csv}, history_a<alpha>.csv per run, coefficients.png,
history.png); exit status 0 when the criteria pass, 1 when not."""
from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import time
import tomllib

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ibm_common as common  # noqa: E402
from ibm_solver.casefile.loader import case_from_dict  # noqa: E402
from ibm_solver.observers.body_forces import read_body_forces  # noqa: E402
from ibm_solver.simulation import Simulation  # noqa: E402

CASE = "revolving_plate"
ALPHAS = (20.0, 35.0, 50.0)
WINDOW = (2.5, 5.0)            # chords of travel at r_2
SHARE_LIMIT = 0.02             # |C_T| / C_N
DL_LIMIT = 0.03                # |(D / L) / tan(alpha) - 1|
DICKINSON = {"CL": lambda a: 0.225 + 1.58 * np.sin(np.radians(2.13 * a - 7.20)),
             "CD": lambda a: 1.92 - 1.55 * np.cos(np.radians(2.04 * a - 9.82))}   # alpha in degrees


def plate_geometry(body: dict) -> dict:
    """Chord, span range [r_root, r_tip] (body Z = distance from the axis), area S, r_2, Omega, U_2 and the
    fastest plate point's speed u_max of the case's plate table."""
    c, (r0, r1) = body["chord"], body["span"]
    r2 = math.sqrt((r1 ** 3 - r0 ** 3) / (3.0 * (r1 - r0)))
    om = body["angular_speed"]
    return {"chord": c, "r_root": r0, "r_tip": r1, "area": c * (r1 - r0), "r2": r2, "omega": om,
            "u2": om * r2, "u_max": om * math.hypot(r1, c / 2.0)}


def build_case(alpha: float, cfl: float, h: float | None, tag: str, ratio: float | None = None,
               offset: float = 0.0):
    """The case file with the plate at ``alpha`` (deg), the CFL target ``cfl`` (dt_max = cfl h / u_max), the
    fine spacing ``h`` and the stretching ratio outside the fine box ``ratio`` (None: the file's), the plate
    and its axis raised by ``offset`` along the axis (y, length units; moves the plate within the cells)."""
    raw = tomllib.loads((common.ROOT.parent / "cases" / f"{CASE}.toml").read_text())
    body = raw["bodies"]["body"][0]
    body["rotation_deg"] = [-90.0, float(alpha), -90.0]
    body["centre"][1] += offset
    body["axis_point"][1] += offset
    for ax in ("x", "y", "z"):
        if h is not None:
            raw["grid"][ax]["delta"] = h
        if ratio is not None:
            raw["grid"][ax]["ratio"] = ratio
    h = raw["grid"]["x"]["delta"]
    raw["time"]["cfl"] = cfl
    raw["time"]["dt_max"] = cfl * h / plate_geometry(body)["u_max"]
    raw["case"]["name"] = f"{CASE}{tag}_a{alpha:g}"
    return case_from_dict(raw, f"{CASE}.toml")


def decompose(forces: dict, motion, geom: dict) -> dict:
    """Per-step plate-axis components of the inertial force (forces.h5 columns Fx, Fy, Fz; rho = 1) as
    coefficients 2 F / (U_2^2 S): C_N, C_T (chordwise, towards the trailing edge), C_S (spanwise), C_L, C_D;
    with t, dt (time units) and the travel s at r_2 of each step's mid-time (chords)."""
    t, dt = forces["t"], forces["dt"]
    F = np.stack([forces["Fx"], forces["Fy"], forces["Fz"]], axis=1)
    F_lines = np.stack([forces[f"F{a}_lines"] for a in "xyz"], axis=1)
    axis = np.asarray(motion.axis, float) / np.linalg.norm(motion.axis)
    p = np.asarray(motion.axis_point, float)
    z_mid = 0.5 * (geom["r_root"] + geom["r_tip"])
    out = {k: np.empty(len(t)) for k in ("C_N", "C_T", "C_S", "C_L", "C_D", "s", "C_T_lines", "C_S_lines")}
    scale = 2.0 / (geom["u2"] ** 2 * geom["area"])
    for i, tm in enumerate(t - 0.5 * dt):
        R, x0 = motion.pose(float(tm))
        n = R[:, 0] * math.copysign(1.0, R[:, 0] @ axis)
        radial = x0 + R @ np.array([0.0, 0.0, z_mid]) - p
        d = np.cross(axis, radial)
        d /= np.linalg.norm(d)
        out["C_N"][i] = scale * F[i] @ n
        out["C_T"][i] = -scale * F[i] @ R[:, 1]
        out["C_S"][i] = scale * F[i] @ R[:, 2]
        out["C_T_lines"][i] = -scale * F_lines[i] @ R[:, 1]
        out["C_S_lines"][i] = scale * F_lines[i] @ R[:, 2]
        out["C_L"][i] = scale * F[i] @ axis
        out["C_D"][i] = -scale * F[i] @ d
        out["s"][i] = geom["r2"] * motion.angle(float(tm)) / geom["chord"]
    return {"t": t, "dt": dt, **out}


def window_mean(h: dict, key: str) -> float:
    """dt-weighted mean of h[key] over the steps whose mid-time travel lies in WINDOW."""
    sel = (h["s"] >= WINDOW[0]) & (h["s"] <= WINDOW[1])
    return float(np.sum(h[key][sel] * h["dt"][sel]) / np.sum(h["dt"][sel]))


def run_one(alpha: float, cfl: float, h: float | None, tag: str, ratio: float | None = None, offset: float = 0.0,
            plate: str = "sheet"):
    """Run one alpha; returns (summary row, per-step history).  ``plate``: "sheet" (the case's), or
    "markers" (the same planform forced through markers, :func:`ibm_common.as_membranes`)."""
    case = build_case(alpha, cfl, h, tag, ratio, offset)
    out_dir = common.ROOT.parent / "runs" / "validation" / case.name
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    sim = Simulation(case, out_dir, progress="none", overwrite=True,
                     body_transform=common.as_membranes if plate == "markers" else None)
    sim.run()
    wall = time.perf_counter() - t0
    body = case["bodies"]["body"][0]
    geom = plate_geometry(body)
    hist = decompose(read_body_forces(out_dir / "forces.h5", "plate"), sim.solver.bodies[0].motion, geom)
    m = {k: window_mean(hist, k) for k in ("C_N", "C_T", "C_S", "C_L", "C_D", "C_T_lines", "C_S_lines")}
    share = m["C_T"] / m["C_N"]
    dl = m["C_D"] / m["C_L"] / math.tan(math.radians(alpha)) - 1.0
    row = {"plate": plate, "alpha": alpha, "Re": case["flow"]["reynolds"], "h": case["grid"]["x"]["delta"],
           "ratio": case["grid"]["x"]["ratio"], "offset": offset, "CFL": cfl,
           "C_N": round(m["C_N"], 4), "C_T/C_N %": round(100 * share, 2),
           "C_S/C_N %": round(100 * m["C_S"] / m["C_N"], 2),
           "lines C_T/C_N %": round(100 * m["C_T_lines"] / m["C_N"], 2),
           "lines C_S/C_N %": round(100 * m["C_S_lines"] / m["C_N"], 2),
           "D/L/tan(a) - 1 %": round(100 * dl, 2), "C_L": round(m["C_L"], 4), "C_D": round(m["C_D"], 4),
           "C_L Dickinson": round(float(DICKINSON["CL"](alpha)), 4),
           "C_D Dickinson": round(float(DICKINSON["CD"](alpha)), 4),
           "cells": sim.grid.cells, "steps": sim.state.step, "wall_s": round(wall, 1),
           "solver_wall_s": round(sim.wall_seconds, 1), "load_1min_start": round(load0, 2),
           "pass": bool(abs(share) <= SHARE_LIMIT and abs(dl) <= DL_LIMIT)}
    return row, hist


def figures(out, rows: list[dict], histories: dict) -> None:
    """coefficients.png (C_L, C_D against alpha with the Dickinson fits) and history.png (C_N and the
    chordwise share against the travel)."""
    a = np.linspace(0.0, 90.0, 181)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(a, DICKINSON["CL"](a), "b-", lw=1, label="C_L, Dickinson et al. 1999 fit (Re ~ 100-200)")
    ax.plot(a, DICKINSON["CD"](a), "r-", lw=1, label="C_D, Dickinson et al. 1999 fit")
    ax.plot([r["alpha"] for r in rows], [r["C_L"] for r in rows], "bo", label="C_L, sheet (Re 12000)")
    ax.plot([r["alpha"] for r in rows], [r["C_D"] for r in rows], "rs", label="C_D, sheet")
    ax.set_xlabel("alpha (deg)")
    ax.set_ylabel("C = 2 F / (U_2^2 S)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "coefficients.png", dpi=120)
    plt.close(fig)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    for name, h in histories.items():
        ax1.plot(h["s"], h["C_N"], lw=1, label=name)
        ax2.plot(h["s"], 100 * h["C_T"] / np.where(np.abs(h["C_N"]) > 1e-9, h["C_N"], np.nan), lw=1, label=name)
    for ax in (ax1, ax2):
        ax.axvspan(*WINDOW, color="0.9")
        ax.grid(alpha=0.3)
    ax1.set_ylabel("C_N")
    ax1.legend(fontsize=7)
    ax2.set_ylabel("C_T / C_N (%)")
    ax2.set_ylim(-10, 20)
    ax2.axhline(100 * SHARE_LIMIT, color="k", lw=0.5)
    ax2.axhline(-100 * SHARE_LIMIT, color="k", lw=0.5)
    ax2.set_xlabel("travel at r_2, s (chords)")
    fig.tight_layout()
    fig.savefig(out / "history.png", dpi=120)
    plt.close(fig)


def main() -> None:
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--alpha", type=float, nargs="+", default=list(ALPHAS), help="angles of attack (deg)")
    p.add_argument("--cfl", type=float, default=1.0, help="CFL target (dt_max = CFL h / fastest plate speed)")
    p.add_argument("--h", type=float, default=None, help="fine-box spacing (default: the case file's 0.06)")
    p.add_argument("--ratio", type=float, default=None, help="stretching ratio outside the fine box (default 1.12)")
    p.add_argument("--offset", type=float, default=0.0,
                   help="raise the plate and its axis by this along y (a fraction of h: position within the cells)")
    p.add_argument("--plate", default="sheet", choices=("sheet", "markers"),
                   help="the sheet, or the same planform forced through markers (immersed/regularized.py)")
    p.add_argument("--tag", default="", help="suffix of the results folder (results/revolving_plate<tag>/)")
    args = p.parse_args()
    out = common.results_dir(CASE, args.tag)
    rows, histories = [], {}
    for alpha in args.alpha:
        row, hist = run_one(alpha, args.cfl, args.h, args.tag, args.ratio, args.offset, args.plate)
        rows.append(row)
        histories[f"alpha {alpha:g}"] = hist
        common.write_history(out / f"history_a{alpha:g}.csv", hist["t"],
                             {k: hist[k] for k in ("dt", "s", "C_N", "C_T", "C_S", "C_L", "C_D")})
        print(row, flush=True)
    ok = all(r["pass"] for r in rows)
    info = {"case": f"cases/{CASE}.toml (rotation_deg = [-90, alpha, -90], cfl, dt_max = cfl h / u_max, h, ratio)",
            "normalisation": "C = 2 F / (U_2^2 S), U_2 = Omega r_2 = 1, r_2 = 2.1794 c, S = 3 c^2",
            "window": f"travel at r_2 {WINDOW[0]} <= s <= {WINDOW[1]} chords (dt-weighted means)",
            "criteria": f"|C_T| / C_N <= {SHARE_LIMIT:.0%} and |D/L / tan(alpha) - 1| <= {DL_LIMIT:.0%}",
            "dickinson": "fits to robofly data at Re ~ 100-200: a comparison, not a tolerance",
            "total_wall_s": round(sum(r["wall_s"] for r in rows), 1), "pass": ok}
    md = common.write_summary(out, f"Revolving AR-3 plate ({args.plate}), Re 12000: force normal to the plate", rows,
                              info)
    figures(out, rows, histories)
    print("\n".join(md))
    for r in rows:
        if not r["pass"]:
            print(f"FAIL alpha {r['alpha']:g}: C_T/C_N {r['C_T/C_N %']}% (limit {100 * SHARE_LIMIT:g}%), "
                  f"D/L/tan(a) - 1 {r['D/L/tan(a) - 1 %']}% (limit {100 * DL_LIMIT:g}%)")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
