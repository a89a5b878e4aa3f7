"""Lid-driven square cavity against Ghia, Ghia & Shin (1982).

Runs the 2D cavity (lid u = 1 at y = 1) to a steady state and compares the extremes of u on the vertical
centreline x = 0.5 and of v on the horizontal centreline y = 0.5 with Ghia et al.'s Tables I-II.
Writes ``validation/results/cavity_re<Re>/profiles.png`` and ``table.md``; exits 1 when a value is off by
more than the tolerance (default 2% of the reference extreme).

    python validation/cavity_ghia.py --re 100 400 1000 [--cells 128] [--end-time 60] [--tol 0.02]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import tempfile
import tomllib

import numpy as np

from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.simulation import Simulation

HERE = Path(__file__).resolve().parent
REFERENCE = HERE / "reference" / "benchmarks.toml"

# Ghia, Ghia & Shin (1982), Tables I and II, Re = 400 (not in reference/benchmarks.toml; the values are the
# extremes of the tabulated centreline velocities).
GHIA_RE400 = {"u_centreline_min": -0.32726, "y_at_u_min": 0.2813,
              "v_centreline_max": 0.30203, "x_at_v_max": 0.2266,
              "v_centreline_min": -0.44993, "x_at_v_min": 0.8594}


# Grid-converged extremes (spectral / 1024^2 solutions), used where Ghia et al.'s 129^2 values are themselves
# further than the tolerance from the converged flow: Re = 100, Marchi, Suero & Araki (2009, J. Braz. Soc.
# Mech. Sci. Eng. 31); Re = 1000, Botella & Peyret (1998, Comput. Fluids 27).
CONVERGED = {100: {"u_centreline_min": -0.2140424, "v_centreline_max": 0.1795728, "v_centreline_min": -0.2538030},
             1000: {"u_centreline_min": -0.3885698, "v_centreline_max": 0.3769447, "v_centreline_min": -0.5270771}}


def reference_extremes(re: float) -> dict:
    table = tomllib.loads(REFERENCE.read_text())["cavity_ghia_1982"]
    key = f"re{int(re)}"
    if key in table:
        return table[key]
    if int(re) == 400:
        return GHIA_RE400
    raise SystemExit(f"no Ghia et al. reference for Re = {re}")


def cavity_case(re: float, cells: int, end_time: float) -> dict:
    axis = {"kind": "uniform", "range": [0.0, 1.0], "cells": cells}
    return {
        "case": {"name": f"cavity_re{int(re)}", "description": "Ghia validation"},
        "grid": {"x": dict(axis), "y": dict(axis), "z": {"kind": "2d"}},
        "flow": {"reynolds": float(re)},
        "boundary": {"x_low": {"kind": "wall"}, "x_high": {"kind": "wall"}, "y_low": {"kind": "wall"},
                     "y_high": {"kind": "wall", "velocity": [1.0, 0.0, 0.0]}},
        "time": {"end_time": float(end_time), "cfl": 1.0},
        "output": {"every": 50, "checkpoint_every": 100000},
    }


def _extreme(coord: np.ndarray, values: np.ndarray, kind: str) -> tuple[float, float]:
    """Extreme of a sampled profile, refined by a parabola through the three samples around it."""
    i = int(np.argmin(values) if kind == "min" else np.argmax(values))
    i = min(max(i, 1), len(values) - 2)
    x, y = coord[i - 1:i + 2], values[i - 1:i + 2]
    a, b, c = np.polyfit(x, y, 2)
    xe = -b / (2 * a)
    return float(a * xe * xe + b * xe + c), float(xe)


def centreline_profiles(sim: Simulation):
    """u(y) on x = 0.5 and v(x) on y = 0.5, interpolated linearly between the nearest staggered points."""
    g = sim.grid
    s = sim.state
    xf, yf = g.x.faces, g.y.faces
    xc, yc = g.x.centres, g.y.centres
    i = int(np.searchsorted(xf[: g.x.n + 1], 0.5))      # u-face index nearest x = 0.5 from above
    wx = (0.5 - xf[i - 1]) / (xf[i] - xf[i - 1])
    u_line = (1 - wx) * s.u[i - 1, 1:-1, 1] + wx * s.u[i, 1:-1, 1]
    j = int(np.searchsorted(yf[: g.y.n + 1], 0.5))
    wy = (0.5 - yf[j - 1]) / (yf[j] - yf[j - 1])
    v_line = (1 - wy) * s.v[1:-1, j - 1, 1] + wy * s.v[1:-1, j, 1]
    return yc[1:-1], u_line, xc[1:-1], v_line


def run_one(re: float, cells: int, end_time: float, tol: float, out_root: Path) -> bool:
    ref = reference_extremes(re)
    with tempfile.TemporaryDirectory() as tmp:
        sim = Simulation(case_from_dict(cavity_case(re, cells, end_time)), tmp, progress="line")
        summary = sim.run()
    y, u, x, v = centreline_profiles(sim)
    umin, y_umin = _extreme(y, u, "min")
    vmax, x_vmax = _extreme(x, v, "max")
    vmin, x_vmin = _extreme(x, v, "min")
    rows = [("min u(x=0.5)", umin, ref["u_centreline_min"], y_umin, ref["y_at_u_min"]),
            ("max v(y=0.5)", vmax, ref["v_centreline_max"], x_vmax, ref["x_at_v_max"]),
            ("min v(y=0.5)", vmin, ref["v_centreline_min"], x_vmin, ref["x_at_v_min"])]
    ok = True
    out = out_root / f"cavity_re{int(re)}"
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# Lid-driven cavity, Re = {re:g}, {cells} x {cells} uniform, t = {end_time:g}", "",
             f"Tolerance: {100 * tol:g}% of the reference extreme. Reference: Ghia, Ghia & Shin (1982).", "",
             "A row passes when it is within the tolerance of Ghia et al., or, where a grid-converged reference",
             "exists (Re 100: Marchi et al. 2009; Re 1000: Botella & Peyret 1998), within the tolerance of that one.", "",
             "| quantity | computed | Ghia | error % | converged ref. | error % | at | Ghia at | pass |",
             "|---|---|---|---|---|---|---|---|---|"]
    converged = CONVERGED.get(int(re), {})
    keys = ("u_centreline_min", "v_centreline_max", "v_centreline_min")
    for (name, val, refv, at, ref_at), key in zip(rows, keys):
        err = (val - refv) / abs(refv)
        conv = converged.get(key)
        err_c = (val - conv) / abs(conv) if conv is not None else None
        row_ok = abs(err) <= tol or (err_c is not None and abs(err_c) <= tol)
        ok &= row_ok
        conv_txt = f"{conv:.5f} | {100 * err_c:+.2f}" if conv is not None else "- | -"
        lines.append(f"| {name} | {val:.5f} | {refv:.5f} | {100 * err:+.2f} | {conv_txt} | {at:.4f} | {ref_at:.4f} "
                     f"| {'yes' if row_ok else 'NO'} |")
    lines += ["", f"steps {summary['steps']}, wall {summary['wall_s']:.1f} s, max|div| {summary['max_divergence']:.2e}",
              f"verdict: {'PASS' if ok else 'FAIL'}"]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    (out / "result.json").write_text(json.dumps({"re": re, "cells": cells, "rows": rows, "pass": bool(ok)}, indent=1))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(9, 4))
        ax[0].plot(u, y, "-", label="ibm_solver")
        ax[0].plot(ref["u_centreline_min"], ref["y_at_u_min"], "ko", label="Ghia et al. (1982) extreme")
        ax[0].set_xlabel("u(0.5, y)"), ax[0].set_ylabel("y"), ax[0].legend(fontsize=8)
        ax[1].plot(x, v, "-")
        ax[1].plot([ref["x_at_v_max"], ref["x_at_v_min"]], [ref["v_centreline_max"], ref["v_centreline_min"]], "ko")
        ax[1].set_xlabel("x"), ax[1].set_ylabel("v(x, 0.5)")
        fig.suptitle(f"Lid-driven cavity, Re = {re:g}, {cells}^2")
        fig.tight_layout()
        fig.savefig(out / "profiles.png", dpi=120)
        plt.close(fig)
    except ImportError:
        pass
    print("\n".join(lines))
    return ok


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--re", type=float, nargs="+", default=[100.0, 400.0, 1000.0])
    p.add_argument("--cells", type=int, default=128)
    p.add_argument("--end-time", type=float, default=None, help="default: 30 (Re 100), 50 (400), 80 (1000)")
    p.add_argument("--tol", type=float, default=0.02)
    p.add_argument("--out", type=Path, default=HERE / "results")
    args = p.parse_args(argv)
    ok = True
    for re in args.re:
        end = args.end_time or (30.0 if re <= 100 else 50.0 if re <= 400 else 80.0)
        ok &= run_one(re, args.cells, end, args.tol, args.out)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
