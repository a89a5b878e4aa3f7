"""How the force on a thin plate depends on where the plate sits in the cells.

The AR-3 plate of ``translating_plate.py`` (35 deg, Re 12000 or ``--re``, fixed in a uniform stream
started at t = 0, CFL 0.5; time means over the last two time units: 1 <= t U/c <= 3 unless
``--end-time``) is raised along y by fractions of the fine spacing h, which
moves it within the cells and changes nothing else.  For each offset it records the plate-normal force
C_N, the chordwise share C_T / C_N (towards the trailing edge) and, for a sheet, the part of the force
that is the pressure gradient at its forcing points, -sum_c sum_p (dp/dx_c) dV_p e_c (the pressure
jump each grid line carries across the sheet along its own axis, and the pressure gradient along the
plate acting on the forced points' volume).  A model of the jump's quadrature is printed beside it: a
jump that peaks at the leading edge as 1 / sqrt(distance + 0.02 c), carried by each line that crosses
the planform along the line's axis over the line's cross-section, gives the chordwise share of the
lines alone.  C_N and C_T/C_N are of the fluid's momentum balance -sum f dV = F + F_lines + F_layer (the
line-pressure force and the forcing layer's fluid included); "recorded" is the share of the force that
forces.h5 records: the stress on the sheet, its pressure part along the normal (immersed/control_volume.py).

    NUMBA_NUM_THREADS=1 python plate_position.py                         # sheet, h = 0.06, offsets 0, h/4, h/2
    NUMBA_NUM_THREADS=1 python plate_position.py --model markers --fractions 0,0.25,0.5,0.75
    NUMBA_NUM_THREADS=1 python plate_position.py --delta 0.03 --tag _h0.03
    NUMBA_NUM_THREADS=1 python plate_position.py --re 200 --end-time 8 --fractions 0,0.25,0.5,0.75 --tag _re200

A measurement without a tolerance (docs/immersed.md, "Where the plate sits in the cells");
results in results/plate_position<tag>/."""
import logging
import math

import numpy as np

import ibm_common as common
import translating_plate as tp
from ibm_solver.assembly import build_grid
from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.immersed.kernels import face_pressure_gradient

LE_SOFTENING = 0.02   # chords: the model jump 1 / sqrt(distance from the leading edge + this)


def pressure_gradient_force(state, forcing, grid) -> np.ndarray:
    """-sum over the sheet's forcing points of (dp/dx_c) dV for each component c (inertial, rho = 1)."""
    F = np.zeros(3)
    for c in range(3):
        pts = forcing.points[0][c]
        if pts is None or pts.size == 0:
            continue
        grad = face_pressure_gradient(state.p, c, pts.ijk[pts.forcing], grid.axes[c].face_spacing)
        F[c] = -np.sum(grad * pts.volume[pts.forcing])
    return F


def line_quadrature_share(grid, offset: float) -> float:
    """Chordwise share of the model jump carried by the grid lines crossing the planform (see module doc)."""
    a = math.radians(90.0 - tp.ALPHA_DEG)
    n = np.array([math.cos(a), math.sin(a)])       # plate normal in the x-y plane
    t = np.array([-math.sin(a), math.cos(a)])      # body Y: towards the leading edge
    x0 = np.array([0.0, offset])
    force = np.zeros(2)
    for axis, coords, width in ((0, grid.y.centres[1:-1], grid.y.cell_width[1:-1]),
                                (1, grid.x.centres[1:-1], grid.x.cell_width[1:-1])):
        for q, dq in zip(coords, width):
            # the line along `axis` through q crosses the plate's plane at chord coordinate s
            if axis == 0:
                point = np.array([x0[0] - n[1] * (q - x0[1]) / n[0], q])
            else:
                point = np.array([q, x0[1] - n[0] * (q - x0[0]) / n[1]])
            s = float(t @ (point - x0))
            if -0.5 <= s <= 0.5:
                force[axis] += dq / math.sqrt(0.5 - s + LE_SOFTENING)
    return float(-(force @ t) / (force @ n))


def run(model: str, h: float, offset: float, reynolds: float = tp.RE, end: float = tp.END) -> dict:
    """One offset; the means are over the last two time units up to ``end``."""
    raw = dict(tp.plate_case("sheet", 0.06, False, 0.5, h, offset).raw)
    raw["flow"] = {**raw["flow"], "reynolds": reynolds}
    raw["time"] = {**raw["time"], "end_time": end}
    case = case_from_dict(raw, "translating_plate.toml")
    window = (end - (tp.WINDOW[1] - tp.WINDOW[0]), end)
    pressure = []

    def on_step(state, forcing, grid):
        if model == "sheet" and window[0] < state.t <= window[1] + 1e-9:
            pressure.append(pressure_gradient_force(state, forcing, grid))

    forcing, _, _, grid, wall = common.run_case(case, initial=common.uniform_stream, on_step=on_step,
                                                bodies=common.as_membranes if model == "markers" else None)
    m = common.plate_frame_means(forcing, window, tp.SPAN, momentum_balance=True)
    R = forcing.bodies[0].state(0.0)[0]
    row = {"model": model, "Re": reynolds, "h": h, "offset/h": round(offset / h, 4), "C_N": round(m["C_N"], 4),
           "C_T/C_N %": round(100.0 * m["C_T"] / m["C_N"], 2),
           "recorded C_N": round(m["C_N_recorded"], 4),
           "recorded C_T/C_N %": round(100.0 * m["C_T_recorded"] / m["C_N_recorded"], 2)}
    if pressure:
        fp = np.mean(pressure, axis=0) * 2.0 / tp.SPAN
        row["pressure part C_N"] = round(float(fp @ R[:, 0]), 4)
        row["pressure part C_T/C_N %"] = round(100.0 * float(-fp @ R[:, 1]) / m["C_N"], 2)
    row["line-quadrature model share %"] = round(100.0 * line_quadrature_share(build_grid(case["grid"]), offset), 2)
    row.update({"steps": m["steps"], "wall_s": round(wall * m["steps"], 1)})
    return row


def main():
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    p = common.parser(__doc__, tp.H)
    p.add_argument("--model", default="sheet", choices=("sheet", "markers"),
                   help="the sheet, or the same planform forced through markers (immersed/regularized.py)")
    p.add_argument("--fractions", default="0,0.25,0.5", help="offsets as fractions of h, comma-separated")
    p.add_argument("--re", type=float, default=tp.RE, help="Reynolds number U c / nu")
    args = p.parse_args()
    end = args.end_time if args.end_time is not None else tp.END
    rows = []
    for f in (float(x) for x in args.fractions.split(",")):
        rows.append(run(args.model, args.delta, f * args.delta, args.re, end))
        print(rows[-1], flush=True)
    out = common.results_dir("plate_position", args.tag + ("" if args.model == "sheet" else "_markers"))
    info = {"alpha_deg": tp.ALPHA_DEG, "reynolds": args.re, "span": tp.SPAN, "cfl": 0.5,
            "window": [end - (tp.WINDOW[1] - tp.WINDOW[0]), end]}
    print("\n".join(common.write_summary(out, "Thin plate fixed in a stream, raised within the cells", rows, info)))


if __name__ == "__main__":
    main()
