"""Cell counts of the paper's grids (Table 3.1) from our stretched-grid generator.

    python scripts/paper_grid_counts.py [--ratio 1.06]

Prints, for grids I, II and III of validation/reference/beetle.toml, the counts our "uniform fine box +
geometric stretching" generator gives with the paper's fine boxes, domain and delta_min, against the paper's.
"""
import argparse
from pathlib import Path
import tomllib

from ibm_solver.ns.grid import Axis, stretched_nodes

REFERENCE = Path(__file__).resolve().parents[1] / "validation" / "reference" / "beetle.toml"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ratio", type=float, default=1.06, help="cell-to-cell stretching ratio (default 1.06)")
    args = p.parse_args()
    setup = tomllib.loads(REFERENCE.read_text())["cfd_setup"]
    domains = (setup["domain_x"], setup["domain_y"], setup["domain_z"])
    print(f"stretching ratio {args.ratio}")
    print(f"{'grid':5} {'delta':>6} {'ours':>16} {'paper':>16} {'cells ours':>12} {'cells paper':>12}")
    for g in setup["grids"]:
        axes = [Axis(stretched_nodes(d, f, g["delta_min"], args.ratio)) for d, f in zip(domains, g["fine_box"])]
        ours = [a.n for a in axes]
        paper = g["cells"]
        print(f"{g['name']:5} {g['delta_min']:6.3f} {'x'.join(map(str, ours)):>16} {'x'.join(map(str, paper)):>16} "
              f"{ours[0] * ours[1] * ours[2]:12,d} {paper[0] * paper[1] * paper[2]:12,d}")


if __name__ == "__main__":
    main()
