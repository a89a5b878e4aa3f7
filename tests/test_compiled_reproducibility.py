"""A kernel that a run compiles and the same kernel loaded from numba's cache by a later run give the same
bits.  Fast-math flags can break this (a fused multiply-add that LLVM forms in one compilation and not in
the other), and then the first run of a case after installation would differ at round-off from its reruns
and from a restart of it.  The step's kernels with such flags or without them are run in two fresh
processes sharing an empty cache directory, on the same seeded fields."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

SCRIPT = r"""
import sys
import numpy as np
from ibm_solver.assembly import build_grid
from ibm_solver.casefile.loader import case_from_dict
from ibm_solver.commands.bench import bench_case_dict
from ibm_solver.ns import operators as ops

grid = build_grid(case_from_dict(bench_case_dict(12000), source="<test>")["grid"])
mx, my, mz = ops.grid_metrics(grid)
shape = grid.array_shape
nx, ny, nz = grid.shape
rng = np.random.default_rng(7)
u, v, w, p = (rng.standard_normal(shape) for _ in range(4))
conv = [rng.standard_normal(shape) for _ in range(3)]
inc = [np.zeros(shape) for _ in range(3)]
ops.explicit_increments(u, v, w, p, mx, my, mz, *conv, *inc, 1, nx - 1, 1, ny - 1, 1, nz - 1,
                        0.01, 5.0 / 12.0, -17.0 / 60.0, 2.0 / 15.0, 2.0 / 15.0 / 800.0)
dc = [ax.cell_width for ax in grid.axes]
weights = [ops.owned_face_weights(ax.cell_width, ax.face_spacing, 1, ax.n - 1, True, True) for ax in grid.axes]
sums = np.zeros(4)
ops.end_of_step_sums(u, v, w, p, rng.standard_normal(grid.shape), *dc, *weights, sums)
np.save(sys.argv[1], np.concatenate([np.ravel(a) for a in inc + conv] + [sums]))
"""


def test_a_compiled_kernel_and_its_cached_copy_round_alike(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(REPO))
    script = tmp_path / "kernels.py"
    script.write_text(SCRIPT)
    results = []
    for name in ("compiled", "cached"):
        out = tmp_path / f"{name}.npy"
        subprocess.run([sys.executable, str(script), str(out)], env=env, cwd=tmp_path, check=True, timeout=600)
        results.append(np.load(out))
    assert any((tmp_path / "cache").rglob("*.nbc")), "the first process wrote no cache"
    np.testing.assert_array_equal(results[0], results[1])
