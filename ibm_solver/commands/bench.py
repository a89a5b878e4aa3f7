"""``ibm-solver bench [--json] [--cells N] [--steps K] [--plate]``: time the flow solver on a 3D stretched grid.

The problem: about N cells (default 3 million) on [-1, 1]^3 with tanh stretching towards every wall
(largest/smallest cell about 4), walls all round, Re = 1000, a 3D Taylor-Green initial field (so the
convection term works), CFL 1.  Numba kernels are compiled first on a small grid; then the big problem is
built, stepped once untimed, and K steps are timed.  Reported: ns per cell per time step, in total and per
stage (the stepper's own timers, plus "other" for the rest), and bytes per cell at peak memory (peak RSS
from getrusage minus the peak before the big problem was allocated, over the cell count).

Also reported: the modelled main-memory traffic per cell and step (:func:`traffic_model`, stated in
docs/performance.md) and the bandwidth it implies, as a fraction of the machine's stream bandwidth, measured
after the timed steps by :func:`measure_stream_bandwidth` (a triad on arrays far larger than the caches, with
the bench's threads and ranks); ``design_bandwidth_fraction`` gives the same against the 30 GB/s of the
project's design notes (``DESIGN_STREAM_BANDWIDTH_GB_S``).  ``--plate`` adds a thin plate oscillating across the
box (Kim et al. 2001 forcing, ``[bodies]`` section) and reports the forcing share of the step.
``bandwidth_fraction_by_stage``: each modelled stage's bytes over its time, as a fraction of the measured
stream bandwidth.  ``--poisson`` times the pressure-Poisson solve alone on the same grid (K solves after one untimed):
ns per cell per solve and the relative residual of the last solve.
"""
from __future__ import annotations

import gc
import json
import logging

from . import plain_text
import math
import os
import resource
import sys
import time

import numpy as np

from ..ns.blas_threads import describe_kernels, openblas_kernels

logger = logging.getLogger(__name__)

TARGET_NS_PER_CELL_STEP = 90.0      # the 3.0M-cell bench on the 2-core machine, near idle
TARGET_POISSON_NS_PER_CELL_SOLVE = 15.0   # at 4M cells
TARGET_BYTES_PER_CELL = 400.0
SHAPE_RATIOS = (1.25, 1.0, 0.8)  # nx : ny : nz
DESIGN_STREAM_BANDWIDTH_GB_S = 30.0   # 2-core stream bandwidth of the design notes' development machine
STREAM_ARRAY_BYTES = 128 * 2 ** 20   # each of the triad's three arrays per rank: 4x a 32 MiB L3 cache
STREAM_PASSES = 10
TARGET_FORCING_SHARE = 0.2       # IBM share of the step with a moving body: well under this


def traffic_model(two_d: bool = False) -> dict:
    """Modelled main-memory bytes per cell per RK3 step, by stage (float64 = 8 bytes).

    Per substep each pass over a field counts 8 bytes per read and 16 per write (write-allocate: the line
    is read first), except a write over values the same pass has just read (in place: the line is in
    cache, so the write costs its write-back alone, 8 bytes); stencil neighbours are assumed to come from
    cache.  Components: 3 (2 in 2D).

    * convection (fused explicit increments): read u, v, w, p and N^{k-2} per component; write the
      increment per component, and N^{k-1} over N^{k-2} in place;
    * viscous, per component: the x sweep reads the increment and writes it back in place (the lines of
      one slab stay in cache between elimination and back substitution); the y and z sweeps (3D, serial:
      fused per x-slab; 2D: the y sweep) read it once more and add the solution to the velocity in place
      (read u, write it back) instead of storing it;
    * poisson: right-hand side (read u, v, w; write rhs) and the serial solve: the first transform (read
      rhs, write b), the second (read b, write c), the line sweep (c in place, and read the lines' reciprocal
      pivots), the two back-transforms (read, write);
    * projection: read phi, u, v, w, p; write u, v, w, p back in place.
    """
    r, wr = 8, 16
    comps = 2 if two_d else 3
    per_substep = {
        "convection": (4 + comps) * r + comps * wr + comps * r,
        "viscous": comps * (2 * r + 3 * r),
        "poisson": (3 * r + wr) + 4 * (r + wr) + 3 * r,
        "projection": 5 * r + 4 * r,
    }
    return {name: 3 * b for name, b in per_substep.items()}


def add_parser(subparsers):
    p = subparsers.add_parser("bench", help="benchmark the flow solver (ns per cell per step)", description=plain_text(__doc__))
    p.add_argument("--cells", type=int, default=3_000_000, help="approximate number of cells (default 3e6)")
    p.add_argument("--steps", type=int, default=5, help="timed time steps (default 5)")
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.add_argument("--plate", action="store_true",
                   help="add a thin plate oscillating across the box (immersed boundary forcing)")
    p.add_argument("--poisson", action="store_true", help="time the Poisson solve alone (K solves)")
    return p


