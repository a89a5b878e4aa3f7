"""Where the CFD's pitching power sits in a period, against the quasi-steady model's, term by term.

    python validation/pitch_power.py RUNDIR [RUNDIR ...] [--period N]

For each run (a flapping run directory with the plate-frame columns of forces.h5): the time means of
C_P_pitch = 2 P_pitch / AR (P_pitch = -etadot T_z, T_z the torque about the span axis in wing components)
over the two stroke reversals (t/T within 0.08 of 0.5 and of 0 / 1) and the two mid-strokes, beside the
model with w = 0 and its five terms (sweep, pitch (rotational drag), coupling, two added-mass terms).
Also the least-squares fit T_z ~ a etadot + b etadot |etadot| of the CFD's pitch torque over the reversal
windows: the pitch damping the CFD shows, to set against the model's rotational drag.
Writes results/pitch_power/summary.md and .json."""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from ibm_solver.casefile.model import load_model_sections  # noqa: E402
from ibm_solver.flapping.analysis import load_run  # noqa: E402
from ibm_solver.quasisteady.analysis import build_model, evaluate_case  # noqa: E402
from ibm_solver.quasisteady.blade_element import COMPONENTS  # noqa: E402
from ibm_solver.quasisteady.efficiency import reference_scales  # noqa: E402

WINDOWS = {"reversal at t/T = 0.5": [(0.42, 0.58)], "reversal at t/T = 0 / 1": [(0.0, 0.08), (0.92, 1.0)],
           "mid-stroke 1": [(0.15, 0.35)], "mid-stroke 2": [(0.65, 0.85)], "period": [(0.0, 1.0)]}
OUT = HERE / "results" / "pitch_power"


def in_windows(s, spans):
    m = np.zeros(s.shape, bool)
    for lo, hi in spans:
        m |= (s >= lo) & (s < hi)
    return m


def model_terms(case):
    model = build_model(load_model_sections(case.raw))
    result, _ = evaluate_case(model, "none")
    sc = reference_scales(model.wing, model.kinematics, model.rho, model.nu)
    s = (model.t - model.t[0]) / model.period
    om = model.omega
    terms = {name: result.torque(name)[:, 2] * om[:, 2] / sc.power_unit for name in COMPONENTS}
    terms["total"] = sum(terms[n] for n in COMPONENTS)
    return s, terms


def analyse(run_dir: Path, index: int) -> dict:
    run = load_run(run_dir)
    f = run.forces
    sel = run.window(index)
    s = run.phase(index)
    dt = f["dt"][sel]
    ms, terms = model_terms(run.case)
    rows = []
    for name, spans in WINDOWS.items():
        m = in_windows(s, spans)
        mm = in_windows(ms, spans)
        share = float(np.dot(dt[m], f["C_P_pitch"][sel][m]) / dt.sum())       # contribution to the period mean
        rows.append({"window": name, "cfd_C_P_pitch_mean": float(np.dot(dt[m], f["C_P_pitch"][sel][m]) / dt[m].sum()),
                     "cfd_contribution_to_period_mean": share,
                     "model_contribution_to_period_mean": {k: float(v[mm].sum() / v.size) for k, v in terms.items()}})
    rev = in_windows(s, WINDOWS["reversal at t/T = 0.5"] + WINDOWS["reversal at t/T = 0 / 1"])
    kin = run.setup.kinematics_cfd
    a = kin.dimensional.sample(f["t"][sel][rev] * kin.time_unit)
    etadot = np.asarray(a.deta) * kin.time_unit
    # wing-frame torque about the span axis: T_z,wing = -P_pitch / etadot (from the recorded split)
    good = np.abs(etadot) > 0.2 * np.abs(etadot).max()
    tz = -f["P_pitch"][sel][rev][good] / etadot[good]
    A = np.stack([etadot[good], etadot[good] * np.abs(etadot[good])], axis=1)
    coef, *_ = np.linalg.lstsq(A, tz, rcond=None)
    resid = tz - A @ coef
    return {"run": str(run_dir), "period": index, "cfd_C_P": float(np.dot(dt, f["C_P"][sel]) / dt.sum()),
            "windows": rows, "reversal_torque_fit": {"a_linear": float(coef[0]), "b_quadratic": float(coef[1]),
                                                     "r2": float(1 - resid.var() / tz.var())}}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--period", type=int, default=1)
    a = p.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    results = [analyse(r, a.period) for r in a.runs]
    lines = ["# Pitching power: CFD against the model (w = 0), by phase", "",
             "Contributions to the period mean of C_P (one wing); the model split into its terms.", ""]
    for r in results:
        lines += [f"## `{r['run']}`, period {r['period']} (CFD C_P {r['cfd_C_P']:.4f})", "",
                  "| window | CFD C_P_pitch (window mean) | CFD contribution | model total | " + " | ".join(COMPONENTS) + " |",
                  "|---|---|---|---|" + "---|" * len(COMPONENTS)]
        for w in r["windows"]:
            m = w["model_contribution_to_period_mean"]
            lines.append(f"| {w['window']} | {w['cfd_C_P_pitch_mean']:+.4f} | {w['cfd_contribution_to_period_mean']:+.4f} | "
                         f"{m['total']:+.4f} | " + " | ".join(f"{m[n]:+.4f}" for n in COMPONENTS) + " |")
        fit = r["reversal_torque_fit"]
        lines += ["", f"CFD pitch torque over the reversals, T_z ~ a etadot + b etadot|etadot| (CFD units): "
                  f"a = {fit['a_linear']:+.4f}, b = {fit['b_quadratic']:+.4f}, R^2 = {fit['r2']:.2f}.", ""]
    (OUT / "summary.md").write_text("\n".join(lines) + "\n")
    (OUT / "summary.json").write_text(json.dumps(results, indent=1) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
