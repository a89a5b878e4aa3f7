"""A 2D flat plate (sheet) pitching about its mid-chord in still fluid, small amplitude: the torque is the
added-mass moment T = -I_a etaddot, I_a = pi rho c^4 / 128 per unit span (potential flow about the
mid-chord), which checks the sign and size of the CFD's pitch torque and pitching power.

eta(t) = A sin(2 pi t / T_p), A = 0.1 rad, T_p = 4 c / U_ref (edge speed A pi c / T_p = 0.08), Re = 1e5
on U_ref = 1, c = 1; h = c / 100.  The fitted I_a (least squares of T against -etaddot over the last two
cycles) must be within 10% of pi / 128.  The cycle-mean pitching power (-etadot T) must not be negative
(the plate works on the fluid; the vortices its sharp edges shed absorb power, which added mass alone
does not); it is reported as a fraction of the instantaneous power's amplitude.  Measured with --re:
I_a = 0.0319 at Re 1000 (h = c/50 and c/100 agree to 0.1%), 0.0282 at Re 1e4, 0.0258 at Re 1e5.
Writes validation/results/pitching_plate/."""
import logging
import math
import sys

import numpy as np

import ibm_common as common
from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.immersed.motion import rotation_z

AMPLITUDE = 0.1
PERIOD = 4.0
CYCLES = 3
H = 0.01
RE = 100000.0
IA_EXACT = math.pi / 128.0


class Pitching:
    """eta(t) = A sin(2 pi t / T_p) about the body z axis through the origin (the plate's mid-chord)."""

    def pose(self, t):
        return rotation_z(AMPLITUDE * math.sin(2 * math.pi * t / PERIOD)), np.zeros(3)

    def velocity(self, t):
        w = 2 * math.pi / PERIOD
        return np.zeros(3), np.array([0.0, 0.0, AMPLITUDE * w * math.cos(w * t)])


def main():
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    p = common.parser(__doc__, H)
    p.add_argument("--re", type=float, default=RE)
    args = p.parse_args()
    h = args.delta
    raw = {"case": {"name": "pitching_plate"},
           "grid": {"x": {"kind": "stretched", "range": [-8.0, 8.0], "fine": [-0.7, 0.7], "delta": h, "ratio": 1.08},
                    "y": {"kind": "stretched", "range": [-8.0, 8.0], "fine": [-0.7, 0.7], "delta": h, "ratio": 1.08},
                    "z": {"kind": "2d"}},
           "flow": {"reynolds": args.re},
           "boundary": {f: {"kind": "wall"} for f in ("x_low", "x_high", "y_low", "y_high")},
           "time": {"end_time": CYCLES * PERIOD, "cfl": args.cfl or 0.5}, "initial": {"kind": "rest"},
           "bodies": {"body": [{"name": "plate", "shape": "plate", "plate_model": "sheet", "thickness": 0.02,
                                "chord": 1.0, "span": [-10.0, 10.0], "rotation_deg": [0.0, 0.0, 90.0]}]}}
    case = case_from_dict(raw, "pitching_plate.toml")

    def pitching(bodies):   # the plate (chord along y at rest) pitches about z through its mid-chord
        base = bodies[0].motion.rotation

        class Motion(Pitching):
            def pose(self, t):
                R, x0 = Pitching.pose(self, t)
                return R @ base, x0

        bodies[0].motion = Motion()
        return bodies

    forcing, ts, st, grid, wall = common.run_case(case, max_velocity=0.2, bodies=pitching)
    s = forcing.forces.series("plate")
    t, tz, p = s["t"], s["torque"][:, 2] / grid.z.length, s["power"] / grid.z.length
    w = 2 * math.pi / PERIOD
    tm = t - 0.5 * np.diff(np.r_[0.0, t])                   # records are step means: mid-step time
    etaddot = -AMPLITUDE * w * w * np.sin(w * tm)
    late = tm >= (CYCLES - 2) * PERIOD
    ia = float(np.linalg.lstsq(-etaddot[late, None], tz[late], rcond=None)[0][0])
    amp_p = float(np.abs(p[late]).max())
    mean_p = float(np.mean(p[late]))
    ok = abs(ia / IA_EXACT - 1) <= 0.10 and mean_p >= 0.0
    rows = [{"quantity": "added moment of inertia I_a (fit)", "computed": f"{ia:.5f}", "target": f"{IA_EXACT:.5f} +- 10%",
             "pass": abs(ia / IA_EXACT - 1) <= 0.10},
            {"quantity": "cycle-mean pitching power / its amplitude", "computed": f"{mean_p / amp_p:+.4f}",
             "target": ">= 0", "pass": mean_p >= 0.0}]
    out = common.results_dir("pitching_plate", args.tag)
    info = common.run_info(case, grid, wall, steps=len(t))
    info["reynolds"] = args.re
    md = common.write_summary(out, f"2D sheet pitching in still fluid (h = {h}, Re = {args.re:g}), added-mass torque",
                              rows, info)
    common.write_history(out / "history.csv", t, {"T_z": tz, "P": p, "minus_Ia_exact_etaddot": -IA_EXACT * etaddot})
    print("\n".join(md))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
