"""The plate's thickness at the fruit fly's Reynolds number: a 2D flat plate at alpha = 37 deg held fixed in a
uniform stream started at t = 0, Re = U c / nu = 253 (D. virilis, validation/fruit_fly_hover.py), as the
zero-thickness sheet and as slabs of thickness t = 0.03 c (the thickness assumed for Sun & Tang's wing,
validation/reference/fruit_fly.toml) and 0.06 c, on a grid fine enough to resolve the 3% slab (h = c / 100
near the plate: three cells across it).

For each run it writes the time means over 1 < t U / c <= 3.5 (the distance that the fruit fly's radius of
gyration travels in a half-stroke, 3.6 chords) of the lift C_L (across the stream), the drag C_D (along
it), D / L, the plate-normal force C_N and the chordwise share C_T / C_N (towards the trailing edge); C = 2
F / (U^2 c) per unit span; for the sheet its recorded force (the stress on it) and its fluid's momentum
balance.  The fixed plate is the configuration in which a slab carries no chordwise artefact of its own
(docs/immersed.md, "Why the wing is a sheet"), so the slab - sheet difference here is the thickness's.
Grid: h around the plate, geometric stretching 1.06 to a box of 18 x 16 chords (inflow, convective outflow,
symmetry sides), dt = 0.5 h / (3 U).  A measurement for the fruit fly's "where the results part from Sun & Tang"
(validation/results/fruit_fly_hover/cfd/summary.md); it has no tolerance.

    NUMBA_NUM_THREADS=1 python plate_thickness_2d.py                       # h = c/100: sheet, t = 0.03, 0.06
    NUMBA_NUM_THREADS=1 python plate_thickness_2d.py --h 0.005 --tag _h0.005 --runs sheet,0.03
    NUMBA_NUM_THREADS=1 python plate_thickness_2d.py --alpha 0 --tag _a0   # the skin friction alone: C_D against
                                                                          # the laminar plate's (Blasius, Imai 1957)

Results: validation/results/plate_thickness_2d<tag>/ (summary.md, .json, .csv and each run's force history).
"""
import argparse
import logging
import math

import ibm_common as common
from ibm_solver.casefile.loader import case_from_dict

ALPHA_DEG = 37.0
REYNOLDS = 253.0
WINDOW = (1.0, 3.5)
CFL = 0.5
#: dt = CFL h / MAX_VELOCITY: the flow round the plate's edges reaches about 2-3 U after the start
MAX_VELOCITY = 3.0


def plate_case(thickness: float | None, h: float, alpha_deg: float = ALPHA_DEG):
    """The case: a plate of chord 1 centred at the origin, its normal (body x) at alpha from the stream's
    normal, leading edge upstream; ``thickness`` None: the sheet, else a slab of that thickness."""
    stretched = dict(kind="stretched", delta=h, ratio=1.06)
    plate = {"name": "plate", "shape": "plate", "chord": 1.0, "span": [-10.0, 10.0],
             "rotation_deg": [0.0, 0.0, 90.0 - alpha_deg], "reference_area": 1.0,
             **({"plate_model": "sheet", "thickness": 0.03} if thickness is None else
                {"plate_model": "slab", "thickness": thickness})}
    raw = {"case": {"name": "plate_thickness_2d"},
           "grid": {"x": dict(stretched, range=[-8.0, 10.0], fine=[-0.7, 1.2]),
                    "y": dict(stretched, range=[-8.0, 8.0], fine=[-0.8, 0.6]), "z": {"kind": "2d"}},
           "flow": {"reynolds": REYNOLDS},
           "boundary": {"x_low": {"kind": "inflow", "velocity": [1.0, 0.0, 0.0]},
                        "x_high": {"kind": "convective_outflow"},
                        "y_low": {"kind": "symmetry"}, "y_high": {"kind": "symmetry"}},
           "time": {"end_time": WINDOW[1], "cfl": CFL}, "initial": {"kind": "rest"},
           "bodies": {"body": [plate]}}
    return case_from_dict(raw, "plate_thickness_2d.toml")


