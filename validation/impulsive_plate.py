"""Impulsively started flat plate normal to itself (Re = 100): no leakage and a drag of the right sign and size.

Leakage: after every step, the plate's u-points are classified at the step's end time; in each grid row
crossing the plate the relative velocity u - U at its deep points (inside points when a row has none:
there div u = 0, so the flux relative to the plate is the same through all of them) times the row's
height, summed over the rows and divided by U c: the relative volume flux through the plate.  Target:
its mean over the second half of the run and its largest magnitude there below 1% of U c.
Drag: opposing the motion, C_D = 2|F_x|/(U^2 c) between 1.5 and 4 over the last 10% of the run (a loose
bound: the 2D value after the start transient is about 2-3).  Writes validation/results/impulsive_plate<tag>/."""
import logging
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ibm_common as common  # noqa: E402
from ibm_solver.immersed.forcing_points import classify_component  # noqa: E402


def sheet_relative_flux(st, forcing, grid) -> float:
    """The same for a sheet (normal along x): in each grid row crossing it, u linearly interpolated at the
    sheet between the two u-points that straddle it, minus the plate's velocity, times the row height."""
    body = forcing.bodies[0]
    _, x0, v0, _ = body.state(st.t)
    xs = x0[0]
    i = int(np.searchsorted(grid.x.faces, xs)) - 1        # faces i <= xs < i + 1
    w = (xs - grid.x.faces[i]) / (grid.x.faces[i + 1] - grid.x.faces[i])
    rows = np.nonzero(np.abs(grid.y.centres) < 0.5)[0]
    u_s = (1 - w) * st.u[i, rows, 1] + w * st.u[i + 1, rows, 1]
    return float(np.sum((u_s - v0[0]) * grid.y.cell_width[rows]))


def relative_flux(st, forcing, grid) -> float:
    """Volume flux through the plate relative to it, per unit span, over U c (U = 1, c = 1)."""
    body = forcing.bodies[0]
    if body.shape.thickness == 0.0:
        return sheet_relative_flux(st, forcing, grid)
    pts = classify_component(grid, 0, body, st.t)
    _, _, v0, _ = body.state(st.t)
    flux = 0.0
    for j in np.unique(pts.ijk[pts.inside, 1]):
        row = pts.inside & (pts.ijk[:, 1] == j)
        deep = row & ~pts.forcing
        sel = deep if deep.any() else row
        rel = st.u[pts.ijk[sel, 0], j, pts.ijk[sel, 2]] - v0[0]
        flux += float(np.mean(rel)) * grid.y.cell_width[j]
    return flux


def main():
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    p = common.parser(__doc__, 0.02)
    p.add_argument("--plate-model", choices=("slab", "sheet"), default=None, help="override the case's plate_model")
    args = p.parse_args()
    case = common.load("impulsive_plate", args.delta, args.end_time, args.cfl, common.parse_ranges(args.range),
                       body={"plate_model": args.plate_model} if args.plate_model else None)
    leak_t, leak = [], []

    def record(st, forcing, grid):
        leak_t.append(st.t)
        leak.append(relative_flux(st, forcing, grid))

    forcing, ts, st, grid, wall = common.run_case(case, every=200, on_step=record)
    leak_t, leak = np.array(leak_t), np.array(leak)
    half = leak_t > 0.5 * leak_t[-1]
    leak_mean, leak_max = float(np.mean(leak[half])), float(np.max(np.abs(leak[half])))
    t, cf = common.coefficients(forcing, case, grid)
    n = max(len(t) // 10, 1)
    cd = -float(np.mean(cf[-n:, 0]))
    ok = abs(leak_mean) < 0.01 and leak_max < 0.01 and 1.5 < cd < 4.0
    out = common.results_dir("impulsive_plate", args.tag)
    rows = [{"quantity": "relative flux / (U c), mean over 2nd half", "computed": f"{leak_mean:.5f}", "target": "abs < 0.01",
             "pass": abs(leak_mean) < 0.01},
            {"quantity": "relative flux / (U c), max abs over 2nd half", "computed": f"{leak_max:.5f}", "target": "< 0.01",
             "pass": leak_max < 0.01},
            {"quantity": "C_D (last 10%)", "computed": f"{cd:.3f}", "target": "1.5-4", "pass": 1.5 < cd < 4.0}]
    info = common.run_info(case, grid, wall)
    info["dt_over_h_over_U"] = case["time"]["cfl"]
    md = common.write_summary(out, f"Impulsively started plate (delta = {args.delta}, dt = {info['dt']})", rows, info)
    common.write_history(out / "history.csv", t, {"C_D": -cf[:, 0], "relative_flux": leak})
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    ax.plot(t, -cf[:, 0])
    ax.set_ylim(0, 8)
    ax.set_ylabel("C_D")
    bx.plot(leak_t, leak)
    bx.axhline(0.0, color="0.6", lw=0.8)
    bx.set_ylabel("flux through plate / (U c)")
    bx.set_xlabel("t U / c")
    fig.tight_layout()
    fig.savefig(out / "cd.png", dpi=120)
    print("\n".join(md))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
