"""The coarse beetle's first half-stroke (t/T 0 to 0.5) for one plate model, plate thickness and CFL: the
chordwise share of the wing force at mid-stroke and the half-stroke means, beside the model with w = 0.

    python beetle_half_stroke.py --model sheet --cfl 1.0             # runs it (about 4 min on 2 cores)
    python beetle_half_stroke.py --model sheet --cfl 0.5 --periods 1 # the whole first period
    python beetle_half_stroke.py --model slab --thickness 0.12
    python beetle_half_stroke.py --analyse RUNDIR --label NAME       # an existing run directory
    python beetle_half_stroke.py --pressure-part                     # the sheet, with the pressure part split off
    python beetle_half_stroke.py --pressure-part --grid draft --periods 3    # the same over whole periods
    python beetle_half_stroke.py --pressure-part --case cases/fruit_fly_hover.toml --periods 2

The run goes through ``ibm-solver run`` on cases/beetle_case1_coarse.toml with [time] end_time = T/2
(``--periods``: that many periods), cfl (and dt_max = 0.04 cfl, or the case file's 0.04 with
``--case-dt-max``), [wing] thickness and the wing's plate_model changed, into
runs/beetle_half_stroke/<label>.  The chordwise share is computed twice: from forces.h5's C_T / C_N and,
independently, from its inertial force (Fx, Fy, Fz) and angles (phi, eta) with Q = Rz(-beta) Ry(phi) Rz(eta).
Writes results/beetle_half_stroke/<label>.json and .csv (the per-step plate-frame records), and
summary.md over every label there.  Criterion (the thin-plate issue): the mid-stroke share (t/T 0.15-0.35)
at most 3% for the sheet; exit 1 beyond it."""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
from ibm_solver.flapping.analysis import load_run, model_curves, plate_frame_windows  # noqa: E402
from ibm_solver.observers.body_forces import read_body_forces  # noqa: E402

OUT = HERE / "results" / "beetle_half_stroke"
SHARE_LIMIT = 0.03
MID = (0.15, 0.35)


def case_text(model: str, thickness: float, cfl: float, periods: float = 0.5, scale_dt_max: bool = True) -> str:
    """The coarse case file with the half-stroke changes, run for ``periods`` periods (TOML text); dt_max
    0.04 cfl (``scale_dt_max``) or the case file's."""
    text = (ROOT / "cases" / "beetle_case1_coarse.toml").read_text()
    raw = tomllib.loads(text)
    period = raw["time"]["period"]
    lines = []
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if key == "end_time":
            line = f"end_time = {period * periods}"
        elif key == "cfl":
            line = f"cfl = {cfl}"
        elif key == "dt_max" and scale_dt_max:
            line = f"dt_max = {0.04 * cfl}"
        elif key == "fields_at":
            line = "fields_at = []"
        elif key == "thickness" and line.startswith("thickness"):
            line = f"thickness = {thickness}"
        elif key == "plate_model":
            line = f'plate_model = "{model}"'
        lines.append(line)
    return "\n".join(lines) + "\n"


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def independent_share(path: Path, beta: float, period: float, lo: float, hi: float) -> float:
    """Chordwise share towards the trailing edge over t/T in [lo, hi), from Fx Fy Fz phi eta only."""
    f = read_body_forces(path, "wing")
    t, dt = f["t"], f["dt"]
    force = np.stack([f["Fx"], f["Fy"], f["Fz"]], axis=1)
    phi, eta = f["phi"], f["eta"]
    s = (t - 0.5 * dt) / period
    m = (s >= lo) & (s < hi)
    wing = np.array([(_rz(-beta) @ _ry(p) @ _rz(e)).T @ F for F, p, e in zip(force[m], phi[m], eta[m])])
    w = dt[m] / dt[m].sum()
    return float(-(w @ wing[:, 1]) / (w @ wing[:, 0]))


