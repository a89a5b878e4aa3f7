"""Cost of the immersed boundary: ns per cell and step of the oscillating-cylinder case (KC = 5,
Re = 100) without a body, with the cylinder held fixed and with it oscillating, and the share of
the step spent in the forcing hook (point classification, targets, mass source, force integrals;
the time stepper's "forcing" timer).  Fixed dt = cfl * h / U_max, started from rest; the first
``--warm`` steps are not timed.  Writes validation/results/oscillating_cylinder<tag>/ibm_cost.{json,md}."""
import copy
import logging
import time

import numpy as np

import ibm_common as common
from ibm_solver.assembly import build_grid, build_solver
from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.ns.parallel import SerialDecomposition


def time_variant(case, variant: str, steps: int, warm: int) -> dict:
    raw = copy.deepcopy(dict(case.raw))
    if variant == "no body":
        raw.pop("bodies")
    elif variant == "fixed body":
        raw["bodies"]["body"][0]["motion"] = "fixed"
    solver = build_solver(case_from_dict(raw, case.source), decomposition=SerialDecomposition(build_grid(case["grid"])))
    grid, ts, st = solver.grid, solver.stepper, solver.state
    solver.boundary_conditions.fill_velocity_halos(st, 0.0)
    dt = case["time"]["cfl"] * grid.min_spacing()
    for _ in range(warm):
        ts.step(st, dt)
    ts.reset_timers()
    t0 = time.perf_counter()
    for _ in range(steps):
        ts.step(st, dt)
    wall = time.perf_counter() - t0
    per = 1e9 / (grid.cells * steps)
    stages = {k: round(v * per, 1) for k, v in ts.stage_seconds.items()}
    out = {"variant": variant, "cells": grid.cells, "steps": steps, "ns_per_cell_step": round(wall * per, 1),
           "forcing_ns_per_cell_step": stages["forcing"],
           "forcing_share": round(stages["forcing"] / (wall * per), 4), "stages_ns_per_cell_step": stages}
    if forcing is not None:
        out["body_points_u"] = int(forcing.points[0][0].size)
        out["forcing_points_u"] = int(np.count_nonzero(forcing.points[0][0].forcing))
    return out


def main():
    logging.basicConfig(level=logging.WARNING)
    p = common.parser(__doc__, 0.025)
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--warm", type=int, default=10)
    args = p.parse_args()
    case = common.load("oscillating_cylinder", args.delta, None, args.cfl, common.parse_ranges(args.range))
    rows = [time_variant(case, v, args.steps, args.warm) for v in ("no body", "fixed body", "moving body")]
    out = common.results_dir("oscillating_cylinder", args.tag)
    table = [{k: r[k] for k in ("variant", "cells", "steps", "ns_per_cell_step", "forcing_ns_per_cell_step",
                                "forcing_share")} for r in rows]
    md = common.write_summary(out, f"IBM cost, oscillating cylinder case (delta = {args.delta})", table,
                              {"variants": rows}, stem="ibm_cost")
    print("\n".join(md))


if __name__ == "__main__":
    main()
