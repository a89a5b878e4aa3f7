"""Cylinder, Re = 40: steady drag C_D (target 1.51-1.58, +-5%) and recirculation length
(2.13-2.35 D, +-5%), from the last 10% of the run.  Also reported: the drift of C_D over the last
10 time units (how close to steady) and the blockage D / (domain height).
Writes validation/results/cylinder_re40<tag>/{cd.png, history.csv, summary.csv, summary.json, summary.md}."""
import logging
import sys
import tomllib

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ibm_common as common  # noqa: E402


def recirculation_length(st, grid) -> float:
    """Distance from the cylinder's rear (x = 0.5) to where u on the centreline turns positive
    (u on the x-faces averaged over the two cell rows next to y = 0)."""
    j = int(np.argmin(np.abs(grid.y.centres[1:-1]))) + 1
    x = grid.x.faces[1:grid.x.n]
    u = 0.5 * (st.u[1:grid.x.n, j, 1] + st.u[1:grid.x.n, j - 1 if grid.y.centres[j] > 0 else j + 1, 1])
    behind = x > 0.5
    xs, us = x[behind], u[behind]
    neg = np.nonzero(us < 0)[0]
    if neg.size == 0:
        return 0.0
    k = neg[-1]
    x_end = xs[k] + (xs[k + 1] - xs[k]) * (-us[k]) / (us[k + 1] - us[k])
    return float(x_end - 0.5)


def main():
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    args = common.arguments(__doc__, 0.05)
    case = common.load("cylinder_re40", args.delta, args.end_time, args.cfl, common.parse_ranges(args.range))
    forcing, ts, st, grid, wall = common.run_case(case, every=200)
    t, cf = common.coefficients(forcing, case, grid)
    bench = common.ROOT / "reference" / "benchmarks.toml"
    ref = tomllib.loads(bench.read_text())
    cd_lo, cd_hi = ref["cylinder"]["re40"]["CD"]
    lr_lo, lr_hi = ref["cylinder"]["re40"]["recirculation_length_over_D"]
    n = max(len(t) // 10, 1)
    cd = float(np.mean(cf[-n:, 0]))
    earlier = t <= t[-1] - 10.0
    drift = float(cf[-1, 0] - cf[earlier][-1, 0]) if earlier.any() else float("nan")
    lr = recirculation_length(st, grid)
    ok_cd = common.within(cd, cd_lo, cd_hi, 0.05)
    ok_lr = common.within(lr, lr_lo, lr_hi, 0.05)
    out = common.results_dir("cylinder_re40", args.tag)
    rows = [{"quantity": "C_D", "computed": f"{cd:.4f}", "target": f"{cd_lo}-{cd_hi}", "tolerance": "5%", "pass": ok_cd},
            {"quantity": "L_r/D", "computed": f"{lr:.4f}", "target": f"{lr_lo}-{lr_hi}", "tolerance": "5%", "pass": ok_lr}]
    info = common.run_info(case, grid, wall, stepper=ts)
    info.update({"D_over_delta": round(1.0 / grid.min_spacing(), 2),
                 "blockage_D_over_height": round(1.0 / grid.y.length, 4),
                 "C_D_change_over_last_10_time_units": round(drift, 5),
                 "C_L_last": round(float(cf[-1, 1]), 6)})
    md = common.write_summary(out, f"Cylinder Re = 40 (delta = {grid.min_spacing():.4g})", rows, info)
    common.write_history(out / "history.csv", t, {"C_D": cf[:, 0], "C_L": cf[:, 1]}, every=max(len(t) // 600, 1))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, cf[:, 0], label="C_D")
    ax.axhspan(cd_lo, cd_hi, color="0.8", label="published range")
    ax.set_xlabel("t U / D")
    ax.set_ylim(0, 4)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "cd.png", dpi=120)
    print("\n".join(md))
    sys.exit(0 if (ok_cd and ok_lr) else 1)


if __name__ == "__main__":
    main()