def tanh_nodes(n: int, stretch: float = 1.6) -> list[float]:
    """n + 1 nodes on [-1, 1], clustered towards both ends: x = tanh(stretch s) / tanh(stretch), s in [-1, 1];
    exactly antisymmetric (x[n - i] = -x[i]), so the cell widths mirror each other bit for bit."""
    s = np.linspace(-1.0, 1.0, n + 1)
    x = np.tanh(stretch * s) / math.tanh(stretch)
    x[0] = -1.0
    x[n // 2 + 1:] = -x[(n + 1) // 2 - 1::-1]
    if n % 2 == 0:
        x[n // 2] = 0.0
    return x.tolist()


def grid_shape_for(cells: int) -> tuple[int, int, int]:
    base = (cells / math.prod(SHAPE_RATIOS)) ** (1.0 / 3.0)
    return tuple(max(4, int(round(r * base))) for r in SHAPE_RATIOS)


PLATE_BODY = {"name": "plate", "shape": "plate", "plate_model": "slab", "chord": 0.6, "span": [-0.4, 0.4],
              "motion": "sinusoidal", "amplitude": 0.2, "frequency": 1.0, "direction": [0.0, 1.0, 0.0]}
PLATE_THICKNESS = 0.12   # or 1.5 x the largest cell width, whichever is larger (no leakage)


def bench_case_dict(cells: int, plate: bool = False) -> dict:
    nx, ny, nz = grid_shape_for(cells)
    case = {
        "case": {"name": f"bench_{nx}x{ny}x{nz}"},
        "grid": {a: {"kind": "nodes", "nodes": tanh_nodes(n)} for a, n in zip("xyz", (nx, ny, nz))},
        "flow": {"reynolds": 1000.0},
        "time": {"steps": 1, "cfl": 1.0},
        "initial": {"kind": "taylor_green_3d", "amplitude": 1.0},
    }
    if plate:
        widest = max(float(np.max(np.diff(tanh_nodes(n)))) for n in (nx, ny, nz))
        case["bodies"] = {"body": [dict(PLATE_BODY, thickness=max(PLATE_THICKNESS, 1.5 * widest))]}
    return case


def _build(case):
    """The solver of a bench case (the run path's seam), its halos filled: (grid, stepper, state)."""
    from ..assembly import build_solver

    solver = build_solver(case)
    solver.boundary_conditions.fill_velocity_halos(solver.state, solver.state.t)
    return solver.grid, solver.stepper, solver.state


def _triad_kernel():
    import numba as nb

    @nb.njit(parallel=True, cache=True)
    def triad(a, b, c, scale):
        for i in nb.prange(a.size):
            a[i] = b[i] + scale * c[i]
    return triad


def measure_stream_bandwidth(decomposition) -> float:
    """The stream bandwidth (GB/s) of the machine as the bench uses it: the triad a = b + s c, over
    STREAM_ARRAY_BYTES arrays per rank, on the bench's numba threads and on every rank at once; 32 bytes per
    element (two reads, one write with write-allocate: the bytes :func:`traffic_model` counts).  Best of
    STREAM_PASSES passes, each timed by its slowest rank."""
    triad = _triad_kernel()
    n = STREAM_ARRAY_BYTES // 8
    a, b, c = np.zeros(n), np.ones(n), np.ones(n)
    triad(a, b, c, 0.5)                              # compiles, touches every page
    best = math.inf
    for _ in range(STREAM_PASSES):
        decomposition.barrier()
        t0 = time.perf_counter()
        triad(a, b, c, 0.5)
        best = min(best, decomposition.allreduce_max(time.perf_counter() - t0))
    return 32.0 * n * decomposition.size / best / 1e9


def _peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB


def run_benchmark(cells: int, steps: int, plate: bool = False) -> dict:
    from ..casefile.loader import case_from_dict

    case = case_from_dict(bench_case_dict(cells, plate), source="<bench>")  # refuses a grid that does not fit
    t0 = time.perf_counter()
    load_before = os.getloadavg()[0]
    _, small_stepper, small_state = _build(case_from_dict(bench_case_dict(16 ** 3, plate),
                                                          source="<bench-warmup>"))  # compiles the IBM too
    for _ in range(2):
        small_stepper.step(small_state, small_stepper.dt_for_cfl(small_state, 1.0))
    compile_s = time.perf_counter() - t0
    del small_stepper, small_state
    baseline = _peak_rss_bytes()
    t0 = time.perf_counter()
    grid, stepper, state = _build(case)
    setup_s = time.perf_counter() - t0
    stepper.step(state, stepper.dt_for_cfl(state, 1.0))
    stepper.reset_timers()
    dec = stepper.decomposition
    dec.barrier()
    t0 = time.perf_counter()
    for _ in range(steps):
        stepper.step(state, stepper.dt_for_cfl(state, 1.0))
    dec.barrier()
    wall = dec.allreduce_max(time.perf_counter() - t0)   # the slowest rank's time
    peak = _peak_rss_bytes()
    n = grid.cells
    per = 1e9 / (n * steps)
    stages = {name: s * per for name, s in stepper.stage_seconds.items()}
    stages["other"] = wall * per - sum(stages.values())
    poisson_solves = 3  # one per RK3 substep
    traffic = traffic_model(grid.is_2d)
    bytes_moved = sum(traffic.values())
    ns = wall * per
    achieved = bytes_moved / ns  # bytes per ns = GB/s
    result = {
        "cells": n, "grid_shape": list(grid.shape), "steps": steps, "wall_s": wall,
        "ns_per_cell_step": wall * per, "stages": stages,
        "poisson_ns_per_cell_solve": stages.get("poisson", float("nan")) / poisson_solves,
        "bytes_per_cell": (peak - baseline) / math.prod(dec.local_shape),   # rank 0's block
        "peak_rss_bytes": peak, "baseline_rss_bytes": baseline,
        "compile_s": compile_s, "setup_s": setup_s,
        "max_divergence": stepper.max_divergence(state), "kinetic_energy": stepper.kinetic_energy(state),
        "targets": {"ns_per_cell_step": TARGET_NS_PER_CELL_STEP,
                    "poisson_ns_per_cell_solve": TARGET_POISSON_NS_PER_CELL_SOLVE,
                    "bytes_per_cell": TARGET_BYTES_PER_CELL},
        "bytes_moved_per_cell_step": bytes_moved,
        "bytes_moved_by_stage": traffic,
        "achieved_bandwidth_gb_s": achieved,
        "design_stream_bandwidth_gb_s": DESIGN_STREAM_BANDWIDTH_GB_S,
        "design_bandwidth_fraction": achieved / DESIGN_STREAM_BANDWIDTH_GB_S,
        "memory_traffic_model": "docs/performance.md; commands/bench.py traffic_model()",
        "plate": plate,
        "forcing_share": stages.get("forcing", 0.0) / ns,
        "load_average": [load_before, os.getloadavg()[0]],
        "ranks": dec.size, "dims": list(getattr(dec, "dims", (1, 1))),
        "openblas_kernels": openblas_kernels(),
    }
    if plate:
        result["targets"]["forcing_share"] = TARGET_FORCING_SHARE
    # the stream bandwidth after the problem is freed (its arrays then get the pages the problem had) and
    # after the peak memory is read (the triad's arrays are not the problem's)
    del stepper, state
    gc.collect()
    stream = measure_stream_bandwidth(dec)
    result.update({
        "stream_bandwidth_gb_s": stream,
        "stream_bandwidth_source": "measured: measure_stream_bandwidth (triad, 3 x 128 MiB per rank)",
        "bandwidth_fraction": achieved / stream,
        "bandwidth_fraction_by_stage": {name: traffic[name] / stages[name] / stream
                                        for name in traffic if stages.get(name, 0.0) > 0.0}})
    try:
        import numba
        result["numba_threads"] = numba.get_num_threads()
    except Exception:  # pragma: no cover
        pass
    return result


def run_poisson_benchmark(cells: int, solves: int) -> dict:
    """Time ``solves`` direct Poisson solves (after one untimed) on the bench grid of about ``cells``
    cells, serial; the relative residual max|L phi - (rhs - mean)| / max|rhs - mean| of the last."""
    import numba

    from ..assembly import build_grid
    from ..casefile.loader import case_from_dict
    from ..ns.parallel import SerialDecomposition
    from ..ns.poisson import DirectPoissonSolver, assemble_laplacian

    grid = build_grid(case_from_dict(bench_case_dict(cells), source="<bench>")["grid"])
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    solver = DirectPoissonSolver(SerialDecomposition(grid))
    setup_s = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    rhs = rng.standard_normal(grid.shape)
    out = np.zeros(grid.array_shape)
    solver.solve(rhs, out)
    t0 = time.perf_counter()
    for _ in range(solves):
        solver.solve(rhs, out)
    wall = time.perf_counter() - t0
    volumes = grid.cell_volumes()
    centred = rhs - float(np.sum(volumes * rhs) / np.sum(volumes))
    residual = assemble_laplacian(grid) @ out[1:-1, 1:-1, 1:-1].ravel() - centred.ravel()
    return {"cells": grid.cells, "grid_shape": list(grid.shape), "solves": solves, "wall_s": wall,
            "poisson_ns_per_cell_solve": wall * 1e9 / (grid.cells * solves),
            "setup_s": setup_s, "relative_residual": float(np.max(np.abs(residual)) / np.max(np.abs(centred))),
            "numba_threads": numba.get_num_threads(), "load_average": [load_before, os.getloadavg()[0]],
            "transforms": dict(solver.transforms), "lines": solver.line_axis,
            "openblas_kernels": openblas_kernels()}


def format_poisson_report(r: dict) -> str:
    return (f"grid {' x '.join(map(str, r['grid_shape']))} = {r['cells']} cells: "
            f"{r['poisson_ns_per_cell_solve']:.1f} ns/cell/solve over {r['solves']} solves "
            f"(target <= {TARGET_POISSON_NS_PER_CELL_SOLVE:g} at 4M cells), relative residual "
            f"{r['relative_residual']:.1e}, transforms "
            f"{', '.join(f'{axis} {kind}' for axis, kind in r['transforms'].items())}, lines along {r['lines']}, "
            f"{describe_kernels(r['openblas_kernels'])}, "
            f"load average {r['load_average'][0]:.2f} / {r['load_average'][1]:.2f}")


def format_report(r: dict) -> str:
    lines = [f"grid {r['grid_shape'][0]} x {r['grid_shape'][1]} x {r['grid_shape'][2]} = {r['cells']} cells, "
             f"{r['steps']} timed steps, {r['wall_s']:.2f} s (compile {r['compile_s']:.1f} s, setup {r['setup_s']:.1f} s)",
             f"total      {r['ns_per_cell_step']:8.1f} ns/cell/step  (target <= {TARGET_NS_PER_CELL_STEP:g})"]
    if r.get("ranks", 1) > 1:
        lines.append(f"MPI        {r['ranks']} ranks, process grid {r['dims'][0]} x {r['dims'][1]}; stages and "
                     "memory: rank 0; total: the slowest rank")
    for name, v in r["stages"].items():
        share = r.get("bandwidth_fraction_by_stage", {}).get(name)
        lines.append(f"  {name:<10} {v:8.1f} ns/cell/step" + (f"  ({100 * share:.0f}% of the stream bandwidth "
                                                               "for its modelled traffic)" if share else ""))
    lines.append(f"poisson    {r['poisson_ns_per_cell_solve']:8.1f} ns/cell/solve (target <= {TARGET_POISSON_NS_PER_CELL_SOLVE:g})")
    lines.append(f"memory     {r['bytes_per_cell']:8.1f} bytes/cell at peak (target <= {TARGET_BYTES_PER_CELL:g})")
    lines.append(f"traffic    {r['bytes_moved_per_cell_step']:8.0f} bytes/cell/step modelled: "
                 f"{r['achieved_bandwidth_gb_s']:.1f} GB/s, {100 * r['bandwidth_fraction']:.0f}% of the "
                 f"{r['stream_bandwidth_gb_s']:.1f} GB/s measured stream bandwidth "
                 f"({100 * r['design_bandwidth_fraction']:.0f}% of the design notes' "
                 f"{r['design_stream_bandwidth_gb_s']:g} GB/s)")
    if r["plate"]:
        lines.append(f"forcing    {100 * r['forcing_share']:8.1f} % of the step (target < "
                     f"{100 * TARGET_FORCING_SHARE:g} %)")
    lines.append(f"load average {r['load_average'][0]:.2f} before, {r['load_average'][1]:.2f} after; "
                 f"{describe_kernels(r['openblas_kernels'])}")
    lines.append(f"max|div| {r['max_divergence']:.2e}")
    return "\n".join(lines)


def run(args) -> int:
    from ..errors import CaseError
    from ..logging_setup import log_level, setup_logging

    from ..ns.parallel import world_rank, world_size

    setup_logging(rank=world_rank(), size=world_size(), level=log_level(args))
    if args.cells < 64:
        raise CaseError("--cells", f"got {args.cells}; allowed: an integer >= 64")
    if args.steps < 1:
        raise CaseError("--steps", f"got {args.steps}; allowed: an integer >= 1")
    if getattr(args, "poisson", False) and getattr(args, "plate", False):
        raise CaseError("--poisson", "got it with --plate; allowed: one of --plate and --poisson")
    from ..casefile.flow import check_memory
    check_memory(args.cells, key="--cells")   # the option that sets the grid, before the case is made
    if getattr(args, "poisson", False):
        result, report = run_poisson_benchmark(args.cells, args.steps), format_poisson_report
    else:
        result, report = run_benchmark(args.cells, args.steps, plate=getattr(args, "plate", False)), format_report
    if world_rank() != 0:   # under mpiexec: rank 0 reports (its stage timers and memory)
        return 0
    if args.json:
        json.dump(result, sys.stdout, indent=2, default=float)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(report(result) + "\n")
    return 0
