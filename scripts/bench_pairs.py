"""Alternating before/after timing pairs of two source trees, with the load average of every run.

Usage::

    python scripts/bench_pairs.py --before REV [--after DIR] [--pairs 3] [--mode bench] [--steps 5]
    python scripts/bench_pairs.py --before REV --mode plate --steps 3
    python scripts/bench_pairs.py --before REV --mode poisson --cells 4000000
    python scripts/bench_pairs.py --before REV --mode coarse --end-time 1.2
    python scripts/bench_pairs.py --before HEAD --after HEAD          # the machine's own spread
    python scripts/bench_pairs.py --before REV --ranks 2 --cells 1000000 --steps 10   # under mpiexec -n 2

``--before`` / ``--after``: a git revision (checked out into a temporary worktree, removed at the end) or
a directory holding an ``ibm_solver`` package; ``--after`` defaults to this repository's working tree.
Each run is a fresh process (``python -m ibm_solver.cli`` with the tree on ``PYTHONPATH`` and
``NUMBA_NUM_THREADS=--threads``, default 2 divided among the ranks; under ``mpiexec -n --ranks`` where
``--ranks`` is above 1); each tree first runs once untimed (numba compiles into its own cache).
Pair i runs before-then-after for even i and after-then-before for odd i, so that a drift of the machine
does not favour one side.

Modes: ``bench``, ``plate`` and ``poisson`` run ``ibm-solver bench --json`` (``--plate``, ``--poisson``);
``coarse`` runs ``cases/beetle_case1_coarse.toml`` of the after tree up to ``--end-time`` (default 1.2,
the first 32 steps) with ``ibm-solver run --progress none`` and reads its summary.json. The figure of a run
is ns/cell/step (ns/cell/solve for ``poisson``), with the stages' ns/cell/step where the run reports them.
Prints a Markdown table (and writes the runs as JSON with ``--json FILE``).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COARSE_CASE = Path("cases") / "beetle_case1_coarse.toml"
#: the keys of a run's result kept besides its figure and stages (JSON output)
KEPT = ("bytes_per_cell", "bandwidth_fraction", "kinetic_energy", "max_divergence", "relative_residual", "steps",
        "wall_s", "peak_rss_bytes")


def _tree(spec: str, scratch: Path, name: str, worktrees: list) -> Path:
    """The directory of tree ``spec``: an existing directory, or a git worktree of revision ``spec``."""
    path = Path(spec)
    if path.is_dir() and (path / "ibm_solver").is_dir():
        return path.resolve()
    target = scratch / name
    made = subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-f", str(target), spec],
                          capture_output=True, text=True)
    if made.returncode != 0:
        raise ValueError(f"--{name} {spec!r}: neither a directory holding ibm_solver nor a git revision")
    worktrees.append(target)
    return target


def _segment_case(after: Path, end_time: float, scratch: Path) -> Path:
    """The after tree's coarse beetle case ending at ``end_time``, written once into ``scratch``."""
    text = (after / COARSE_CASE).read_text()
    case = scratch / "coarse_segment.toml"
    case.write_text(re.sub(r"(?m)^end_time\s*=.*$", f"end_time = {end_time}", text))
    return case


def _command(args, out: Path, case: Path | None) -> tuple[list[str], Path | None]:
    """The command line of one run writing into ``out`` (``case``: the coarse segment's case file) and the
    summary.json it writes (None: JSON on stdout)."""
    cli = [sys.executable, "-m", "ibm_solver.cli"]
    if args.ranks > 1:
        cli = [args.mpiexec, "-n", str(args.ranks)] + cli
    if args.mode == "coarse":
        run_dir = out / "run"
        shutil.rmtree(run_dir, ignore_errors=True)
        return cli + ["run", str(case), "--out", str(run_dir), "--progress", "none"], run_dir / "summary.json"
    extra = {"bench": [], "plate": ["--plate"], "poisson": ["--poisson"]}[args.mode]
    return cli + ["bench", "--json", "--steps", str(args.steps), "--cells", str(args.cells)] + extra, None