def analyse(run_dir: Path, label: str, info: dict) -> dict:
    run = load_run(run_dir)
    model = model_curves(run.case, "none", label="model, w = 0")
    rows = plate_frame_windows(run, 1, model)
    beta = run.setup.kinematics_cfd.dimensional.beta
    out = {"label": label, **info, "cells": run.summary.get("cells"), "steps": run.summary.get("steps"),
           "wall_s": run.summary.get("wall_s"), "t_over_T_reached": float(run.forces["t"][-1] / run.period),
           "mid_share_independent": independent_share(run_dir / "forces.h5", beta, run.period, *MID), "windows": rows,
           "period_means": run.period_summaries()}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"{label}.json").write_text(json.dumps(out, indent=1) + "\n")
    keys = ("t", "dt", "C_N", "C_T", "C_L", "C_D", "C_P", "C_P_sweep", "C_P_pitch")
    with open(OUT / f"{label}.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for i in range(run.forces["t"].size):
            w.writerow([f"{run.forces[k][i]:.6g}" for k in keys])
    return out


def summary_md() -> str:
    lines = ["# Coarse beetle, first half-stroke: plate models, thickness and time step", "",
             "Grid: cases/beetle_case1_coarse.toml (delta = 0.06, 1,736,152 cells), t/T 0-0.5; one wing; CFD / model w = 0.",
             "C_T: chordwise force towards the trailing edge; share = C_T / C_N (the independent column rotates "
             "forces.h5's Fx, Fy, Fz with Q = Rz(-beta) Ry(phi) Rz(eta)).", "",
             "| run | model | t | CFL | mid-stroke C_N | mid share | mid share (indep.) | mid C_P | half C_L | half C_D | half C_P | half C_P_pitch | steps | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    model_row = None
    runs = [d for d in (json.loads(path.read_text()) for path in sorted(OUT.glob("*.json")))
            if "windows" in d]     # not the --pressure-part records
    for d in runs:
        win = {r["window"]: r for r in d["windows"]}
        mid, half = win["mid-stroke 1"], win["first half-stroke"]
        c, h = mid["cfd"], half["cfd"]
        lines.append(f"| {d['label']} | {d['plate_model']} | {d['thickness'] if d['plate_model'] == 'slab' else 0} | "
                     f"{d['cfl']} | {c['C_N']:.4f} | {100 * mid['cfd_chordwise_share']:+.2f}% | "
                     f"{100 * d['mid_share_independent']:+.2f}% | {c['C_P']:.4f} | {h['C_L']:.4f} | {h['C_D']:.4f} | "
                     f"{h['C_P']:.4f} | {h['C_P_pitch']:+.4f} | {d['steps']} | {d['wall_s']} |")
        model_row = (mid["model"], half["model"], mid["model_chordwise_share"])
    if model_row:
        mm, hm, share = model_row
        lines.append(f"| model, w = 0 | | | | {mm['C_N']:.4f} | {100 * share:+.2f}% | | {mm['C_P']:.4f} | {hm['C_L']:.4f} | "
                     f"{hm['C_D']:.4f} | {hm['C_P']:.4f} | {hm['C_P_pitch']:+.4f} | | |")
    whole = [d for d in runs if d.get("periods", 0.5) >= 1 and d.get("period_means")]
    if whole:
        lines += ["", "Period 1 of the runs over a whole period (the time-step check):", "",
                  "| run | CFL | steps | C_L | C_D | C_FY | C_P |", "|---|---|---|---|---|---|---|"]
        def base_of(d):   # the CFL-1 sheet run with the same dt_max rule
            return next((b for b in whole if b["cfl"] == 1.0 and b["plate_model"] == "sheet"
                         and b.get("dt_max_scaled", True) == d.get("dt_max_scaled", True)), None)

        for d in whole:
            base = base_of(d)
            m = d["period_means"][0]
            cells = [f"{m[k]:.4f}" for k in ("C_L", "C_D", "C_FY", "C_P")]
            if base is not None and d is not base and base["plate_model"] == d["plate_model"]:
                b = base["period_means"][0]
                cells = [f"{m[k]:.4f} ({100 * (m[k] / b[k] - 1):+.2f}%)" for k in ("C_L", "C_D", "C_FY", "C_P")]
            lines.append(f"| {d['label']} | {d['cfl']} | {d['steps']} | " + " | ".join(cells) + " |")
        lines.append("(in brackets: against the CFL-1 sheet with the same dt_max: 0.04 cfl, or 0.04 in the runs "
                     "labelled dtmax0.04, the case file's)")
    lines += ["", "Commands, machine and wall times: each run's .json (`command`, `load_average`)."]
    return "\n".join(lines) + "\n"


def pressure_part(cfl: float, grid: str = "coarse", periods: float = 0.5, case: Path | None = None) -> dict:
    """The sheet on cases/beetle_case1_<grid>.toml (or the flapping case file ``case``) for ``periods``
    periods in this process (the half-stroke changes of :func:`case_text` on the coarse grid; otherwise the
    case's own time step), with the pressure
    part of the wing force (``plate_position.pressure_gradient_force``) in the wing's frame at every step:
    the chordwise shares of the fluid's momentum balance -sum f dV = F + F_lines + F_layer (immersed/
    control_volume.py) and of its pressure part over each mid-stroke window (and the first half-stroke).  Writes results/beetle_half_stroke/sheet_pressure_part[_<grid>_<periods>T].json."""
    import plate_position
    from ibm_solver.casefile.loader import case_from_dict
    from ibm_solver.observers import StepCallback
    from ibm_solver.simulation import Simulation

    if case is None and grid == "coarse" and periods == 0.5:
        raw = tomllib.loads(case_text("sheet", 0.06, cfl))
        tag = ""
    else:
        path = case if case is not None else ROOT / "cases" / f"beetle_case1_{grid}.toml"
        raw = tomllib.loads(Path(path).read_text())
        raw["time"]["end_time"] = periods * raw["time"]["period"]
        raw["output"]["fields_at"] = []
        tag = f"_{Path(path).stem if case is not None else grid}_{periods:g}T"
    period = raw["time"]["period"]
    rows = []

    def record(sim):
        forcing = sim.solver.forcing
        ib = [b.name for b in forcing.bodies].index("wing")
        R = forcing._pose[ib][0]
        rec = forcing.forces.last_records[ib]
        F = rec.force + rec.line_force + rec.layer_force    # the momentum balance -sum f dV
        Fp = plate_position.pressure_gradient_force(sim.state, forcing, sim.grid)
        rows.append([sim.state.t / period, F @ R[:, 0], -F @ R[:, 1], -Fp @ R[:, 1]])

    sim = Simulation(case_from_dict(raw, "beetle_half_stroke.toml"), ROOT / "runs" / "beetle_half_stroke" /
                     f"sheet_pressure_part{tag}", progress="none", overwrite=True, observers=[StepCallback(record)])
    sim.run()
    a = np.array(rows)
    command = "python validation/beetle_half_stroke.py --pressure-part" + (f" --cfl {cfl:g}" if cfl != 1 else "")
    if tag:
        command += (f" --case {case}" if case is not None else f" --grid {grid}") + f" --periods {periods:g}"
    out = {"command": command, "steps": len(rows), "wall_s": round(sim.wall_seconds, 1)}
    windows = [("first half-stroke", (0.0, 0.5))] if not tag else []
    for p in range(max(int(periods), 1)):
        windows += [(f"period {p + 1} mid-stroke 1", (p + MID[0], p + MID[1]))]
        if periods >= p + 0.85:
            windows += [(f"period {p + 1} mid-stroke 2", (p + 0.65, p + 0.85))]
    for name, (lo, hi) in windows:
        m = a[(a[:, 0] > lo) & (a[:, 0] <= hi)].mean(axis=0)
        out[name] = {"chordwise share": round(float(m[2] / m[1]), 5), "pressure part": round(float(m[3] / m[1]), 5),
                     "rest": round(float((m[2] - m[3]) / m[1]), 5)}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"sheet_pressure_part{tag}.json").write_text(json.dumps(out, indent=1) + "\n")
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", choices=("sheet", "slab"), default="sheet")
    p.add_argument("--thickness", type=float, default=0.06)
    p.add_argument("--cfl", type=float, default=1.0)
    p.add_argument("--case-dt-max", action="store_true", help="keep the case file's dt_max (else 0.04 cfl)")
    p.add_argument("--label", default=None)
    p.add_argument("--analyse", type=Path, default=None, help="analyse an existing run directory instead")
    p.add_argument("--pressure-part", action="store_true",
                   help="the sheet in this process, splitting off the pressure part of the chordwise force")
    p.add_argument("--grid", choices=("draft", "coarse"), default="coarse", help="--pressure-part: the beetle grid")
    p.add_argument("--periods", type=float, default=0.5, help="periods to run (default 1/2: the first half-stroke)")
    p.add_argument("--case", type=Path, default=None, help="--pressure-part: another flapping case file (a sheet wing)")
    a = p.parse_args()
    if a.pressure_part:
        print(json.dumps(pressure_part(a.cfl, a.grid, a.periods, a.case)))
        return
    label = a.label or (f"{a.model}_t{a.thickness:g}_cfl{a.cfl:g}" + (f"_{a.periods:g}T" if a.periods != 0.5 else "")
                        + ("_dtmax0.04" if a.case_dt_max else ""))
    text = case_text(a.model, a.thickness, a.cfl, a.periods, not a.case_dt_max)
    info = {"plate_model": a.model, "thickness": a.thickness, "cfl": a.cfl, "periods": a.periods,
            "dt_max": tomllib.loads(text)["time"]["dt_max"], "dt_max_scaled": not a.case_dt_max,
            "command": "python validation/beetle_half_stroke.py " + " ".join(sys.argv[1:]),
            "machine": f"{os.cpu_count()} cores", "load_average": round(os.getloadavg()[0], 2)}
    if a.analyse is None:
        run_dir = ROOT / "runs" / "beetle_half_stroke" / label
        run_dir.mkdir(parents=True, exist_ok=True)
        case = run_dir.parent / f"{label}.toml"
        case.write_text(text)
        t0 = time.time()
        subprocess.run(["ibm-solver", "-q", "run", str(case), "--out", str(run_dir)], check=True)
        info["wall_s_command"] = round(time.time() - t0, 1)
    else:
        run_dir = a.analyse
    out = analyse(run_dir, label, info)
    (OUT / "summary.md").write_text(summary_md())
    mid = next(r for r in out["windows"] if r["window"] == "mid-stroke 1")
    print(json.dumps({k: out[k] for k in ("label", "mid_share_independent", "steps", "wall_s")}),
          f"mid share {mid['cfd_chordwise_share']:+.4f}")
    ok = a.model != "sheet" or abs(out["mid_share_independent"]) <= SHARE_LIMIT
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
