"""The command line: subcommand discovery, error exits, the bench command's JSON keys."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ibm_solver import cli


def run_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "ibm_solver.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_run_and_bench_are_registered():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert {"run", "bench"} <= set(sub.choices)
    assert set(sub.choices) <= set(cli.COMMANDS)


def test_verbose_and_quiet_together_are_refused(tmp_path):
    r = run_cli("-v", "-q", "run", str(tmp_path / "nope.toml"))
    assert r.returncode == 2 and "not allowed with" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "nope.toml").exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["../../escaped", "a/b", "..", "x\\y"])
def test_run_name_that_would_leave_runs_is_refused(tmp_path, name):
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "cases" / "cavity2d_re100.toml").read_text()
    case = tmp_path / "case.toml"
    case.write_text(text.replace('name = "cavity2d_re100"', f"name = {name!r}".replace("'", '"')))
    r = subprocess.run([sys.executable, "-m", "ibm_solver.cli", "run", str(case)], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("case error: case.name:") and "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]


def test_compare_on_a_missing_directory_names_it(tmp_path):
    r = run_cli("compare", str(tmp_path / "nothing"))
    assert r.returncode == 2 and r.stderr.startswith(f"case error: {tmp_path / 'nothing'}: run directory not found")


def test_missing_case_file_exit_2(tmp_path):
    r = run_cli("run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2
    assert r.stderr.startswith("case error: ") and "not found" in r.stderr and "Traceback" not in r.stderr


def test_malformed_toml_exit_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[case\n")
    r = run_cli("run", str(p), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "case error: bad.toml: malformed TOML" in r.stderr and "line 1" in r.stderr


def test_unknown_section_exit_2(tmp_path):
    p = tmp_path / "typo.toml"
    p.write_text('[case]\nname = "t"\n[gird]\nx = 1\n')
    r = run_cli("run", str(p), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "case error: gird: unknown section" in r.stderr


def test_restart_without_checkpoint_exit_2(tmp_path):
    r = run_cli("run", "--out", str(tmp_path / "empty"), "--restart", "--progress", "none")
    assert r.returncode == 2 and "case error: restart:" in r.stderr


def test_bench_json_small():
    r = run_cli("bench", "--json", "--cells", "4000", "--steps", "1")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("cells", "ns_per_cell_step", "stages", "bytes_per_cell"):
        assert key in out
    assert abs(out["cells"] - 4000) < 400
    assert set(out["stages"]) >= {"convection", "viscous", "poisson", "projection", "boundary", "forcing", "other"}
    assert out["ns_per_cell_step"] > 0 and out["max_divergence"] < 1e-10
    assert sum(out["stages"].values()) == pytest.approx(out["ns_per_cell_step"], rel=1e-9)
    fractions = out["bandwidth_fraction_by_stage"]
    assert set(fractions) == set(out["bytes_moved_by_stage"])
    for name, f in fractions.items():
        assert f == pytest.approx(out["bytes_moved_by_stage"][name] / out["stages"][name] / out["stream_bandwidth_gb_s"])
    # the stream bandwidth is measured on this machine (a main-memory triad: between 1 and 10^4 GB/s)
    assert 1.0 < out["stream_bandwidth_gb_s"] < 1e4 and out["stream_bandwidth_source"].startswith("measured")
    assert out["design_bandwidth_fraction"] == pytest.approx(out["achieved_bandwidth_gb_s"] / 30.0)


def test_bench_poisson_json_small():
    """--poisson: the solve alone, with the residual of an exact solve."""
    r = run_cli("bench", "--poisson", "--json", "--cells", "4000", "--steps", "2")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert abs(out["cells"] - 4000) < 400 and out["solves"] == 2
    assert out["poisson_ns_per_cell_solve"] > 0 and out["relative_residual"] < 1e-11
    # the bench's tanh axes are symmetric, and z (16 cells) is shorter than x (20): lines along x
    assert out["transforms"] == {"y": "mirror", "z": "mirror"} and out["lines"] == "x"


def test_bench_poisson_with_plate_exit_2():
    r = run_cli("bench", "--poisson", "--plate", "--cells", "4000")
    assert r.returncode == 2 and "case error: --poisson:" in r.stderr and "Traceback" not in r.stderr


def test_bench_bad_option_exit_2():
    r = run_cli("bench", "--cells", "3")
    assert r.returncode == 2 and "case error: --cells:" in r.stderr