def _measure(args, tree: Path, out: Path, case: Path | None) -> dict:
    cmd, summary = _command(args, out, case)
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_NUM_THREADS=str(args.threads))
    load_before = os.getloadavg()[0]
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed in {tree} (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    result = json.loads(summary.read_text() if summary is not None else proc.stdout)
    if args.mode == "poisson":
        value, stages = result["poisson_ns_per_cell_solve"], {}
    elif args.mode == "coarse":
        value, stages = result["ns_per_cell_step"], result.get("stage_ns_per_cell_step", {})
    else:
        value, stages = result["ns_per_cell_step"], result.get("stages", {})
    extra = {k: result[k] for k in KEPT if k in result}
    return {"value": float(value), "stages": {k: float(v) for k, v in stages.items()},
            "load_average": [load_before, os.getloadavg()[0]], **extra}


def _row(i, order, runs):
    b, a = runs["before"], runs["after"]
    loads = [x for r in (b, a) for x in r["load_average"]]
    return (f"| {i + 1} | {' then '.join(order)} | {b['value']:.1f} | {a['value']:.1f} | "
            f"{min(loads):.1f}-{max(loads):.1f} |")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--before", required=True, help="git revision or tree directory of the 'before' side")
    p.add_argument("--after", default=None, help="git revision or tree directory (default: this working tree)")
    p.add_argument("--pairs", type=int, default=3)
    p.add_argument("--mode", choices=("bench", "plate", "poisson", "coarse"), default="bench")
    p.add_argument("--cells", type=int, default=3_000_000)
    p.add_argument("--steps", type=int, default=5, help="timed steps (bench, plate) or solves (poisson)")
    p.add_argument("--end-time", type=float, default=1.2, help="coarse: the segment's end time")
    p.add_argument("--threads", type=int, default=None, help="numba threads per process (default: 2 / ranks)")
    p.add_argument("--ranks", type=int, default=1, help="MPI ranks (mpiexec -n RANKS) per run")
    p.add_argument("--json", default=None, help="write every run to this file")
    args = p.parse_args(argv)
    if args.pairs < 1 or args.ranks < 1 or (args.threads is not None and args.threads < 1):
        p.error("--pairs, --threads and --ranks must be at least 1")
    if args.threads is None:
        args.threads = max(1, 2 // args.ranks)
    args.mpiexec = shutil.which("mpiexec", path=os.pathsep.join((str(Path(sys.executable).parent),
                                                                 os.environ.get("PATH", ""))))
    if args.ranks > 1 and args.mpiexec is None:
        p.error("--ranks above 1 needs mpiexec on PATH or beside this Python")
    worktrees: list[Path] = []
    scratch = Path(tempfile.mkdtemp(prefix="bench_pairs_"))
    try:
        try:
            trees = {"before": _tree(args.before, scratch, "before", worktrees),
                     "after": REPO if args.after is None else _tree(args.after, scratch, "after", worktrees)}
        except ValueError as exc:
            p.error(str(exc))
        case = _segment_case(trees["after"], args.end_time, scratch) if args.mode == "coarse" else None
        outs = {side: scratch / f"out_{side}" for side in trees}
        for side, tree in trees.items():
            outs[side].mkdir()
            _measure(args, tree, outs[side], case)   # untimed: compiles into the tree's numba cache
        unit = "ns/cell/solve" if args.mode == "poisson" else "ns/cell/step"
        ranks = f", {args.ranks} ranks" if args.ranks > 1 else ""
        print(f"{args.mode}: before {args.before}, after {args.after or 'working tree'}, {args.threads} threads{ranks} "
              f"({unit})")
        print("| pair | order | before | after | load average |")
        print("|---|---|---|---|---|", flush=True)
        pairs = []
        for i in range(args.pairs):
            order = ["before", "after"] if i % 2 == 0 else ["after", "before"]
            runs = {side: _measure(args, trees[side], outs[side], case) for side in order}
            pairs.append({"order": order, **runs})
            print(_row(i, order, runs), flush=True)
        for side in ("before", "after"):
            values = [pair[side]["value"] for pair in pairs]
            stages = sorted({k for pair in pairs for k in pair[side]["stages"]})
            medians = ", ".join(f"{k} {statistics.median(pair[side]['stages'].get(k, 0.0) for pair in pairs):.1f}"
                                for k in stages)
            print(f"{side}: min {min(values):.1f}, median {statistics.median(values):.1f}"
                  + (f"; stage medians: {medians}" if medians else ""))
        if args.json:
            Path(args.json).write_text(json.dumps({"mode": args.mode, "before": args.before, "after": args.after,
                                                   "threads": args.threads, "ranks": args.ranks, "pairs": pairs},
                                                  indent=2))
    finally:
        for wt in worktrees:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(wt)], capture_output=True)
        shutil.rmtree(scratch, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
