"""A 2D sheet (flat plate of zero thickness) at 35 deg, Re 1000, started impulsively: moving through still
fluid (walls) against fixed in a uniform stream (inflow / convective outflow), for a list of time steps.

For each run it prints the plate-normal force C_N and the chordwise share C_T / C_N (towards the trailing
edge; C = 2 F / (U^2 c) per unit span, time mean over 1 < t U / c <= 3) and the final kinetic energy.
h = c / 50 around the plate (``--h``), geometric stretching 1.08 to a box of 18 x 16 chords.  A
measurement of the moving sheet's dependence on dt (docs/immersed.md, "The time step and a moving
sheet"); it has no tolerance.

    NUMBA_NUM_THREADS=1 python translating_sheet_2d.py --runs m0.5,m0.37,m0.25,m0.18,m0.125,f0.5,f0.25

(``m``: moving, ``f``: fixed, then the CFL = U dt / h.)"""
import argparse
import logging

import ibm_common as common
from ibm_solver.casefile.loader import case_from_dict

ALPHA_DEG = 35.0
WINDOW = (1.0, 3.0)


def sheet_case(moving: bool, cfl: float, h: float, reynolds: float, end: float):
    fine_x = [-0.7 - end, 1.2] if moving else [-0.7, 1.2]
    stretched = dict(kind="stretched", delta=h, ratio=1.08)
    raw = {"case": {"name": "translating_sheet_2d"},
           "grid": {"x": dict(stretched, range=[-8.0, 10.0], fine=fine_x),
                    "y": dict(stretched, range=[-8.0, 8.0], fine=[-0.8, 0.6]), "z": {"kind": "2d"}},
           "flow": {"reynolds": reynolds},
           "boundary": ({f: {"kind": "wall"} for f in ("x_low", "x_high", "y_low", "y_high")} if moving else
                        {"x_low": {"kind": "inflow", "velocity": [1.0, 0.0, 0.0]},
                         "x_high": {"kind": "convective_outflow"},
                         "y_low": {"kind": "symmetry"}, "y_high": {"kind": "symmetry"}}),
           "time": {"end_time": end, "cfl": cfl}, "initial": {"kind": "rest"},
           "bodies": {"body": [{"name": "plate", "shape": "plate", "plate_model": "sheet", "thickness": 0.05,
                                "chord": 1.0, "span": [-10.0, 10.0], "rotation_deg": [0.0, 0.0, 90.0 - ALPHA_DEG],
                                "reference_area": 1.0,
                                **({"motion": "impulsive", "velocity": [-1.0, 0.0, 0.0]} if moving else {})}]}}
    return case_from_dict(raw, "translating_sheet_2d.toml")


def run(moving: bool, cfl: float, h: float, reynolds: float, end: float = WINDOW[1]) -> dict:
    case = sheet_case(moving, cfl, h, reynolds, end)
    # the fixed plate: the stream exists at t = 0
    forcing, stepper, state, grid, wall = common.run_case(case, initial=None if moving else common.uniform_stream)
    m = common.plate_frame_means(forcing, WINDOW, grid.z.length, momentum_balance=True)
    return {"plate": "moving" if moving else "fixed", "cfl": cfl, "h": h, "Re": reynolds, "C_N": round(m["C_N"], 4),
            "C_T/C_N %": round(100.0 * m["C_T"] / m["C_N"], 2), "KE": round(float(stepper.kinetic_energy(state)), 4),
            "steps": m["steps"], "wall_s": round(wall * m["steps"], 1)}


def main():
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", default="m0.5,m0.25,f0.5,f0.25", help="comma-separated m<CFL> / f<CFL>")
    p.add_argument("--h", type=float, default=0.02)
    p.add_argument("--re", type=float, default=1000.0)
    args = p.parse_args()
    for item in args.runs.split(","):
        if item[:1] not in ("m", "f"):
            raise SystemExit(f"--runs {item!r}: expected m<CFL> or f<CFL>")
        print(run(item[0] == "m", float(item[1:]), args.h, args.re), flush=True)


if __name__ == "__main__":
    main()
