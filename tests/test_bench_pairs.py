"""scripts/bench_pairs.py: alternating pairs of two trees (here the repository against itself)."""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _pairs(*args, timeout=600):
    """scripts/bench_pairs.py run with ``args`` (the repository as both trees unless --before is given)."""
    trees = [] if "--before" in args else ["--before", str(REPO), "--after", str(REPO)]
    return subprocess.run([sys.executable, str(REPO / "scripts" / "bench_pairs.py"), *trees, *args],
                          capture_output=True, text=True, timeout=timeout)


def test_bench_pairs_poisson_rows_and_json(tmp_path):
    out = tmp_path / "pairs.json"
    proc = _pairs("--mode", "poisson", "--cells", "8000", "--steps", "1", "--pairs", "2", "--threads", "1",
                  "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    rows = re.findall(r"^\| (\d) \| (before then after|after then before) \| ([\d.]+) \| ([\d.]+) \|", proc.stdout, re.M)
    assert [(r[0], r[1]) for r in rows] == [("1", "before then after"), ("2", "after then before")]
    data = json.loads(out.read_text())
    assert data["mode"] == "poisson" and len(data["pairs"]) == 2
    for pair, row in zip(data["pairs"], rows):
        for side, text in (("before", row[2]), ("after", row[3])):
            assert pair[side]["value"] > 0.0
            assert f"{pair[side]['value']:.1f}" == text
            assert len(pair[side]["load_average"]) == 2


def test_bench_pairs_refuses_a_missing_tree(tmp_path):
    proc = _pairs("--before", "no-such-revision-xyz", "--pairs", "1", timeout=120)
    assert proc.returncode == 2
    assert "--before 'no-such-revision-xyz': neither a directory holding ibm_solver nor a git revision" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.mpi
def test_bench_pairs_under_mpiexec(tmp_path):
    out = tmp_path / "pairs.json"
    proc = _pairs("--mode", "bench", "--cells", "20000", "--steps", "1", "--pairs", "1", "--ranks", "2",
                  "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "1 threads, 2 ranks (ns/cell/step)" in proc.stdout
    data = json.loads(out.read_text())
    assert (data["ranks"], data["threads"]) == (2, 1)
    assert data["pairs"][0]["after"]["value"] > 0.0 and data["pairs"][0]["after"]["stages"]["viscous"] > 0.0
