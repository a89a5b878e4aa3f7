"""A flat plate of aspect ratio 3 at alpha = 35 deg, Re = 12000, started impulsively: the plate moving
through fluid at rest against the same plate held fixed in a uniform stream started at t = 0 (a
Galilean pair: the same flow, but only the moving plate sweeps across the grid).

For each plate model (``slab`` of thickness 0.06 and 0.12, forced from outside with the band;
``sheet``, zero thickness, forced from both sides) and each time step (CFL 0.5 and 0.25), it records the
plate-normal force C_N, the chordwise force towards the trailing edge C_T (both 2 F / (U^2 c b), time
mean over 1 <= t U / c <= 3) and D / L - tan(alpha) (zero for a force normal to the plate), for a sheet of
the fluid's momentum balance -sum f dV = F + F_lines + F_layer, and the chordwise share of the recorded force
(for a sheet the stress on it, its pressure part along its normal, immersed/control_volume.py; for a slab
the two are the same).  Grid:
uniform h = 0.06 c around the plate (the coarse beetle's spacing), geometric stretching (1.12) to a
box of 16 x 12 x 12 chords (moving: walls; fixed: inflow, convective outflow, symmetry sides).

Tolerance (the thin-plate issue's criterion for a plate at mid-stroke): the sheet's |C_T| <= 3% of C_N in
every run.  Everything else is a measurement, written to validation/results/translating_plate<tag>/."""
import logging
import math
import sys


import ibm_common as common
from ibm_solver.casefile.loader import case_from_dict

ALPHA_DEG = 35.0
RE = 12000.0
H = 0.06
END = 3.0
WINDOW = (1.0, 3.0)
SPAN = 3.0
RUNS = [  # (model, thickness, moving, cfl)
    ("slab", 0.06, False, 0.5), ("slab", 0.06, True, 0.5), ("slab", 0.12, False, 0.5), ("slab", 0.12, True, 0.5),
    ("sheet", 0.06, False, 0.5), ("sheet", 0.06, True, 0.5),
    ("slab", 0.06, True, 0.25), ("sheet", 0.06, True, 0.25), ("sheet", 0.06, False, 0.25)]
SHEET_SHARE_LIMIT = 0.03


def plate_case(model: str, thickness: float, moving: bool, cfl: float, h: float = H, offset: float = 0.0):
    """The case dict of one run (plate chord along -x at incidence alpha, leading edge upstream; its centre
    raised by ``offset`` along y, which moves it within the cells)."""
    fine_x = [-0.7 - END, 1.2] if moving else [-0.7, 1.2]
    stretched = dict(kind="stretched", delta=h, ratio=1.12)
    raw = {"case": {"name": "translating_plate"},
           "grid": {"x": dict(stretched, range=[-6.0, 10.0], fine=fine_x),
                    "y": dict(stretched, range=[-6.0, 6.0], fine=[-0.8, 0.6]),
                    "z": dict(stretched, range=[-6.0, 6.0], fine=[-1.75, 1.75])},
           "flow": {"reynolds": RE},
           "boundary": ({f: {"kind": "wall"} for f in ("x_low", "x_high", "y_low", "y_high", "z_low", "z_high")}
                        if moving else
                        {"x_low": {"kind": "inflow", "velocity": [1.0, 0.0, 0.0]}, "x_high": {"kind": "convective_outflow"},
                         **{f: {"kind": "symmetry"} for f in ("y_low", "y_high", "z_low", "z_high")}}),
           "time": {"end_time": END, "cfl": cfl},
           "initial": {"kind": "rest"},
           "bodies": {"body": [{"name": "plate", "shape": "plate", "plate_model": model, "thickness": thickness,
                                "chord": 1.0, "span": [-SPAN / 2, SPAN / 2], "rotation_deg": [0.0, 0.0, 90.0 - ALPHA_DEG],
                                "centre": [0.0, offset, 0.0],
                                **({"motion": "impulsive", "velocity": [-1.0, 0.0, 0.0]} if moving else {})}]}}
    return case_from_dict(raw, "translating_plate.toml")


def run_one(model, thickness, moving, cfl, h=H):
    case = plate_case(model, thickness, moving, cfl, h)
    # the fixed plate: the stream exists at t = 0, as the moving plate's relative flow
    forcing, ts, st, grid, wall = common.run_case(case, initial=None if moving else common.uniform_stream)
    s = forcing.forces.series("plate")
    m = common.plate_frame_means(forcing, WINDOW, SPAN, momentum_balance=True)
    cn, ct, cl, cd = m["C_N"], m["C_T"], m["C_y"], m["C_x"]
    return {"model": model, "thickness": thickness if model == "slab" else 0.0, "plate": "moving" if moving else "fixed",
            "h": h, "cfl": cfl, "C_N": round(cn, 4), "C_T": round(ct, 4), "C_T/C_N %": round(100 * ct / cn, 2),
            "recorded C_N": round(m["C_N_recorded"], 4),
            "recorded C_T/C_N %": round(100 * m["C_T_recorded"] / m["C_N_recorded"], 2),
            "D/L/tan(a) - 1 %": round(100 * (cd / cl / math.tan(math.radians(ALPHA_DEG)) - 1), 1),
            "cells": grid.cells, "steps": len(s["t"]), "wall_s": round(wall * len(s["t"]), 1)}, s


def main():
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    p = common.parser(__doc__, H)
    p.add_argument("--only", default="", help="comma-separated run numbers (0-based) of the standard set")
    args = p.parse_args()
    picks = [int(i) for i in args.only.split(",")] if args.only else range(len(RUNS))
    out = common.results_dir("translating_plate", args.tag)
    rows, histories = [], {}
    for i in picks:
        row, s = run_one(*RUNS[i], h=args.delta)
        rows.append(row)
        histories[f"{row['model']}_{row['thickness']}_{row['plate']}_h{row['h']}_cfl{row['cfl']}"] = s
        print(row, flush=True)
    ok = all(abs(r["C_T/C_N %"]) <= 100 * SHEET_SHARE_LIMIT for r in rows if r["model"] == "sheet")
    info = {"alpha_deg": ALPHA_DEG, "reynolds": RE, "h": args.delta, "span": SPAN, "window": WINDOW,
            "criterion": f"sheet |C_T| / C_N <= {SHEET_SHARE_LIMIT:.0%}", "pass": ok}
    md = common.write_summary(out, "Translating AR-3 plate at 35 deg, Re 12000: moving against fixed (Galilean pair)",
                              rows, info)
    for name, s in histories.items():
        common.write_history(out / f"history_{name}.csv", s["t"], {"Fx": s["force"][:, 0], "Fy": s["force"][:, 1],
                                                                   "Fz": s["force"][:, 2]})
    print("\n".join(md))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
