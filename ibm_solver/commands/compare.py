"""``ibm-solver compare RUNDIR [--case CASE.toml] [--out DIR]``: a flapping run against the quasi-steady model.

Writes ``compare.md`` (Markdown), ``compare.json`` (the numbers) and ``fig_*.png`` into DIR (default RUNDIR):
period 1 against the model with w = 0 and the Wang et al. (2016) baseline, the fifth (or last complete)
period against the model with steady w(z) and the sawtooth k = 1, mean differences, Table 4.1, sectional
coefficients and the downwash (see ``ibm_solver/flapping/report.py``).  Runs with fewer than five periods
are reported with what is missing.
"""
from __future__ import annotations

import json
import logging

from . import plain_text

logger = logging.getLogger(__name__)


def add_parser(subparsers):
    p = subparsers.add_parser("compare", help="compare a flapping run with the quasi-steady model",
                              description=plain_text(__doc__))
    p.add_argument("run_dir", help="run directory of `ibm-solver run` (forces.h5, summary.json, downwash.h5)")
    p.add_argument("--case", help="case file (default: RUNDIR/case.toml or summary.json's case_source)")
    p.add_argument("--out", help="report directory (default: RUNDIR)")
    p.add_argument("--json", action="store_true", help="also print the numbers as JSON")
    return p


def run(args) -> int:
    from ..flapping.report import write_report
    from ..logging_setup import log_level, setup_logging

    setup_logging(level=log_level(args))
    numbers = write_report(args.run_dir, args.out, args.case)
    if args.json:
        print(json.dumps(numbers, indent=1, default=float))
    return 0
