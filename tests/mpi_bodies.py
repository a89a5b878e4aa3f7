"""A moving immersed body on P ranks against the serial run; run under mpiexec by tests/test_mpi_runs.py.

    mpiexec -n 4 python tests/mpi_bodies.py [2d]

A thin plate oscillating across a stretched box (the benchmark's ``--plate`` body, Kim et al. 2001
forcing with mass source), stepped with a fixed dt on the MPI decomposition and, on rank 0, on the
serial one.  Velocity, pressure (gathered) and the control-volume force, torque and power of every
step must agree to 1e-12 relative to each quantity's largest magnitude.  The body must cross block
boundaries (checked: forcing points on more than one rank).  Prints "MPI BODY CHECKS PASSED".
"""
import sys
import traceback

import numpy as np
from mpi4py import MPI

from ibm_solver.assembly import build_grid, build_solver
from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.commands.bench import bench_case_dict
from ibm_solver.ns.parallel import MPIDecomposition, SerialDecomposition

COMM = MPI.COMM_WORLD
TOL = 1e-12
STEPS = 6
DT = 0.02


def case_dict(two_d: bool) -> dict:
    case = bench_case_dict(14 ** 3, plate=True)
    body = case["bodies"]["body"][0]
    # off the box's symmetry planes, with an off-centre torque point: every component is nonzero
    body["centre"] = [0.07, 0.03, 0.11]
    body["torque_point"] = [0.2, 0.05, 0.1]
    if two_d:   # the plate as a 2D section: a span over the whole (one-cell) z extent
        case["grid"]["z"] = {"kind": "2d", "width": 1.0}
        body["centre"] = [0.07, 0.03, 0.0]
        body["span"] = [-3.0, 3.0]
    case["case"]["name"] = "mpi_plate"
    return case


def run(decomposition, case):
    solver = build_solver(case, decomposition=decomposition)
    grid, stepper, state, forcing = solver.grid, solver.stepper, solver.state, solver.forcing
    solver.boundary_conditions.fill_velocity_halos(state, state.t)
    for _ in range(STEPS):
        stepper.step(state, DT)
    arrays = {}
    for name in "uvwp":
        arrays[name] = decomposition.gather_to_root(getattr(state, name))
    history = forcing.forces.history[forcing.bodies[0].name]
    forces = {"force": np.array([r.force for r in history]), "torque": np.array([r.torque for r in history]),
              "power": np.array([r.power for r in history])}
    points = sum(pts.size for pts in forcing.points[0])
    return arrays, forces, points, grid


def relative(a, b):
    scale = np.max(np.abs(a))
    return np.max(np.abs(a - b)) / scale if scale > 0 else np.max(np.abs(a - b))


def main() -> int:
    two_d = "2d" in sys.argv[1:]
    case = case_from_dict(case_dict(two_d), source="<mpi-bodies>")
    grid = build_grid(case["grid"])
    dec = MPIDecomposition(grid, COMM)
    failures = []
    arrays, forces, points, _ = run(dec, case)
    counts = COMM.gather(points, root=0)
    if dec.is_root:
        ref_arrays, ref_forces, ref_points, _ = run(SerialDecomposition(grid), case)
        if sum(1 for c in counts if c > 0) < 2:
            failures.append(f"the body lies on one rank only ({counts}): nothing crosses a block boundary")
        if sum(counts) < ref_points:
            failures.append(f"MPI ranks hold {sum(counts)} body points, serial {ref_points}")
        for name in "uvwp":
            err = relative(ref_arrays[name], arrays[name])
            if not err <= TOL:
                failures.append(f"{name}: relative difference {err:.3e}")
        for name in ("force", "torque", "power"):
            if not np.max(np.abs(ref_forces[name])) > 0.0:
                failures.append(f"serial {name} is zero: the check compares nothing")
            err = relative(ref_forces[name], forces[name])
            if not err <= TOL:
                failures.append(f"{name}: relative difference {err:.3e}")
        print(f"dims {dec.dims}, body points per rank {counts} (serial {ref_points}), "
              f"force at the end {ref_forces['force'][-1]}", flush=True)
    failures = COMM.bcast(failures, root=0)
    if failures:
        if dec.is_root:
            print("FAILED:\n  " + "\n  ".join(failures), flush=True)
        return 1
    if dec.is_root:
        print(f"MPI BODY CHECKS PASSED on {COMM.Get_size()} ranks", flush=True)
    return 0


if __name__ == "__main__":
    try:
        code = main()
    except Exception:
        traceback.print_exc()
        sys.stdout.flush()
        code = 1
        COMM.Abort(1)
    sys.exit(code)
