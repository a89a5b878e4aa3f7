"""What -f holds at a sheet's forcing points: the revolving plate of ``revolving_plate.py`` with -f split at
every substep into its parts (per unit volume, along each point's own axis c):

    A = (u^{k-1} - target) / dt           the acceleration of the layer's fluid to its target
    C = -gamma_k N^{k-1} - zeta_k N^{k-2}  its convective momentum flux, div(uu)
    P = -2 alpha_k G_c p^{k-1}             the explicit pressure gradient
    V = -f - A - C - P                     the explicit viscous term (2 alpha_k / Re) L u^{k-1}

each summed over the points with their volumes and taken along the plate's chord (towards the trailing edge),
span (towards the tip) and normal (the side facing the axis, as C_N) at the substep's pose, as dt-weighted means over the window of
``revolving_plate.py``, over the mean C_N of the recorded force.  The recorded force is the stress (-f + du/dt
+ div(uu) = the pressure and viscous parts, the pressure along the normal); A and C are the forcing layer's
fluid, which -f alone would count as the plate's (docs/immersed.md, "The sheet's force").

    NUMBA_NUM_THREADS=1 python sheet_force_parts.py [--alpha 35] [--offset 0.03]

A measurement without a tolerance; writes results/sheet_force_parts/alpha<A>_offset<DY>.json."""
from __future__ import annotations

import argparse
import json

import numpy as np

import ibm_common as common
import revolving_plate as rp
from ibm_solver.immersed.kernels import face_pressure_gradient
from ibm_solver.immersed.kim2001 import Kim2001Forcing, _gather
from ibm_solver.ns.rk3 import SUBSTEPS

PARTS = ("A", "C", "P", "V")
DIRECTIONS = ("chord", "span", "normal")


def split_run(alpha: float, offset: float) -> dict:
    """Run the revolving plate with -f split at every substep (the forcing's substep hooks wrapped)."""
    steps, acc, explicit_pressure = [], {}, {}
    begin, end = Kim2001Forcing.begin_substep, Kim2001Forcing.end_substep

    def begin_split(self, k, t_k, dt, state, convection=None):
        begin(self, k, t_k, dt, state, convection)
        if state is not None:
            for c in range(3):
                pts = self.points[0][c]
                explicit_pressure[c] = -SUBSTEPS[k].two_alpha * face_pressure_gradient(
                    state.p, c, pts.ijk, self.grid.axes[c].face_spacing)

    def end_split(self, k, state, convection):
        R = self._pose[0][0]
        axis = np.asarray(self.bodies[0].motion.axis, float)
        dirs = {"chord": -R[:, 1], "span": R[:, 2], "normal": R[:, 0] * np.sign(R[:, 0] @ axis)}
        sub = SUBSTEPS[k]
        for c in range(3):
            if not self._forced[c]:
                continue
            pts = self.points[0][c]
            A = (self.u_before[0][c] - self.target[0][c]) / self._dt
            C = -sub.gamma * _gather(convection, c, pts, self.grid.array_shape)
            if sub.zeta != 0.0:
                C = C - sub.zeta * self.conv_before[0][c]
            P = explicit_pressure[c]
            V = -self.forcing[0][c] - A - C - P
            for name, part in zip(PARTS, (A, C, P, V)):
                total = float(np.dot(part, pts.volume))
                for d, e in dirs.items():
                    acc[(name, d)] = acc.get((name, d), 0.0) + total * e[c]
        end(self, k, state, convection)
        if k == SUBSTEPS[-1].k:
            steps.append(dict(acc))
            acc.clear()

    Kim2001Forcing.begin_substep, Kim2001Forcing.end_substep = begin_split, end_split
    try:
        row, hist = rp.run_one(alpha, 1.0, None, "_force_parts", None, offset)
    finally:
        Kim2001Forcing.begin_substep, Kim2001Forcing.end_substep = begin, end
    geom = rp.plate_geometry(rp.build_case(alpha, 1.0, None, "_force_parts", None, offset)["bodies"]["body"][0])
    scale = 2.0 / (geom["u2"] ** 2 * geom["area"])
    n = min(len(steps), len(hist["t"]))
    sel = (hist["s"][:n] >= rp.WINDOW[0]) & (hist["s"][:n] <= rp.WINDOW[1])
    w = hist["dt"][:n][sel]
    cn = rp.window_mean(hist, "C_N")
    parts = {}
    for name in PARTS:
        for d in DIRECTIONS:
            v = np.array([s.get((name, d), 0.0) for s in steps[:n]])[sel]
            parts[f"{name} {d} % of C_N"] = round(100.0 * scale * float(np.dot(v, w) / w.sum()) / cn, 2)
    return {"command": f"NUMBA_NUM_THREADS=1 python sheet_force_parts.py --alpha {alpha:g} --offset {offset:g}",
            "recorded": {k: row[k] for k in ("C_N", "C_T/C_N %", "C_S/C_N %", "lines C_T/C_N %", "lines C_S/C_N %",
                                             "wall_s")},
            "parts of -f": parts}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--alpha", type=float, default=35.0)
    p.add_argument("--offset", type=float, default=0.03)
    a = p.parse_args()
    out = split_run(a.alpha, a.offset)
    path = common.results_dir("sheet_force_parts") / f"alpha{a.alpha:g}_offset{a.offset:g}.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