def run(thickness: float | None, h: float, alpha_deg: float = ALPHA_DEG) -> tuple[dict, dict]:
    case = plate_case(thickness, h, alpha_deg)
    forcing, stepper, state, grid, wall = common.run_case(case, MAX_VELOCITY, initial=common.uniform_stream)
    rec = common.plate_frame_means(forcing, WINDOW, grid.z.length)   # the stream along x: C_x drag, C_y lift
    m = common.plate_frame_means(forcing, WINDOW, grid.z.length, momentum_balance=True)
    cl, cd = rec["C_y"], rec["C_x"]
    row = {"plate": "sheet" if thickness is None else f"slab t = {thickness:g}", "h": h,
           "C_L": round(cl, 4), "C_D": round(cd, 4), "D/L": round(cd / cl, 4) if alpha_deg != 0.0 else "",
           "C_N": round(rec["C_N"], 4), "C_T": round(rec["C_T"], 4),
           "C_T/C_N %": round(100.0 * rec["C_T"] / rec["C_N"], 2) if alpha_deg != 0.0 else "",
           "momentum balance C_N": round(m["C_N"], 4) if thickness is None else "",
           "momentum balance C_T": round(m["C_T"], 4) if thickness is None else "",
           "cells": grid.cells, "steps": m["steps"], "wall_s": round(wall * m["steps"], 1)}
    return row, forcing.forces.series("plate")


def main():
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", default="sheet,0.03,0.06", help="comma-separated: sheet, or a slab thickness / c")
    p.add_argument("--h", type=float, default=0.01, help="spacing around the plate / c")
    p.add_argument("--tag", default="", help="suffix of the results folder")
    p.add_argument("--alpha", type=float, default=ALPHA_DEG, help="angle of attack [deg] (0: the skin friction alone)")
    args = p.parse_args()
    out = common.results_dir("plate_thickness_2d", args.tag)
    rows = []
    for item in args.runs.split(","):
        thickness = None if item == "sheet" else float(item)
        row, s = run(thickness, args.h, args.alpha)
        rows.append(row)
        print(row, flush=True)
        name = "sheet" if thickness is None else f"slab_t{thickness:g}"
        common.write_history(out / f"history_{name}.csv", s["t"],
                             {"Fx": s["force"][:, 0], "Fy": s["force"][:, 1]}, every=5)
    sheet = next((r for r in rows if r["plate"] == "sheet"), None)
    if sheet is not None:
        for r in rows:
            # at alpha 0 C_L is only the grid's asymmetry about the plate
            for k in ("D/L", "C_L", "C_D") if args.alpha != 0.0 else ("C_D",):
                r[f"{k} vs sheet %"] = round(100.0 * (r[k] / sheet[k] - 1.0), 2)
    if args.alpha == 0.0:
        for r in rows:   # the laminar flat plate's skin friction, both sides (Blasius; Imai 1957's second order)
            r["Blasius C_D"] = round(2.0 * 1.328 / math.sqrt(REYNOLDS), 4)
            r["Blasius-Imai C_D"] = round(2.0 * (1.328 / math.sqrt(REYNOLDS) + 2.326 / REYNOLDS), 4)
    info = {"alpha_deg": args.alpha, "reynolds": REYNOLDS, "h": args.h, "dt": f"{CFL} h / {MAX_VELOCITY}",
            "window_t_U_over_c": WINDOW,
            "forces": "recorded (the stress on the plate); the sheet's momentum balance beside it"}
    md = common.write_summary(out, f"2D plate fixed in a stream at {args.alpha:g} deg, Re 253: the sheet against "
                              "slabs of finite thickness", rows, info)
    print("\n".join(md))


if __name__ == "__main__":
    main()
